"""Link budget: frame sizes, the telemetry rate plan, uplink cost, PX4-like txbuf back-off."""

from __future__ import annotations

import json

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as mavlink2

from gcs.cli.main import main as gcs_main
from gcs.offboard.link_budget import (
    ATTITUDE_RATE_SETPOINT_MESSAGE,
    DEFAULT_DOWNLINK,
    PAYLOAD_BYTES,
    LinkBudgetError,
    StreamRequest,
    TxbufBackoff,
    frame_bytes,
    link_budget,
    plan_downlink,
    plan_streams,
    plan_uplink,
)


def test_payload_table_matches_pymavlink():
    for name, size in PAYLOAD_BYTES.items():
        cls = getattr(mavlink2, f"MAVLink_{name.lower()}_message")
        assert cls.unpacker.size == size, name


def test_frame_size_is_payload_plus_12_bytes_on_the_wire():
    mav = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    hb = mav.heartbeat_encode(13, 12, 1, 2, 3).pack(mav)
    sp = mav.set_position_target_local_ned_encode(
        1, 1, 1, 1, 2503, 0, 0, 0, 0.5, 0.1, 0.0, 0, 0, 0, 1.0, 0
    ).pack(mav)
    assert len(hb) == frame_bytes("HEARTBEAT") == 21
    assert len(sp) == frame_bytes("SET_POSITION_TARGET_LOCAL_NED") == 65
    assert frame_bytes("HEARTBEAT", signed=True) == 34
    with pytest.raises(LinkBudgetError, match="unknown MAVLink message 'NOPE'"):
        frame_bytes("NOPE")


def test_default_plan_stays_under_half_of_a_57600_downlink():
    plan = plan_downlink()
    assert plan.capacity_bytes_s == 5760.0
    assert plan.fits and plan.total_bytes_s <= 0.5 * 5760
    assert plan.rate_hz("HEARTBEAT") == 1.0
    assert plan.rate_hz("LOCAL_POSITION_NED") == 10.0  # enough for a 10 Hz ground loop
    for req in DEFAULT_DOWNLINK:
        assert req.min_rate_hz <= plan.rate_hz(req.message) <= req.rate_hz


def test_a_slow_radio_scales_low_priority_streams_first():
    plan = plan_downlink(baud=19200)  # 1920 B/s, budget 960 B/s
    assert plan.total_bytes_s == pytest.approx(960.0)
    assert plan.rate_hz("LOCAL_POSITION_NED") == 10.0
    assert 1.0 < plan.rate_hz("ATTITUDE") < 10.0  # tier 2 partly scaled
    assert plan.rate_hz("ATTITUDE_QUATERNION") == 0.0  # tier 3 at its floor
    assert plan.rate_hz("GPS_RAW_INT") == 0.5
    streams = {s.message: s for s in plan.streams}
    assert streams["ATTITUDE_QUATERNION"].interval_us == -1
    assert streams["GPS_RAW_INT"].interval_us == 2_000_000


def test_a_budget_too_small_for_the_floors_says_so():
    with pytest.raises(LinkBudgetError, match=r"downlink: fixed streams and minimum rates need"):
        plan_downlink(baud=2400)
    with pytest.raises(LinkBudgetError, match="share"):
        plan_downlink(share=0.0)
    with pytest.raises(LinkBudgetError, match="twice"):
        plan_streams(
            "downlink", 5760, [StreamRequest("HEARTBEAT", 1), StreamRequest("HEARTBEAT", 2)]
        )
    with pytest.raises(LinkBudgetError, match="ATTITUDE: min rate"):
        StreamRequest("ATTITUDE", 5.0, min_rate_hz=6.0)


@settings(max_examples=60, deadline=None)
@given(
    baud=st.sampled_from([9600, 19200, 38400, 57600, 115200, 230400, 921600]),
    share=st.floats(min_value=0.05, max_value=1.0),
)
def test_any_plan_either_fits_its_share_or_refuses(baud, share):
    try:
        plan = plan_downlink(baud=baud, share=share)
    except LinkBudgetError:
        return
    assert plan.total_bytes_s <= share * baud / 10 + 1e-6
    for req, alloc in zip(DEFAULT_DOWNLINK, plan.streams, strict=True):
        assert req.min_rate_hz - 1e-9 <= alloc.rate_hz <= req.rate_hz + 1e-9
        # a stream is either off or at a rate SET_MESSAGE_INTERVAL can express sensibly
        assert alloc.rate_hz == 0.0 or alloc.rate_hz >= 1e-3
        assert alloc.interval_us == -1 or 0 < alloc.interval_us <= 1_000_000_000


def test_velocity_setpoints_fit_the_uplink_and_cost_what_the_reference_says():
    up10 = plan_uplink(setpoint_rate_hz=10)
    assert up10.fits
    assert up10.rate_hz("SET_POSITION_TARGET_LOCAL_NED") == 10
    sp = "SET_POSITION_TARGET_LOCAL_NED"
    cost = plan_uplink(setpoint_rate_hz=20).rate_hz(sp) * frame_bytes(sp)
    assert cost == 1300.0  # about 23 % of a 57600 uplink
    assert 0.22 < cost / 5760 < 0.24
    # a transport that re-sends at 20 Hz costs 20 Hz even with a 10 Hz controller
    # MAVSDK sends each setpoint and re-sends on its own timer: up to the sum on the air
    assert plan_uplink(setpoint_rate_hz=10, resend_floor_hz=20).rate_hz(sp) == 30


def test_100_hz_attitude_rate_setpoints_do_not_fit_57600():
    budget = link_budget(setpoint_rate_hz=100, setpoint_message=ATTITUDE_RATE_SETPOINT_MESSAGE)
    assert not budget.uplink.fits
    assert budget.uplink.streams_bytes_s > 0.5 * 5760
    assert budget.uplink.rate_hz(ATTITUDE_RATE_SETPOINT_MESSAGE) * 51 == 5100
    assert budget.air_utilisation > 1.0  # not even the shared air carries it with telemetry
    assert not budget.fits
    # the same stream over a wired 921600 companion link is fine
    wired = link_budget(
        baud=921600,
        setpoint_rate_hz=100,
        setpoint_message=ATTITUDE_RATE_SETPOINT_MESSAGE,
        air_rate_kbps=None,
    )
    assert wired.fits and wired.air_utilisation is None
    assert wired.uplink.streams_bytes_s / wired.uplink.capacity_bytes_s < 0.06


def test_txbuf_backoff_follows_px4():
    b = TxbufBackoff(timeout_s=5.0)
    assert b.multiplier(0.0) == 1.0
    for k in range(3):
        b.on_radio_status(20, float(k))  # < 25 %: x 0.8 each
    assert b.multiplier(2.5) == pytest.approx(0.512)
    b.on_radio_status(30, 3.0)  # < 35 %: x 0.975
    assert b.multiplier(3.0) == pytest.approx(0.4992)
    b.on_radio_status(40, 4.0)  # 35..50 %: unchanged
    assert b.multiplier(4.0) == pytest.approx(0.4992)
    b.on_radio_status(80, 5.0)  # > 50 %: x 1.025
    assert b.multiplier(5.0) == pytest.approx(0.51168)
    assert b.scaled_rate_hz(10.0, 5.0, floor_hz=2.0) == pytest.approx(5.1168)
    for k in range(40):
        b.on_radio_status(0, 6.0 + k * 0.1)
    assert b.multiplier(10.0) == 0.05  # internal 0.01 floor, applied floor 0.05
    assert b.scaled_rate_hz(10.0, 10.0, floor_hz=2.0) == 2.0
    assert b.multiplier(15.5) == 1.0  # RADIO_STATUS silent for more than 5 s: reset
    with pytest.raises(LinkBudgetError, match="percentage"):
        b.on_radio_status(120, 16.0)


def test_cli_budget_json_is_one_object_with_per_message_figures(capsys):
    assert gcs_main(["link", "budget", "--json"]) == 0
    out = capsys.readouterr().out
    assert out.count("\n") == 1
    data = json.loads(out)
    assert data["fits"] is True
    down = {s["message"]: s for s in data["downlink"]["streams"]}
    assert down["HEARTBEAT"]["bytes_s"] == 21.0
    assert data["downlink"]["total_bytes_s"] <= data["downlink"]["budget_bytes_s"] == 2880.0
    assert data["uplink"]["streams"][2]["message"] == "SET_POSITION_TARGET_LOCAL_NED"


def test_cli_budget_reports_what_does_not_fit_and_bad_arguments(capsys):
    rc = gcs_main(["link", "budget", "--setpoint-kind", "attitude-rate", "--setpoint-rate", "100"])
    out = capsys.readouterr().out
    assert rc == 1 and "uplink" in out and "DOES NOT FIT" in out
    with pytest.raises(SystemExit):
        gcs_main(["link", "budget", "--share", "1.5"])
    assert "must be in (0, 1], got 1.5" in capsys.readouterr().err
    assert gcs_main(["link", "budget", "--baud", "2400"]) == 2
    assert "raise the baud rate or the share" in capsys.readouterr().err


def test_cli_budget_counts_mavsdk_offboard_resend_by_default(capsys):
    """MAVSDK re-sends the last setpoint at 20 Hz (offboard_impl.h SEND_INTERVAL_S = 0.05):
    the default uplink is 10 + 20 Hz x 65 B = 1950 B/s, 39.6 % of 57600 baud with the
    heartbeat, RADIO_STATUS and the reserve; the air 62.0 %. --resend-floor 0: 17.0 %."""
    assert gcs_main(["link", "budget", "--baud", "57600", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    sp = data["uplink"]["streams"][2]
    assert sp["rate_hz"] == 30.0 and sp["bytes_s"] == 1950.0
    assert data["uplink"]["total_bytes_s"] == pytest.approx(2280.0)
    assert data["uplink"]["total_bytes_s"] / 5760.0 == pytest.approx(0.396, abs=5e-4)
    assert data["air_utilisation"] == pytest.approx(0.620, abs=5e-4)
    assert data["resend_floor_hz"] == 20.0
    assert gcs_main(["link", "budget", "--resend-floor", "0", "--json"]) == 0
    bare = json.loads(capsys.readouterr().out)
    assert bare["uplink"]["total_bytes_s"] / 5760.0 == pytest.approx(0.170, abs=5e-4)
    # ... and the text output and --help say so
    assert gcs_main(["link", "budget"]) == 0
    assert "20 Hz MAVSDK offboard re-send" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        gcs_main(["link", "budget", "--help"])
    helptext = " ".join(capsys.readouterr().out.split())
    assert "counts MAVSDK's offboard re-send by default" in helptext
    assert "(default 20: MAVSDK offboard's timer" in helptext


def test_cli_budget_bad_input_is_the_problems_shape_under_json(capsys):
    assert gcs_main(["link", "budget", "--baud", "2400", "--json"]) == 2
    obj = json.loads(capsys.readouterr().out)
    assert obj["ok"] is False and "raise the baud rate or the share" in obj["problems"][0]["msg"]

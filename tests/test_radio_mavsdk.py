"""MAVSDK over the emulated SiK radio to the MAVLink simulator: discover, budget, arm, measure.

The simulator serves `--serial <link-a>:57600`, MAVSDK connects to `serial://<link-b>:57600`,
the radio between them has 5 % random loss and 100 ms latency. The link budget is applied with
SET_MESSAGE_INTERVAL; link use is then measured on the emulator's serial lines.
"""

from __future__ import annotations

import asyncio
import contextlib
import time

import pytest
from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync
from mavsdk.plugins.offboard import VelocityNedYaw

from bench.radio_kit import SerialSimulator
from gcs.offboard.link_budget import TxbufBackoff, link_budget
from gcs.offboard.link_budget_mavsdk import apply_stream_plan, follow_radio_status, radio_system
from gcs.offboard.mavsdk_lifetime import destroy_mavsdk, destroy_plugins
from sim_bridge.radio_link import RadioLinkConfig
from sim_bridge.radio_process import RadioEmulatorProcess

pytestmark = [pytest.mark.mavlink, pytest.mark.realtime]  # the radio budget per wall second

SHARE = 0.5
CAPACITY_B_S = 5760.0




def _line_bytes(counters: dict) -> tuple[int, int]:
    """(downlink, uplink) bytes on the serial lines into the hosts, RADIO_STATUS included."""
    rs = counters["radio_status"]
    down = counters["a_to_b"]["bytes_delivered"] + rs["b"]["bytes"]
    up = counters["b_to_a"]["bytes_delivered"] + rs["a"]["bytes"]
    return down, up


async def _count_updates(gen, seconds: float) -> int:
    n = 0
    t_end = time.monotonic() + seconds
    try:
        async for _ in gen:
            n += 1
            if time.monotonic() >= t_end:
                break
    finally:
        await gen.aclose()  # unsubscribe now, while MAVSDK is still alive
    return n


@pytest.fixture
def radio_and_sim(request, tmp_path):
    loss = getattr(request, "param", 0.05)
    link_a, link_b = tmp_path / "ttyVehicle", tmp_path / "ttyGcs"
    config = RadioLinkConfig(loss=loss, latency_s=0.1, seed=5)
    emu = RadioEmulatorProcess(config, str(link_a), str(link_b)).start()
    try:
        with SerialSimulator(str(link_a)):
            yield emu, str(link_b)
    finally:
        emu.stop()


async def test_mavsdk_flies_offboard_over_the_radio_within_the_budget(radio_and_sim):
    emu, link_b = radio_and_sim
    budget = link_budget(baud=57600, share=SHARE, setpoint_rate_hz=10.0, resend_floor_hz=20.0)
    assert budget.fits

    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    handle = await mavsdk.add_any_connection(f"serial://{link_b}:57600")
    try:
        await _fly_and_measure(mavsdk, emu, budget)
    finally:
        await mavsdk.remove_connection(handle)
        destroy_mavsdk(mavsdk)  # never leave it to the GC: its destructor aborts mid-test


async def _fly_and_measure(mavsdk, emu, budget) -> None:
    system = await mavsdk.first_autopilot(timeout_s=20)
    assert system is not None, "no autopilot discovered over the radio"

    results = await apply_stream_plan(system, budget.downlink)
    assert results and all(r.accepted for r in results), [(r.message, r.result) for r in results]

    radio = await radio_system(mavsdk)
    assert radio is not None, "the ground radio's RADIO_STATUS never reached MAVSDK"
    backoff = TxbufBackoff()
    statuses: list[dict] = []
    follower = asyncio.create_task(follow_radio_status(radio, backoff, on_status=statuses.append))

    telemetry = TelemetryAsync(system)
    health_updates = telemetry.subscribe_health()
    async for health in health_updates:
        if health.is_armable and health.is_local_position_ok:
            break
    await health_updates.aclose()
    action, offboard = ActionAsync(system), OffboardAsync(system)
    await action.arm()

    async def setpoints(seconds: float, down_m_s: float = -0.3) -> None:  # ground loop, 10 Hz
        t_end = time.monotonic() + seconds
        while time.monotonic() < t_end:
            await offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, down_m_s, 0.0))
            await asyncio.sleep(0.1)

    await setpoints(1.5, down_m_s=0.0)  # PX4 wants >= 2 Hz of setpoints for ~1 s first
    await offboard.start()
    await setpoints(2.0)  # let the new stream rates settle
    window_s = 8.0
    down0, up0 = _line_bytes(emu.counters())
    t0 = time.monotonic()
    streamer = asyncio.create_task(setpoints(window_s))
    lpn_updates = await _count_updates(telemetry.subscribe_position_velocity_ned(), window_s)
    await streamer
    elapsed = time.monotonic() - t0
    down1, up1 = _line_bytes(emu.counters())
    down_b_s, up_b_s = (down1 - down0) / elapsed, (up1 - up0) / elapsed

    await offboard.stop()  # Hold; the vehicle is 3 m up, the fixture ends the simulation
    follower.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await follower
    destroy_plugins(telemetry, action, offboard)  # before the instance: mavsdk_lifetime

    print(
        f"downlink {down_b_s:.0f} B/s, uplink {up_b_s:.0f} B/s, LPN {lpn_updates / elapsed:.1f} Hz"
    )
    assert down_b_s <= SHARE * CAPACITY_B_S
    assert up_b_s <= SHARE * CAPACITY_B_S
    # the plan is in force: 10 Hz local position (PX4's Normal profile sends 1 Hz), 5 % lost
    assert lpn_updates / elapsed > 7.0
    # and the downlink carries about what was planned (streams, less loss, plus acks)
    assert 0.75 * budget.downlink.streams_bytes_s < down_b_s < budget.downlink.total_bytes_s
    # MAVSDK re-sends setpoints at 20 Hz whatever the ground loop's rate: 65 B x ~20 Hz
    assert 0.8 * 1300 < up_b_s < budget.uplink.total_bytes_s
    # the ground radio's host -> air buffer never fills: RADIO_STATUS txbuf (free %, in 8-byte
    # steps) measured 99-100 over 40 reports, the last one 99 in a third of the runs (a
    # setpoint frame queued at that instant: 65 B are 3 %); 90 allows three queued frames,
    # far above PX4's first reaction at < 50 % (TxbufBackoff)
    assert statuses and min(s["txbuf"] for s in statuses) >= 90, [s["txbuf"] for s in statuses]
    assert backoff.multiplier(time.monotonic()) == 1.0
    assert emu.error is None


@pytest.mark.parametrize("radio_and_sim", [0.3], indirect=True)
async def test_the_budget_gets_through_a_30_percent_lossy_radio(radio_and_sim):
    emu, link_b = radio_and_sim
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    handle = await mavsdk.add_any_connection(f"serial://{link_b}:57600")
    try:
        system = await mavsdk.first_autopilot(timeout_s=30)
        assert system is not None, "no autopilot discovered over a 30 % lossy radio"
        plan = link_budget().downlink
        results = await apply_stream_plan(system, plan)
    finally:
        await mavsdk.remove_connection(handle)
        destroy_mavsdk(mavsdk)  # never leave it to the GC: its destructor aborts mid-test
    accepted = sum(r.accepted for r in results)
    # command and ack each cross 30 % loss; with MAVSDK's retransmissions and 3 attempts
    # a stream is left unacknowledged with probability ~1e-4
    # all but RADIO_STATUS (the radio sends it) and HEARTBEAT (fixed 1 Hz: PX4 refuses it)
    wanted = len(plan.streams) - 2
    assert accepted == len(results) == wanted, [(r.message, r.result) for r in results]
    assert emu.counters()["a_to_b"]["air_loss_fraction"] > 0.2

"""The MAVLink parameter protocol over the vehicle's live ParamSet.

PARAM_REQUEST_LIST (re)starts one pass over every index per link, as PX4's
``_send_all_index = 0`` does: a request during a pass restarts it, never queues a second
copy, so 200 requests give at most one pass more than the parameters sent so far. A pass
sends at most ``PARAMS_PER_POLL`` per loop iteration, within the link's byte budget.
PARAM_REQUEST_READ by name or index; PARAM_SET checks the type, applies the value through
``core.set_param`` (which validates it) and echoes the new PARAM_VALUE on every link, or
refuses with an ERROR STATUSTEXT and the unchanged value. INT32 values travel bytewise in the
float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE), as PX4 does. The endpoint checks
targets first (exact system id, as PX4's mavlink_parameters.cpp).
"""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable
from typing import Any

from airframe.params import ParamError, ParamType, float_bits_to_int32, int32_to_float_bits
from sim_bridge.autopilot import Severity
from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.links import Link, Outbox

log = logging.getLogger("sim_bridge.mavlink")

PARAMS_PER_POLL = 25

Handler = Callable[[Link, Any, float], None]


def _param_name(raw: Any) -> str:
    if isinstance(raw, bytes):
        raw = raw.decode("ascii", "replace")
    return str(raw).split("\x00", 1)[0]


class ParamProtocol:
    """Serves the core's parameters; ``service(link)`` drains that link's list request.

    core: the SimCore (``params``, ``set_param``); outbox: PARAM_VALUE echoes and STATUSTEXT.
    """

    def __init__(self, core: Any, outbox: Outbox):
        self.core = core
        self.outbox = outbox
        self._queues: dict[Link, deque[int]] = {}

    @property
    def params(self):
        """The vehicle's live ParamSet."""
        return self.core.params

    def handlers(self) -> dict[int, Handler]:
        """Message id -> handler for the parameter messages."""
        m = mavlink
        return {
            m.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self.on_request_list,
            m.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self.on_request_read,
            m.MAVLINK_MSG_ID_PARAM_SET: self.on_set,
        }

    def _queue(self, link: Link) -> deque[int]:
        return self._queues.setdefault(link, deque())

    def value_msg(self, name: str):
        """PARAM_VALUE of ``name`` as it is now."""
        params = self.params
        value = params.get(name)
        ptype = params.type_of(name)
        wire = int32_to_float_bits(int(value)) if ptype is ParamType.INT32 else float(value)
        return mavlink.MAVLink_param_value_message(
            name.encode("ascii"), wire, int(ptype), len(params), params.index_of(name))

    def on_request_list(self, link: Link, msg: Any, now: float) -> None:
        """PARAM_REQUEST_LIST: (re)start this link's pass over every parameter at index 0."""
        queue = self._queue(link)
        if queue:
            log.debug("%s: PARAM_REQUEST_LIST during a pass: restarting it", link.name)
        else:
            log.info("%s: PARAM_REQUEST_LIST from %d/%d (%d parameters)", link.name,
                     msg.get_srcSystem(), msg.get_srcComponent(), len(self.params))
        queue.clear()
        queue.extend(range(len(self.params)))

    def service(self, link: Link) -> None:
        """Send the next queued PARAM_VALUEs of ``link`` (budget and per-poll limits)."""
        queue = self._queues.get(link)
        if not queue:
            return
        sent = 0
        while queue and sent < PARAMS_PER_POLL:
            if not link.has_budget(40):
                return
            idx = queue.popleft()
            if idx < len(self.params):
                name, _, _ = self.params.by_index(idx)
                link.send(self.value_msg(name))
                sent += 1

    def on_request_read(self, link: Link, msg: Any, now: float) -> None:
        """PARAM_REQUEST_READ by index (>= 0) or by name."""
        params = self.params
        name = _param_name(msg.param_id)
        if msg.param_index >= 0:
            if msg.param_index >= len(params):
                log.warning("%s: PARAM_REQUEST_READ index %d out of range", link.name,
                            msg.param_index)
                return
            name = params.by_index(msg.param_index)[0]
        elif name not in params:
            log.warning("%s: PARAM_REQUEST_READ unknown parameter %r", link.name, name)
            return
        link.send(self.value_msg(name))

    def on_set(self, link: Link, msg: Any, now: float) -> None:
        """PARAM_SET: type-checked, validated by the core, echoed on every link."""
        params = self.params
        name = _param_name(msg.param_id)
        log.info("%s: PARAM_SET %s = %r (type %d) from %d/%d", link.name, name, msg.param_value,
                 msg.param_type, msg.get_srcSystem(), msg.get_srcComponent())
        if name not in params:  # PX4 mavlink_parameters.cpp: PARAM_ERROR DOES_NOT_EXIST
            link.send(mavlink.MAVLink_param_error_message(
                msg.get_srcSystem(), msg.get_srcComponent(), name.encode(), -1,
                mavlink.MAV_PARAM_ERROR_DOES_NOT_EXIST))
            return
        ptype = params.type_of(name)
        if msg.param_type != int(ptype):
            given = ParamType(msg.param_type).name if msg.param_type in (6, 9) else str(
                msg.param_type)
            self.outbox.statustext(
                Severity.ERROR,
                f"Param set refused: {name} is {ptype.name}, got type {given}",
            )
            link.send(self.value_msg(name))
            return
        value: float | int
        if ptype is ParamType.INT32:
            value = float_bits_to_int32(msg.param_value)
        else:
            value = float(msg.param_value)
        try:
            self.core.set_param(name, value)
        except (ParamError, KeyError, ValueError) as exc:
            self.outbox.statustext(Severity.ERROR, f"Param set refused: {exc}")
            link.send(self.value_msg(name))
            return
        self.outbox.broadcast(self.value_msg(name))

"""The MAVLink mission protocol (mission, geofence and rally types) and mission progress reports.

Mission items go to the autopilot (which validates and flies them); geofence (type 1: PX4's
MAV_CMD_NAV_FENCE_* items) and rally (type 2: MAV_CMD_NAV_RALLY_POINT) uploads are checked
for their item kinds and stored, as PX4's ``mavlink_mission.cpp`` stores them in dataman,
downloaded back unchanged, and handed to the autopilot, which enforces the fence and returns
to rally points (``sim_bridge.autopilot.fence_rally``). A mission outside the fence is
acknowledged ACCEPTED, as PX4 does, and then refused by the feasibility check.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT per item (re-requested after
``MISSION_RETRY_S``, cancelled after ``MISSION_MAX_RETRIES``) -> MISSION_ACK with the
autopilot's verdict (``MissionUploadError.result``); count 0 clears. Download:
MISSION_REQUEST_LIST -> MISSION_COUNT, MISSION_REQUEST(_INT) -> MISSION_ITEM(_INT). Progress:
MISSION_ITEM_REACHED for each reached item and MISSION_CURRENT whenever (seq, state) changes,
on every link.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from sim_bridge.autopilot import Autopilot, MissionItem, MissionUploadError, Severity
from sim_bridge.mavlink.dialect import mavlink
from sim_bridge.mavlink.links import Link, Outbox

log = logging.getLogger("sim_bridge.mavlink")

MISSION_RETRY_S = 0.5
MISSION_MAX_RETRIES = 5
MISSION_MAX_ITEMS = 1000
FENCE_COMMANDS = frozenset({5000, 5001, 5002, 5003, 5004})
"""MAV_CMD_NAV_FENCE_RETURN_POINT, _POLYGON_VERTEX_INCLUSION/_EXCLUSION, _CIRCLE_INCL/EXCL."""
RALLY_COMMANDS = frozenset({5100})
"""MAV_CMD_NAV_RALLY_POINT."""

Handler = Callable[[Link, Any, float], None]


@dataclass
class MissionUpload:
    """An upload in progress on one link (times are wall-clock seconds)."""

    count: int
    mission_type: int
    peer: tuple[int, int]
    items: list[MissionItem] = field(default_factory=list)
    last_request_s: float = 0.0
    retries: int = 0


class MissionProtocol:
    """Mission upload/download per link, and progress reports to every link.

    autopilot: holds and flies the mission; outbox: broadcasts to every link (reached,
    current, STATUSTEXT); build_current: builds MISSION_CURRENT as of now.
    """

    def __init__(self, autopilot: Autopilot, outbox: Outbox, build_current: Callable[[], Any]):
        self.autopilot = autopilot
        self.outbox = outbox
        self.build_current = build_current
        self._uploads: dict[Link, MissionUpload] = {}
        self._last_current: tuple[int, int] | None = None
        self.stored: dict[int, list[MissionItem]] = {
            mavlink.MAV_MISSION_TYPE_FENCE: [], mavlink.MAV_MISSION_TYPE_RALLY: []}
        """The geofence (1) and rally (2) items as uploaded."""

    def _items_of(self, mtype: int) -> list[MissionItem] | None:
        if mtype == mavlink.MAV_MISSION_TYPE_MISSION:
            return list(self.autopilot.mission_items)
        return self.stored.get(mtype)

    def handlers(self) -> dict[int, Handler]:
        """Message id -> handler for the mission messages."""
        m = mavlink
        return {
            m.MAVLINK_MSG_ID_MISSION_COUNT: self.on_count,
            m.MAVLINK_MSG_ID_MISSION_ITEM_INT: self.on_item,
            m.MAVLINK_MSG_ID_MISSION_ITEM: self.on_item,
            m.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: self.on_request_list,
            m.MAVLINK_MSG_ID_MISSION_REQUEST_INT: self.on_request,
            m.MAVLINK_MSG_ID_MISSION_REQUEST: self.on_request,
            m.MAVLINK_MSG_ID_MISSION_ACK: self.on_ack,
            m.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: self.on_clear,
            m.MAVLINK_MSG_ID_MISSION_SET_CURRENT: self.on_set_current,
        }

    # -- upload
    def on_count(self, link: Link, msg: Any, now: float) -> None:
        """MISSION_COUNT: start an upload (0 clears the mission)."""
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        mtype = getattr(msg, "mission_type", 0)
        log.info("%s: MISSION_COUNT %d (type %d) from %d/%d", link.name, msg.count, mtype, *peer)
        if self._items_of(mtype) is None:
            link.send(mavlink.MAVLink_mission_ack_message(
                peer[0], peer[1], mavlink.MAV_MISSION_UNSUPPORTED, mtype))
            return
        if msg.count == 0:
            self._uploads.pop(link, None)
            self._clear(mtype)
            link.send(mavlink.MAVLink_mission_ack_message(
                peer[0], peer[1], mavlink.MAV_MISSION_ACCEPTED, mtype))
            return
        if msg.count > MISSION_MAX_ITEMS:
            link.send(mavlink.MAVLink_mission_ack_message(
                peer[0], peer[1], mavlink.MAV_MISSION_NO_SPACE, mtype))
            return
        self._uploads[link] = MissionUpload(count=msg.count, mission_type=mtype, peer=peer)
        self._request_item(link, 0, now)

    def _request_item(self, link: Link, seq: int, now: float) -> None:
        up = self._uploads[link]
        up.last_request_s = now
        link.send(mavlink.MAVLink_mission_request_int_message(
            up.peer[0], up.peer[1], seq, up.mission_type))

    def on_item(self, link: Link, msg: Any, now: float) -> None:
        """MISSION_ITEM(_INT) of an upload: store it, request the next, or finish."""
        up = self._uploads.get(link)
        peer = (msg.get_srcSystem(), msg.get_srcComponent())
        if up is None:
            return
        expected = len(up.items)
        if msg.seq != expected:
            if msg.seq < expected:
                return  # a duplicate of an item we already have
            self._request_item(link, expected, now)
            return
        if msg.get_msgId() == mavlink.MAVLINK_MSG_ID_MISSION_ITEM_INT:
            lat, lon = msg.x * 1e-7, msg.y * 1e-7
        else:
            lat, lon = float(msg.x), float(msg.y)
        up.items.append(MissionItem(
            seq=msg.seq, frame=msg.frame, command=msg.command, param1=msg.param1,
            param2=msg.param2, param3=msg.param3, param4=msg.param4, lat_deg=lat,
            lon_deg=lon, alt_m=float(msg.z), autocontinue=bool(msg.autocontinue)))
        up.retries = 0
        if len(up.items) < up.count:
            self._request_item(link, len(up.items), now)
            return
        del self._uploads[link]
        if up.mission_type in self.stored:
            self._store(link, up, peer)
            return
        try:
            self.autopilot.set_mission(up.items)
        except MissionUploadError as exc:
            log.warning("%s: mission rejected: %s", link.name, exc)
            self.outbox.statustext(Severity.CRITICAL, f"Mission rejected: {exc}")
            link.send(mavlink.MAVLink_mission_ack_message(
                peer[0], peer[1], int(exc.result), up.mission_type))
            return
        log.info("%s: mission of %d items accepted", link.name, len(up.items))
        link.send(mavlink.MAVLink_mission_ack_message(
            peer[0], peer[1], mavlink.MAV_MISSION_ACCEPTED, up.mission_type))
        self._last_current = None

    def _store(self, link: Link, up: MissionUpload, peer: tuple[int, int]) -> None:
        """A finished geofence or rally upload: item kinds checked, then stored."""
        allowed = FENCE_COMMANDS if up.mission_type == mavlink.MAV_MISSION_TYPE_FENCE else (
            RALLY_COMMANDS)
        bad = [it.seq for it in up.items if it.command not in allowed]
        if bad:
            log.warning("%s: type %d upload has foreign items %s", link.name, up.mission_type,
                        bad)
            link.send(mavlink.MAVLink_mission_ack_message(
                peer[0], peer[1], mavlink.MAV_MISSION_UNSUPPORTED, up.mission_type))
            return
        self.stored[up.mission_type] = list(up.items)
        self._apply(up.mission_type)
        log.info("%s: %d items of type %d stored", link.name, len(up.items), up.mission_type)
        link.send(mavlink.MAVLink_mission_ack_message(
            peer[0], peer[1], mavlink.MAV_MISSION_ACCEPTED, up.mission_type))

    def _clear(self, mtype: int) -> None:
        if mtype in (mavlink.MAV_MISSION_TYPE_MISSION, mavlink.MAV_MISSION_TYPE_ALL):
            self.autopilot.clear_mission()
        for kind in self.stored:
            if mtype in (kind, mavlink.MAV_MISSION_TYPE_ALL):
                self.stored[kind] = []
                self._apply(kind)

    def _apply(self, mtype: int) -> None:
        """Hand the stored geofence or rally items to the autopilot, which enforces them."""
        if mtype == mavlink.MAV_MISSION_TYPE_FENCE:
            self.autopilot.set_geofence(self.stored[mtype])
        elif mtype == mavlink.MAV_MISSION_TYPE_RALLY:
            self.autopilot.set_rally_points(self.stored[mtype])

    def service(self, link: Link, now: float) -> None:
        """Re-request a missing item after MISSION_RETRY_S; cancel after MISSION_MAX_RETRIES."""
        up = self._uploads.get(link)
        if up is None or now - up.last_request_s < MISSION_RETRY_S:
            return
        if up.retries >= MISSION_MAX_RETRIES:
            log.warning("%s: mission upload timed out at item %d", link.name, len(up.items))
            link.send(mavlink.MAVLink_mission_ack_message(
                up.peer[0], up.peer[1], mavlink.MAV_MISSION_OPERATION_CANCELLED,
                up.mission_type))
            del self._uploads[link]
            return
        up.retries += 1
        self._request_item(link, len(up.items), now)

    # -- download and management
    def on_request_list(self, link: Link, msg: Any, now: float) -> None:
        """MISSION_REQUEST_LIST: the item count of that mission type."""
        mtype = getattr(msg, "mission_type", 0)
        items = self._items_of(mtype)
        count = len(items) if items is not None else 0
        link.send(mavlink.MAVLink_mission_count_message(
            msg.get_srcSystem(), msg.get_srcComponent(), count, mtype))

    def on_request(self, link: Link, msg: Any, now: float) -> None:
        """MISSION_REQUEST(_INT): the item, in the float or int form asked for."""
        mtype = getattr(msg, "mission_type", 0)
        items = self._items_of(mtype) or []
        if not 0 <= msg.seq < len(items):
            link.send(mavlink.MAVLink_mission_ack_message(
                msg.get_srcSystem(), msg.get_srcComponent(), mavlink.MAV_MISSION_INVALID_SEQUENCE,
                mtype))
            return
        it = items[msg.seq]
        current = int(mtype == mavlink.MAV_MISSION_TYPE_MISSION
                      and msg.seq == self.autopilot.mission_current)
        if msg.get_msgId() == mavlink.MAVLINK_MSG_ID_MISSION_REQUEST:
            out = mavlink.MAVLink_mission_item_message(
                msg.get_srcSystem(), msg.get_srcComponent(), it.seq, it.frame, it.command, current,
                int(it.autocontinue), it.param1, it.param2, it.param3, it.param4, it.lat_deg,
                it.lon_deg, it.alt_m, mtype)
        else:
            out = mavlink.MAVLink_mission_item_int_message(
                msg.get_srcSystem(), msg.get_srcComponent(), it.seq, it.frame, it.command, current,
                int(it.autocontinue), it.param1, it.param2, it.param3, it.param4,
                int(round(it.lat_deg * 1e7)), int(round(it.lon_deg * 1e7)), it.alt_m, mtype)
        link.send(out)

    def on_ack(self, link: Link, msg: Any, now: float) -> None:
        """MISSION_ACK from the ground (end of a download): logged."""
        log.info("%s: MISSION_ACK %d from %d/%d", link.name, msg.type, msg.get_srcSystem(),
                 msg.get_srcComponent())

    def on_clear(self, link: Link, msg: Any, now: float) -> None:
        """MISSION_CLEAR_ALL."""
        mtype = getattr(msg, "mission_type", 0)
        log.info("%s: MISSION_CLEAR_ALL (type %d) from %d/%d", link.name, mtype,
                 msg.get_srcSystem(), msg.get_srcComponent())
        self._clear(mtype)
        link.send(mavlink.MAVLink_mission_ack_message(
            msg.get_srcSystem(), msg.get_srcComponent(), mavlink.MAV_MISSION_ACCEPTED, mtype))

    def on_set_current(self, link: Link, msg: Any, now: float) -> None:
        """MISSION_SET_CURRENT (no reply but the next MISSION_CURRENT)."""
        self.autopilot.set_mission_current(int(msg.seq))
        self._last_current = None

    # -- progress
    def report_progress(self) -> None:
        """MISSION_ITEM_REACHED for each newly reached item; MISSION_CURRENT on a change."""
        for seq in self.autopilot.drain_reached():
            self.outbox.broadcast(mavlink.MAVLink_mission_item_reached_message(seq))
        state = (self.autopilot.mission_current, int(self.autopilot.mission_state))
        if state != self._last_current:
            self._last_current = state
            self.outbox.broadcast(self.build_current())

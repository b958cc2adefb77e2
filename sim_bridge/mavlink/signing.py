"""MAVLink 2 signing on the vehicle's links, as PX4's ``MavlinkSignControl`` (PR 25284) does.

- The key: read at start from the key file (``--signing-key FILE``, PX4's
  ``mavlink/mavlink-signing-key.bin``: 32 key bytes, optionally the 8-byte timestamp) and
  replaced by SETUP_SIGNING (targeted at this vehicle), which is stored back to the same file
  (mode 0600). An all-zero key with timestamp 0 disables signing. With a key active and the
  mode above 0, SETUP_SIGNING is not on the unsigned accept list, so a new key needs a message
  signed with the current one.
- The mode (``--sign-cfg``, PX4's MAV_SIGN_CFG): 0 = signing optional (unsigned accepted),
  1 = required except on USB, 2 = always required. The simulator has no USB link, so 1 and 2
  are the same here. Without a key every message is accepted, as in PX4.
- With a key: every outgoing message is signed (one link id per link); incoming frames must be
  signed with the key, with a timestamp newer than the last one of the same stream (replays are
  refused, see ``common.mavlink_signing``), or be on the accept list: RADIO_STATUS,
  ADSB_VEHICLE, COLLISION. Refused frames are counted (``LinkStats.signing_rejected``) and
  never handled.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

from common.mavlink_signing import (
    advance_timestamp,
    install_signing,
    is_blank,
    key_id,
    load_key_file,
    signing_counters,
    write_key_file,
)
from sim_bridge.mavlink.dialect import mavlink

log = logging.getLogger("sim_bridge.mavlink")

SIGN_OPTIONAL, SIGN_NON_USB, SIGN_ALWAYS = 0, 1, 2
UNSIGNED_ACCEPT_LIST = frozenset({
    mavlink.MAVLINK_MSG_ID_RADIO_STATUS,
    mavlink.MAVLINK_MSG_ID_ADSB_VEHICLE,
    mavlink.MAVLINK_MSG_ID_COLLISION,
})
"""PX4 mavlink_sign_control.cpp ``unsigned_messages``: accepted unsigned whatever the mode."""


def accept_unsigned(mode: int, is_usb: bool, msg_id: int) -> bool:
    """PX4 ``MavlinkSignControl::accept_unsigned`` for a key that is set."""
    if msg_id in UNSIGNED_ACCEPT_LIST:
        return True
    if mode == SIGN_OPTIONAL:
        return True
    if mode == SIGN_NON_USB:
        return is_usb
    return False


class VehicleSigning:
    """The vehicle's signing key and mode, applied to every link.

    key_file: where the key is read from and SETUP_SIGNING stores it (None: in memory only);
    mode: MAV_SIGN_CFG (0, 1, 2).
    """

    def __init__(self, key_file: Path | None, mode: int):
        if mode not in (SIGN_OPTIONAL, SIGN_NON_USB, SIGN_ALWAYS):
            raise ValueError(f"--sign-cfg must be 0, 1 or 2, got {mode}")
        self.key_file = key_file
        self.mode = mode
        self.key: bytes | None = None
        self.timestamp = 0
        self.links: list[Any] = []
        self.setups = 0
        if key_file is not None and key_file.exists():  # PX4 creates it on SETUP_SIGNING
            key, ts = load_key_file(key_file)
            if not is_blank(key, ts):
                self.key, self.timestamp = key, ts
        if self.key is not None:
            log.info("MAVLink signing on (key %s, MAV_SIGN_CFG %d)", key_id(self.key), mode)

    @property
    def active(self) -> bool:
        """True when a key is set (outgoing messages are signed)."""
        return self.key is not None

    def attach(self, link: Any, link_id: int) -> None:
        """Apply the current key to ``link`` (its sender and parser), link id ``link_id``."""
        if link not in self.links:
            self.links.append(link)
        is_usb = False
        install_signing(link.mav, link.parser, self.key, link_id,
                        lambda _mav, msg_id: accept_unsigned(self.mode, is_usb, msg_id),
                        self.timestamp)

    def tick(self, unix_s: float | None = None) -> None:
        """Keep every link's sending timestamp at least the wall clock."""
        if self.key is not None:
            for link in self.links:
                advance_timestamp(link.mav, unix_s)

    def on_setup_signing(self, link: Any, msg: Any, now: float) -> None:
        """SETUP_SIGNING: a new key and initial timestamp for every link (blank: signing off)."""
        key = bytes(msg.secret_key)
        ts = int(msg.initial_timestamp)
        self.setups += 1
        if is_blank(key, ts):
            self.key, self.timestamp = None, 0
            log.info("%s: SETUP_SIGNING from %d/%d: signing off", link.name,
                     msg.get_srcSystem(), msg.get_srcComponent())
        else:
            self.key, self.timestamp = key, ts
            log.info("%s: SETUP_SIGNING from %d/%d: key %s", link.name, msg.get_srcSystem(),
                     msg.get_srcComponent(), key_id(key))
        if self.key_file is not None:
            write_key_file(self.key_file, key, ts)
        for i, each in enumerate(self.links):
            each.parser.signing.stream_timestamps.clear()
            self.attach(each, i)

    def counters(self, link: Any) -> dict[str, int]:
        """pymavlink's signing counters of ``link``'s parser."""
        return signing_counters(link.parser)

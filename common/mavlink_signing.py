"""MAVLink 2 message signing shared by the simulated vehicle and the GCS signing proxy.

Both sides use pymavlink's signing (``MAVLink.signing``: a 32-byte secret key, a 48-bit
timestamp in 10 us units since 2015-01-01 00:00 UTC, one link id per channel, a callback for
the unsigned messages a receiver still accepts). This module adds what pymavlink leaves to the
application:

- the key file: PX4's ``mavlink-signing-key.bin`` layout (32 key bytes, then optionally the
  8-byte little-endian timestamp), created with mode 0600, read only if it is not readable by
  group or others; the key itself is never logged (``key_id`` names a key by its hash);
- the clock: ``timestamp_now()`` and ``advance_timestamp`` keep the sending timestamp at least
  the wall clock, monotonic (pymavlink only adds 1 per message sent);
- ``check_signature``: pymavlink's check in the order the MAVLink C library uses it, the
  signature first and only then the replay rules (pymavlink records a stream's timestamp
  before it compares the signature, so one forged frame with a far-future timestamp would make
  every genuine frame of that stream look replayed).

Replay rules (the MAVLink signing specification, as pymavlink and the C library apply them): a
frame's timestamp must exceed the last one accepted from the same (link id, system,
component) stream; a stream not seen before is accepted only if its timestamp is at most
``NEW_STREAM_WINDOW_10US`` (60 s) behind the receiver's own timestamp.
"""

from __future__ import annotations

import hashlib
import os
import secrets
import stat
import struct
import time
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

SIGNING_EPOCH_UNIX_S = 1_420_070_400
"""2015-01-01 00:00:00 UTC, the origin of MAVLink signing timestamps [s since 1970]."""
KEY_LENGTH = 32
TIMESTAMP_LENGTH = 8
NEW_STREAM_WINDOW_10US = 6_000_000
"""A new stream's first timestamp may lag the receiver's by at most 60 s [10 us]."""
SIGNATURE_BLOCK_LEN = 13
INCOMPAT_FLAG_SIGNED = 0x01


class SigningKeyError(ValueError):
    """A key file is missing, malformed or readable by others; the message names the file."""


def timestamp_now(unix_s: float | None = None) -> int:
    """The signing timestamp of ``unix_s`` (default: now) [10 us since 2015-01-01 UTC]."""
    t = time.time() if unix_s is None else unix_s
    return max(0, int((t - SIGNING_EPOCH_UNIX_S) * 100_000))


def key_id(key: bytes) -> str:
    """A name for ``key`` safe to log or show: the first 8 hex digits of its SHA-256."""
    return hashlib.sha256(key).hexdigest()[:8]


def create_key_file(path: Path | str, key: bytes | None = None) -> bytes:
    """Write a new key (random unless given) to ``path``, mode 0600, refusing to overwrite."""
    path = Path(path)
    key = secrets.token_bytes(KEY_LENGTH) if key is None else key
    if len(key) != KEY_LENGTH:
        raise SigningKeyError(f"a signing key is {KEY_LENGTH} bytes, got {len(key)}")
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        raise SigningKeyError(f"{path}: exists; not overwriting a signing key") from None
    with os.fdopen(fd, "wb") as f:
        f.write(key)
    return key


def write_key_file(path: Path | str, key: bytes, timestamp: int) -> None:
    """Store ``key`` and ``timestamp`` (PX4's layout) in ``path``, mode 0600, replacing it."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "wb") as f:
        f.write(bytes(key) + struct.pack("<Q", int(timestamp)))
    os.replace(tmp, path)


def load_key_file(path: Path | str) -> tuple[bytes, int]:
    """(key, stored timestamp or 0) from ``path``; SigningKeyError if unusable or not 0600."""
    path = Path(path)
    try:
        st = path.stat()
        data = path.read_bytes()
    except OSError as exc:
        raise SigningKeyError(f"{path}: cannot read signing key: {exc.strerror}") from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise SigningKeyError(
            f"{path}: readable by group or others (mode {stat.S_IMODE(st.st_mode):o}); "
            "chmod 600 it")
    if len(data) not in (KEY_LENGTH, KEY_LENGTH + TIMESTAMP_LENGTH):
        raise SigningKeyError(
            f"{path}: a signing key file holds {KEY_LENGTH} bytes (or {KEY_LENGTH} + "
            f"{TIMESTAMP_LENGTH} with a timestamp), got {len(data)}")
    key = data[:KEY_LENGTH]
    ts = struct.unpack("<Q", data[KEY_LENGTH:])[0] if len(data) > KEY_LENGTH else 0
    return key, ts


def is_blank(key: bytes, timestamp: int) -> bool:
    """PX4: an all-zero key with timestamp 0 means "no key" (signing disabled)."""
    return timestamp == 0 and not any(key)


def is_signed_frame(buf: bytes) -> bool:
    """True if ``buf`` starts a MAVLink 2 frame with the signed flag."""
    return len(buf) >= 3 and buf[0] == 0xFD and bool(buf[2] & INCOMPAT_FLAG_SIGNED)


def frame_timestamp(buf: bytes) -> int | None:
    """The signing timestamp [10 us] of one signed MAVLink 2 frame, None if unsigned."""
    if not is_signed_frame(buf) or len(buf) < SIGNATURE_BLOCK_LEN + 12:
        return None
    lo, hi = struct.unpack("<IH", bytes(buf[-12:-6]))
    return lo + (hi << 32)


def check_signature(mav: Any, msgbuf: bytearray, src_system: int, src_component: int) -> bool:
    """pymavlink ``MAVLink.check_signature`` with the signature compared before the replay rules.

    mav: the receiving pymavlink ``MAVLink``; msgbuf: one whole signed frame.
    """
    signing = mav.signing
    h = hashlib.new("sha256")
    h.update(signing.secret_key)
    h.update(msgbuf[:-6])
    if h.digest()[:6] != bytes(msgbuf[-6:]):
        return False
    lo, hi = struct.unpack("<IH", bytes(msgbuf[-12:-6]))
    timestamp = lo + (hi << 32)
    stream = (msgbuf[-13], src_system, src_component)
    last = signing.stream_timestamps.get(stream)
    if last is not None:
        if timestamp <= last:
            mav.replayed_count = getattr(mav, "replayed_count", 0) + 1
            return False
    elif timestamp + NEW_STREAM_WINDOW_10US < signing.timestamp:
        mav.replayed_count = getattr(mav, "replayed_count", 0) + 1
        return False
    signing.stream_timestamps[stream] = timestamp
    signing.timestamp = max(signing.timestamp, timestamp)
    return True


def install_signing(sender: Any, parser: Any, key: bytes | None, link_id: int,
                    allow_unsigned: Callable[[Any, int], bool] | None,
                    initial_timestamp: int = 0, sign_outgoing: bool = True) -> None:
    """Give pymavlink ``sender`` and ``parser`` one signing state (key None: signing off).

    The two share one ``MAVLinkSigning`` so timestamps heard raise the one sent with.
    """
    signing = parser.signing
    if key is None:
        signing.secret_key = None
        signing.sign_outgoing = False
        signing.allow_unsigned_callback = None
    else:
        signing.secret_key = bytes(key)
        signing.link_id = int(link_id) & 0xFF
        signing.sign_outgoing = sign_outgoing
        signing.allow_unsigned_callback = allow_unsigned
        signing.timestamp = max(signing.timestamp, int(initial_timestamp), timestamp_now())
        parser.check_signature = types.MethodType(check_signature, parser)
    sender.signing = signing


def advance_timestamp(mav: Any, unix_s: float | None = None) -> None:
    """Keep ``mav``'s signing timestamp at least the wall clock (monotonic)."""
    if mav.signing.secret_key is not None:
        mav.signing.timestamp = max(mav.signing.timestamp, timestamp_now(unix_s))


def signing_counters(mav: Any) -> dict[str, int]:
    """pymavlink's receive counters of ``mav`` plus the replays this module refused."""
    s = mav.signing
    return {"signed": s.sig_count, "good": s.goodsig_count, "bad": s.badsig_count,
            "unsigned_accepted": s.unsigned_count, "rejected": s.reject_count,
            "replayed": getattr(mav, "replayed_count", 0)}

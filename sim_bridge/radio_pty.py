"""One side of the radio emulator: a raw-mode pseudo-terminal pair and its stable symlink.

The master end is the emulator's (non-blocking); the slave device is the host's (the vehicle's
or the ground's serial port). Our copy of the slave is closed at once, so the master reports EIO
while no host has the device open. `pending` holds the bytes waiting to be written to the host;
the discard counters say what was dropped because no host was attached or it read too slowly.
"""

from __future__ import annotations

import contextlib
import os
import pty
import tty
from pathlib import Path


def check_distinct_links(link_a: str | None, link_b: str | None) -> None:
    """Refuse one symlink path for both sides (ValueError naming the options)."""
    if link_a and link_b and os.path.abspath(link_a) == os.path.abspath(link_b):
        raise ValueError(f"--link-a and --link-b must differ, both are {link_a!r}")


class PtyPort:
    """One pty pair: the master is ours, the slave is the host's device."""

    def __init__(self, side: str, link: str | None):
        self.side = side
        self.link = Path(link) if link else None
        self.master = -1
        self.slave = -1
        self.slave_name = ""
        self.pending = bytearray()
        self.host_present = False
        self.bytes_discarded_no_host = 0
        self.bytes_discarded_host_slow = 0

    def open(self) -> None:
        if self.link is not None and self.link.exists() and not self.link.is_symlink():
            raise FileExistsError(f"{self.link} exists and is not a symlink: not replacing it")
        self.master, self.slave = pty.openpty()
        tty.setraw(self.slave)
        self.slave_name = os.ttyname(self.slave)
        os.set_blocking(self.master, False)
        # Closing our copy of the slave lets the master report EIO while no host has it open.
        os.close(self.slave)
        self.slave = -1
        if self.link is not None:
            self.link.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.link.with_name(f".{self.link.name}.{os.getpid()}.tmp")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self.slave_name)
            os.replace(tmp, self.link)

    @property
    def path(self) -> str:
        return str(self.link) if self.link is not None else self.slave_name

    def close(self) -> None:
        if self.link is not None and self.link.is_symlink():
            with contextlib.suppress(OSError):
                if os.readlink(self.link) == self.slave_name:
                    self.link.unlink()
        if self.master >= 0:
            os.close(self.master)
            self.master = -1

"""Write a file atomically: a reader sees the old content or the new, never half of either.

The data goes to a temporary file in the target's directory (``.<name>.<random>.tmp``), is
flushed and fsync'ed, then renamed over the target with ``os.replace`` (atomic on POSIX and
on Windows within one volume); the directory is fsync'ed after, so the rename survives a
crash where the platform allows it. On any error the temporary file is removed and the
target is left as it was. The target's directory must exist.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_bytes", "atomic_write_text", "fsync_directory"]


def fsync_directory(directory: str | os.PathLike[str]) -> None:
    """Make a rename or unlink in ``directory`` durable (no-op where unsupported)."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):
            os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Replace ``path`` with ``data`` atomically; returns the path written."""
    target = Path(path)
    directory = target.parent
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    fsync_directory(directory)
    return target


def atomic_write_text(
    path: str | os.PathLike[str], text: str, encoding: str = "utf-8"
) -> Path:
    """Replace ``path`` with ``text`` (encoded with ``encoding``, newlines as given)
    atomically; returns the path written."""
    return atomic_write_bytes(path, text.encode(encoding))

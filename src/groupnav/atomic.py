"""Writing files so that a crash, a kill or a full disk never leaves a half-written one.

Each writer fills a temporary file in the destination's folder, flushes and fsyncs it,
then renames it over the destination (atomic on POSIX and Windows) and fsyncs the
folder, so a reader sees either the old file or the complete new one. ``append_line``
is for logs that grow record by record: each line is fsynced as it is written, so a crash
loses at most the line being written.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from groupnav.errors import GroupnavError


def _fsync_dir(folder: Path) -> None:
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:  # folders cannot be opened on some platforms (Windows): the rename is what counts
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", **kwargs) -> Iterator[IO]:
    """A file opened for writing (``mode`` "w" or "wb") that replaces ``path`` only when the
    ``with`` block ends without an exception; on an exception ``path`` is left as it was."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes whole files: mode 'w' or 'wb', got {mode!r}")
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, mode, **kwargs) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def write_text(path: str | Path, text: str) -> None:
    """``path`` replaced atomically by ``text`` (UTF-8)."""
    with atomic_open(path, "w", encoding="utf-8") as f:
        f.write(text)


def write_bytes(path: str | Path, data: bytes) -> None:
    """``path`` replaced atomically by ``data``."""
    with atomic_open(path, "wb") as f:
        f.write(data)


def append_line(path: str | Path, line: str) -> None:
    """``line`` (without its newline) appended to ``path`` and fsynced before returning."""
    with open(path, "a", encoding="utf-8") as f:
        f.write(line + "\n")
        f.flush()
        os.fsync(f.fileno())


def is_safe_name(name: str) -> bool:
    """Whether ``name`` can be one file name's part inside an output folder: no path
    separator, not ``.`` or ``..``, printable."""
    return bool(name) and name not in (".", "..") and not any(c in name for c in "/\\\0") and name.isprintable()


def safe_name(name: str, what: str) -> str:
    """``name``, or an error naming ``what`` it is when it is no safe file name part
    (:func:`is_safe_name`): nothing named by the user may be written outside the folder given."""
    if not is_safe_name(name):
        raise GroupnavError(
            f"{what} {name!r} cannot name an output file: use letters, digits, '-', '_' or '.' with no path separator"
        )
    return name

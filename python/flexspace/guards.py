"""Small guards shared by every reader and entry point: files that are regular and bounded,
numbers that are numbers.

Every path flexspace reads (scenario, sweep file, chunk, fingerprint, result, a file to seal)
goes through :func:`read_regular_bytes`: a FIFO would block the reader until some writer
appears, ``/dev/zero`` would grow without end, a huge file would be read whole before any
check. All three are refused before anything is read, with the path in the message.
"""

from __future__ import annotations

import math
import numbers
import os
import stat
from pathlib import Path

MIB = 1 << 20
TEXT_LIMIT = 16 * MIB  # a scenario, sweep file, fingerprint or controller file: far above any real one


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
        (stat.S_ISDIR, "a folder"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def check_regular_file(path: str | os.PathLike[str], what: str, limit: int = TEXT_LIMIT) -> Path:
    """``path`` if it names a regular file of at most ``limit`` bytes, else ``OSError`` /
    ``ValueError`` naming it (without opening it: opening a FIFO blocks)."""
    path = Path(path)
    st = os.stat(path)  # FileNotFoundError and PermissionError carry the path
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"{path}: is {_kind(st.st_mode)}, not a regular file: a {what} must be a regular file")
    if st.st_size > limit:
        raise ValueError(f"{path}: {st.st_size} bytes is more than a {what} can be ({limit} bytes)")
    return path


def read_regular_bytes(path: str | os.PathLike[str], what: str, limit: int = TEXT_LIMIT) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes. The file is opened without
    blocking and checked on the open descriptor, so a path swapped for a FIFO between the check
    and the open cannot hang the reader either; a file growing while it is read is cut at
    ``limit`` + 1 bytes and refused."""
    path = check_regular_file(path, what, limit)
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise ValueError(f"{path}: is {_kind(st.st_mode)}, not a regular file: a {what} must be a regular file")
        chunks, size = [], 0
        while size <= limit:
            block = os.read(fd, min(MIB, limit + 1 - size))
            if not block:
                break
            chunks.append(block)
            size += len(block)
    finally:
        os.close(fd)
    if size > limit:
        raise ValueError(f"{path}: more than {limit} bytes: larger than a {what} can be")
    return b"".join(chunks)


def read_regular_text(path: str | os.PathLike[str], what: str, limit: int = TEXT_LIMIT) -> str:
    """:func:`read_regular_bytes` decoded as UTF-8 (``ValueError`` naming the byte otherwise)."""
    raw = read_regular_bytes(path, what, limit)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{path}: not a UTF-8 text file (byte 0x{raw[exc.start]:02x} at offset {exc.start}): a {what} is text"
        ) from None


def real_number(name: str, value: object) -> float:
    """``value`` as a float if it is a real number (not a bool, a string or a complex)."""
    if isinstance(value, (bool, str, bytes)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} = {value!r} is invalid: must be a number")
    return float(value)


def positive_finite(name: str, value: object) -> float:
    v = real_number(name, value)
    if not (v > 0 and math.isfinite(v)):
        raise ValueError(f"{name} = {value!r} is invalid: must be positive and finite")
    return v


def bounded_count(name: str, value: object, low: int, high: int) -> int:
    """An integer in [low, high] (not a bool, not a float that happens to be whole)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} = {value!r} is invalid: must be an integer")
    if not low <= int(value) <= high:
        raise ValueError(f"{name} = {value!r} is invalid: must be from {low} to {high}")
    return int(value)

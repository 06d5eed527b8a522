"""Results folders that never mix two runs.

``results_folder(out)`` stages everything a command writes in a fresh sibling folder and, when
the command ends (normally or not), puts that folder in place of ``out`` in one rename: a reader
sees the previous run's folder or this run's, never files of both. The folder carries a marker
file (``.flexspace-results``) saying which command wrote it and whether it completed; a folder
without the marker that holds other files is refused rather than replaced.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

MARKER = ".flexspace-results"


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yields a temporary path beside ``path``; on success it is renamed over ``path`` (a reader
    sees the old file or the whole new one, never a torn one), on failure removed."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | os.PathLike[str], text: str) -> None:
    """Writes ``text`` (UTF-8, LF line endings) through :func:`atomic_path`, synced to disk."""
    with atomic_path(path) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())


def check_out_folder(out: Path) -> None:
    """Refuse an ``--out`` that is a file, or a folder of files flexspace did not write."""
    if out.exists() and not out.is_dir():
        raise OSError(errno.ENOTDIR, "exists and is not a folder (--out names a folder)", str(out))
    if out.is_dir() and not (out / MARKER).exists() and any(out.iterdir()):
        raise ValueError(
            f"{out}: the folder holds files that flexspace did not write; give an empty or new --out folder "
            "(a results folder is replaced as a whole, so that it never mixes two runs)"
        )


@contextlib.contextmanager
def results_folder(out: str | os.PathLike[str], command: str) -> Iterator[Path]:
    """Yields the staging folder to write into; see the module docstring."""
    out = Path(out).absolute()
    if out == Path.cwd() or out in Path.cwd().parents:
        raise ValueError(f"--out {out} is the current folder or one of its parents: give a folder of its own")
    check_out_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    state = {"command": command, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "complete": False}
    try:
        yield stage
        state["complete"] = True
    except BaseException as exc:
        state["stopped_by"] = f"{type(exc).__name__}: {exc}"
        raise
    finally:
        (stage / MARKER).write_text(json.dumps(state, indent=2) + "\n")
        _install(stage, out)


def _install(stage: Path, out: Path) -> None:
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-", dir=out.parent))
        os.rename(out, old / "previous")
    os.rename(stage, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)

"""Results folders that never mix two runs and never lose a complete one.

``results_folder(out)`` stages everything a command writes in a fresh sibling folder. When the
command completes, that folder is put in place of ``out`` in one rename: a reader sees the
previous run's folder or this run's, never files of both. When it does not complete (Ctrl-C,
SIGTERM, a full disk, an error), a previous *complete* ``out`` is kept as it is and what this
run computed goes beside it, into ``OUT.incomplete``; with no complete folder to keep, it goes
to ``out`` itself; a run that computed nothing leaves nothing. The folder carries a marker file
(``.flexspace-results``) saying which command wrote it and whether it completed; a folder
without the marker that holds other files is refused rather than replaced. Staging folders of
a process that no longer runs are removed by the next command writing beside them.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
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
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        if exc.filename is None:  # a write's ENOSPC names no file: name the one being written
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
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


def save_figure(fig, path: str | os.PathLike[str], **savefig_kwargs) -> Path:
    """``fig.savefig`` through :func:`atomic_path`: an interrupted or full-disk save leaves no
    torn image under the figure's name."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", **savefig_kwargs)
    return path


def check_out_folder(out: Path) -> None:
    """Refuse an ``--out`` that is a file, or a folder of files flexspace did not write."""
    if out.exists() and not out.is_dir():
        raise OSError(errno.ENOTDIR, "exists and is not a folder (--out names a folder)", str(out))
    if out.is_dir() and not (out / MARKER).exists() and any(out.iterdir()):
        raise ValueError(
            f"{out}: the folder holds files that flexspace did not write; give an empty or new --out folder "
            "(a results folder is replaced as a whole, so that it never mixes two runs)"
        )


# Where the last results_folder put what it computed (None: nothing was saved), and the
# staging folders a command declared incomplete although it returned normally.
last_saved: Path | None = None
_incomplete: dict[Path, str] = {}


def mark_incomplete(stage: Path, why: str) -> None:
    """Declare the run being staged in ``stage`` incomplete (e.g. an interrupted closed loop
    whose rows are kept): it does not replace a complete previous folder."""
    _incomplete[Path(stage)] = why


def _umask() -> int:
    try:
        with open("/proc/self/status", encoding="ascii") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError):
        return pid > 0
    return True


def _remove_stale_stages(out: Path) -> None:
    """Staging and discard folders of ``out`` left by a process that no longer runs (killed
    by SIGKILL, a power cut): named ``.OUT.new-PID-*`` / ``.OUT.old-PID-*``."""
    pattern = re.compile(rf"^\.{re.escape(out.name)}\.(?:new|old)-(\d+)-")
    for p in out.parent.glob(f".{_glob_escape(out.name)}.*-*"):
        m = pattern.match(p.name)
        if m and p.is_dir() and not p.is_symlink() and not _pid_alive(int(m.group(1))):
            shutil.rmtree(p, ignore_errors=True)


def _glob_escape(name: str) -> str:
    return re.sub(r"([*?\[])", r"[\1]", name)


def _marker(folder: Path) -> dict | None:
    try:
        data = json.loads((folder / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


@contextlib.contextmanager
def results_folder(out: str | os.PathLike[str], command: str) -> Iterator[Path]:
    """Yields the staging folder to write into; see the module docstring."""
    global last_saved
    out = Path(out).absolute()
    if out == Path.cwd() or out in Path.cwd().parents:
        raise ValueError(f"--out {out} is the current folder or one of its parents: give a folder of its own")
    check_out_folder(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_stages(out)
    last_saved = None
    stage = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-{os.getpid()}-", dir=out.parent))
    os.chmod(stage, 0o777 & ~_umask())  # mkdtemp makes it 0700; a results folder follows the umask
    state = {"command": command, "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "complete": False}
    try:
        yield stage
    except BaseException as exc:
        _incomplete.pop(stage, None)
        state["stopped_by"] = f"{type(exc).__name__}: {exc}"
        last_saved = _keep_incomplete(stage, out, state)
        raise
    why = _incomplete.pop(stage, None)
    if why is not None:
        state["stopped_by"] = why
        last_saved = _keep_incomplete(stage, out, state)
        return
    state["complete"] = True
    _write_marker(stage, state)
    _install(stage, out)
    last_saved = out


def _write_marker(stage: Path, state: dict) -> None:
    with atomic_path(stage / MARKER) as tmp:
        tmp.write_text(json.dumps(state, indent=2) + "\n", encoding="utf-8")


def _keep_incomplete(stage: Path, out: Path, state: dict) -> Path | None:
    """Installs an incomplete run where it destroys nothing complete; returns where it went
    (None when it computed nothing, or could not even be installed)."""
    if not any(stage.iterdir()):
        shutil.rmtree(stage, ignore_errors=True)
        return None
    with contextlib.suppress(OSError):  # a full disk may refuse even the marker
        _write_marker(stage, state)
    try:
        previous = _marker(out) if out.is_dir() else None
        target = out  # nothing complete to keep: the partial run takes its place
        if previous is not None and previous.get("complete"):
            target = out.with_name(out.name + ".incomplete")
            if target.exists() and (not target.is_dir() or _marker(target) is None):  # not ours: never replaced
                target = Path(tempfile.mkdtemp(prefix=f"{out.name}.incomplete-", dir=out.parent))
                os.rmdir(target)
        _install(stage, target)
    except OSError:  # the error that stopped the command is the one to report; the stage stays
        return stage
    return target


def _install(stage: Path, out: Path) -> None:
    old = None
    if out.exists():
        old = Path(tempfile.mkdtemp(prefix=f".{out.name}.old-{os.getpid()}-", dir=out.parent))
        os.rename(out, old / "previous")
    os.rename(stage, out)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)

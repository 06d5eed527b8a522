"""Designs kept on disk between commands, keyed by everything they are made from.

A design (the LQR, the flight structures' gain schedules and their sampled-data checks, a
refusal when no candidate passed) is a pure function of its inputs. :func:`cached` stores its
result under a key that hashes the *canonical record* of those inputs (every field of every
dataclass, every array entry, floats by their exact repr), the design function's name, the
package version and the code itself (the package's Python sources and the compiled core), so
that a change of any input, or an edited or rebuilt package, designs afresh. Nothing outside
the record can reach the design: callers pass the whole resolved scenario.

The cache is off unless switched on (:func:`enable`): the command-line tool switches it on
for ``run``, ``design``, ``paper`` and ``sweep`` unless given ``--no-cache``. It lives in
``$FLEXSPACE_CACHE_DIR``, else ``$XDG_CACHE_HOME/flexspace/designs``, else
``~/.cache/flexspace/designs``; a file that cannot be read or does not hold its own key is
designed again, and one that cannot be written is skipped with a log line (never an error).
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import json
import logging
import os
import pickle
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

log = logging.getLogger(__name__)
T = TypeVar("T")

CACHE_ENV = "FLEXSPACE_CACHE_DIR"
_state: dict[str, Any] = {"enabled": False, "directory": None, "hits": 0, "misses": 0}


def default_directory() -> Path:
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "flexspace" / "designs"


def enable(on: bool = True, directory: str | Path | None = None) -> None:
    """Switch the cache on (in ``directory``, default :func:`default_directory`) or off."""
    _state["enabled"] = bool(on)
    _state["directory"] = Path(directory) if directory is not None else None


def settings() -> tuple[bool, Path | None]:
    """(enabled, directory): what a worker process needs to use the same cache."""
    return _state["enabled"], _state["directory"]


def enabled() -> bool:
    return _state["enabled"]


def statistics() -> dict[str, int]:
    """Hits and misses since this process started (its workers' included, flexspace.parallel)."""
    return {"hits": _state["hits"], "misses": _state["misses"]}


def count(hits: int = 0, misses: int = 0) -> None:
    """Add a worker process's hits and misses to this process's :func:`statistics`."""
    _state["hits"] += hits
    _state["misses"] += misses


def canonical(obj: Any) -> Any:
    """A JSON-able record of ``obj`` that two inputs share exactly when they are equal: floats by
    repr (exact, NaN and inf included), dataclasses field by field with their type's name, arrays
    with dtype and shape. A type it does not know is a TypeError, never skipped."""
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, enum.Enum):
        return {"enum": f"{type(obj).__qualname__}.{obj.name}"}
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return {"float": repr(float(obj))}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        fields = {f.name: canonical(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
        return {"type": type(obj).__qualname__, "fields": fields}
    if isinstance(obj, Mapping):
        return {"mapping": sorted([canonical(k), canonical(v)] for k, v in obj.items())}
    if isinstance(obj, (list, tuple)):
        return {type(obj).__name__: [canonical(v) for v in obj]}
    if isinstance(obj, np.ndarray):
        return {"array": str(obj.dtype), "shape": list(obj.shape), "values": [canonical(v) for v in obj.ravel()]}
    if isinstance(obj, Path):
        return {"path": str(obj)}
    raise TypeError(f"design cache: cannot make a canonical record of a {type(obj).__name__}")


@functools.lru_cache(maxsize=1)
def code_identity() -> str:
    """A hash of the package version, its Python sources and its compiled core."""
    from . import __version__, _core

    h = hashlib.sha256(__version__.encode())
    here = Path(__file__).parent
    for path in sorted(here.glob("*.py")) + [Path(_core.__file__)]:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def key(function: str, inputs: Any) -> str:
    record = {"function": function, "code": code_identity(), "inputs": canonical(inputs)}
    return hashlib.sha256(json.dumps(record, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def cached(function: str, inputs: Any, compute: Callable[[], T], keep_errors: tuple[type, ...] = ()) -> T:
    """``compute()``, or its stored result for the same ``function`` name and ``inputs``. An
    exception of a type in ``keep_errors`` (a design's refusal) is stored and raised again."""
    if not _state["enabled"]:
        return compute()
    k = key(function, inputs)
    path = (_state["directory"] or default_directory()) / k[:2] / f"{k}.pickle"
    stored = _load(path, k)
    if stored is not None:
        _state["hits"] += 1
        kind, value = stored
        if kind == "error":
            raise value
        return value
    _state["misses"] += 1
    try:
        value = compute()
    except keep_errors as exc:
        _store(path, (k, "error", exc))
        raise
    _store(path, (k, "value", value))
    return value


def _load(path: Path, k: str) -> tuple[str, Any] | None:
    """(kind, value) stored under key ``k``, or None (absent, torn, or not this key's file)."""
    try:
        with open(path, "rb") as f:
            stored_key, kind, value = pickle.load(f)
    except FileNotFoundError:
        return None
    except Exception as exc:  # noqa: BLE001 - a torn or foreign file is designed again
        log.debug("design cache: %s unreadable (%s), designing again", path, exc)
        return None
    return (kind, value) if stored_key == k and kind in ("value", "error") else None


def _store(path: Path, record: tuple) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as f:
                pickle.dump(record, f, protocol=pickle.HIGHEST_PROTOCOL)
            os.replace(tmp, path)
        except BaseException:
            os.unlink(tmp)
            raise
    except (OSError, pickle.PicklingError, TypeError, AttributeError) as exc:
        log.info("design cache: not stored (%s)", exc)

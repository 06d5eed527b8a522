"""Independent jobs (closed-loop runs, designs) on every core, results in submission order.

:func:`run_ordered` runs ``fn(item)`` for each item in worker processes and returns the results
in the order of the items, whatever order they finish in, so that what is built from them (the
report's tables) does not depend on the number of workers. With one worker it runs in this
process, one item after the other: the serial run the parallel one must equal. Workers are
forked where the platform can (no re-import; they inherit the logging set-up and the design
cache's settings), spawned elsewhere.
"""

from __future__ import annotations

import concurrent.futures as futures
import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

T = TypeVar("T")
R = TypeVar("R")


def available_cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# Workers of the jobs that choose for themselves (a flight design's candidates): 1 in the library
# and in worker processes (no pool inside a pool), what the command was given in the CLI.
_default_workers = [1]


def set_default_workers(n: int) -> None:
    _default_workers[0] = worker_count(n)


def default_workers() -> int:
    return _default_workers[0]


def worker_count(requested: int | None) -> int:
    """``requested`` workers (0 or None: one per available core)."""
    if requested is None or requested == 0:
        return available_cores()
    if requested < 0:
        raise ValueError(f"workers = {requested} is invalid: must be >= 0 (0 = one per core)")
    return int(requested)


def single_threaded_blas() -> int:
    """Set every OpenBLAS loaded in this process to one thread; returns how many were set.

    The designs factor matrices of a few dozen rows (Riccati equations, eigenvalues), for which
    BLAS threads only add synchronisation: on a loaded machine a threaded solve of a 13 x 13
    triangular system was measured at 36 ms against microseconds. The command-line tool and the
    worker processes call this; Linux only (elsewhere a no-op)."""
    import ctypes

    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "openblas" in line.lower() and line.rstrip().endswith(".so")}
    except OSError:
        return 0
    done = 0
    for path in sorted(libs):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        names = ("openblas_set_num_threads", "openblas_set_num_threads64_", "scipy_openblas_set_num_threads")
        for name in (*names, "scipy_openblas_set_num_threads64_"):
            setter = getattr(lib, name, None)
            if setter is not None:
                setter(1)
                done += 1
                break
    return done


def _init_worker(cache_settings: tuple[bool, Any]) -> None:
    from . import design_cache

    design_cache.enable(*cache_settings)
    single_threaded_blas()
    _default_workers[0] = 1


def _timed(fn: Callable[[T], R], item: T) -> tuple[R, float, dict[str, int]]:
    """(fn(item), its wall time, the design cache's hits and misses during it)."""
    from . import design_cache

    before = design_cache.statistics()
    t0 = time.perf_counter()
    out = fn(item)
    after = design_cache.statistics()
    return out, time.perf_counter() - t0, {k: after[k] - before[k] for k in after}


def run_ordered(
    fn: Callable[[T], R],
    items: Sequence[T],
    workers: int = 1,
    done: Callable[[int, R, float], None] = lambda i, result, seconds: None,
) -> list[R]:
    """``[fn(item) for item in items]`` on ``workers`` processes. ``done(i, result, seconds)`` is
    called in this process as each item finishes (in finishing order), with its wall time in its
    worker. ``fn`` and the items must pickle (a module-level function; plain data). The first
    exception raised by ``fn`` is raised here, after the other workers are stopped."""
    n = len(items)
    workers = min(worker_count(workers), max(1, n))
    if workers == 1:
        results = []
        for i, item in enumerate(items):
            out, seconds, _ = _timed(fn, item)
            done(i, out, seconds)
            results.append(out)
        return results
    from . import design_cache

    methods = multiprocessing.get_all_start_methods()
    context = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    results: list[Any] = [None] * n
    with futures.ProcessPoolExecutor(
        workers, mp_context=context, initializer=_init_worker, initargs=(design_cache.settings(),)
    ) as pool:
        pending = {pool.submit(_timed, fn, item): i for i, item in enumerate(items)}
        try:
            for fut in futures.as_completed(pending):
                i = pending[fut]
                out, seconds, cache = fut.result()
                design_cache.count(**cache)  # the workers' hits and misses, counted here too
                results[i] = out
                done(i, out, seconds)
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
    return results

"""Paper-scenario time and Monte-Carlo throughput per thread (a benchmark, never a test).

    taskset -c 1 python3 bench/throughput.py [--runs 100] [--repeat 5] [--integrator rk4]

1. The paper scenario (scenarios/paper.toml, hybrid + RBF, 8 s at 1 kHz): the C++ loop's time of
   simulation.run (from Result.wall_time_s where the tree records it, else the C++ part measured
   around ClosedLoop.run from Python), median of --repeat runs.
2. Monte-Carlo throughput per thread: the first --runs plants of
   scenarios/monte_carlo_link_mass_stiffness.toml (hybrid + RBF), run by the C++ batch runner on
   one thread; runs per second, median of --repeat batches. The Python-side design (Lyapunov,
   LQR) is made once, outside the timing.
Works on older trees too (it uses only what they already had), for before/after comparisons.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from pathlib import Path

from flexspace import _core
from flexspace import sweep as sw
from flexspace.config import load_scenario
from flexspace.specs import controller_spec, core_controller_config, core_simulation_config, initial_state

ROOT = Path(__file__).resolve().parent.parent


def paper_time(repeat: int, integrator: str) -> float:
    sc = load_scenario(ROOT / "scenarios" / "paper.toml").with_scheme("hybrid")
    if integrator != "rk4":
        sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, integrator=integrator))
    spec = controller_spec(sc)
    q0, qd0 = initial_state(sc)
    times = []
    for _ in range(repeat):
        loop = _core.ClosedLoop(sc.plant.to_cpp(), core_controller_config(spec), core_simulation_config(sc))
        t0 = time.perf_counter()
        out = loop.run(q0, qd0)
        elapsed = time.perf_counter() - t0
        assert out["status"] == "", out["status"]
        times.append(float(out.get("wall_time_s", elapsed)))
    return statistics.median(times)


def mc_throughput(runs: int, repeat: int) -> float:
    s = sw.load_sweep(ROOT / "scenarios" / "monte_carlo_link_mass_stiffness.toml")
    s = dataclasses.replace(s, schemes=("hybrid",))
    _, values = sw.draw(s)
    items, _ = sw._items(s, values, range(runs))
    items = [it for it in items if it is not None]
    rates = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = _core.run_batch(items, threads=1)
        rates.append(len(items) / (time.perf_counter() - t0))
        assert all(st == "" for st in out["status"]), set(out["status"])
    return statistics.median(rates)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--integrator", default="rk4")
    a = ap.parse_args()
    print(f"paper scenario, hybrid + RBF, {a.integrator}: C++ loop {paper_time(a.repeat, a.integrator) * 1e3:.1f} ms")
    print(f"Monte-Carlo, hybrid + RBF, one thread: {mc_throughput(a.runs, a.repeat):.1f} runs/s")


if __name__ == "__main__":
    main()

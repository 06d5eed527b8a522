"""Python-side benchmarks: the cost of one call from Python, and a whole scenario in C++
against the pure-NumPy reference of the same closed loop.

    python3 bench/python_bench.py [--quick] [--json OUT.json]

Prints medians over repetitions (time.perf_counter). --quick shortens the NumPy comparison to a
1 s run (both sides run the same horizon, so the ratio stays meaningful).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import platform
import statistics
import time

import numpy as np
from flexspace import Plant, _core, bundled_scenario, reference_control, specs
from flexspace.config import load_scenario
from flexspace.simulation import run


def per_call(fn, calls: int, repeats: int = 7) -> float:
    """Median seconds per call over `repeats` batches of `calls` calls."""
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        samples.append((time.perf_counter() - t0) / calls)
    return statistics.median(samples)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json")
    args = ap.parse_args()
    results: dict[str, float] = {}

    scenario = load_scenario(bundled_scenario("paper"))
    spec = specs.controller_spec(scenario)
    ctrl = _core.Controller(specs.core_controller_config(spec), 2)
    q0, qd0 = specs.initial_state(scenario)
    tau_out = np.zeros(3)
    acc = np.zeros(3)
    results["controller.step_into (hybrid + RBF), us/call"] = 1e6 * per_call(
        lambda: ctrl.step_into(tau_out, 0.5, q0, qd0, acc, 1e-3), 20000
    )
    plant = Plant(scenario.plant)
    q, qd, tau = q0.copy(), qd0.copy(), np.zeros(3)
    results["plant.step (RK4, in place), us/call"] = 1e6 * per_call(lambda: plant.step(q, qd, tau, 1e-6), 20000)
    results["plant.forward_dynamics, us/call"] = 1e6 * per_call(lambda: plant.forward_dynamics(q0, qd0, tau), 20000)

    loop = _core.ClosedLoop(
        scenario.plant.to_cpp(), specs.core_controller_config(spec), specs.core_simulation_config(scenario)
    )
    results["ClosedLoop.run, paper scenario 8 s at 1 kHz (hybrid + RBF), ms"] = 1e3 * per_call(
        lambda: loop.run(q0, qd0), 5
    )
    results["simulation.run incl. LQR/Lyapunov design, ms"] = 1e3 * per_call(lambda: run(scenario, "hybrid"), 3)

    horizon = 1.0 if args.quick else scenario.simulation.duration
    short = dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, duration=horizon))
    short_loop = _core.ClosedLoop(
        short.plant.to_cpp(), specs.core_controller_config(spec), specs.core_simulation_config(short)
    )
    cpp_s = per_call(lambda: short_loop.run(q0, qd0), 5)
    t0 = time.perf_counter()
    reference_control.simulate(short, spec, backend="numpy")
    numpy_s = time.perf_counter() - t0
    results[f"NumPy reference closed loop, {horizon:g} s run, s"] = numpy_s
    results[f"C++ closed loop, {horizon:g} s run, s"] = cpp_s
    results["speed-up C++ / NumPy reference (same run)"] = numpy_s / cpp_s

    width = max(map(len, results))
    for k, v in results.items():
        print(f"{k:<{width}}  {v:10.3f}")
    print(f"\n{platform.processor() or platform.machine()}, Python {platform.python_version()}, numpy {np.__version__}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()

"""How far each figure of the paper report moves under a round-off-sized perturbation.

Runs every scheme of the bundled paper scenarios with the initial angles shifted by k * 1e-13 rad
(k = 0..K-1, far below any physical meaning, a few hundred ulps of th(0)), and prints, per
scheme and metric, the relative spread (max - min) / max over the runs. A figure that moves by
more than the report's 3 significant digits here is chaotic: a different compiler, flag or
machine moves it by as much. docs/reproduction.md quotes these spreads.

    python bench/roundoff_spread.py [K]        (K = 6 by default)
"""

from __future__ import annotations

import sys

import numpy as np
from flexspace import load_scenario, run
from flexspace.specs import with_modes_and_step
from flexspace.step_choice import resolve_step

SCHEMES = ("computed_torque", "rbf", "hybrid", "hybrid_without_rbf")
KEYS = ("tracking_error_after", "deflection_late", "vibration_late", "vibration_early", "peak_torque")


def spread(name: str, k_runs: int, n_modes: int = 2, schemes=SCHEMES, rate: float = 0.0) -> None:
    base = resolve_step(load_scenario(f"bundled:{name}"))[0]  # a numeric step, as flexspace paper fixes it
    if n_modes != base.plant.n_modes:
        base = with_modes_and_step(base, n_modes)
        name = f"{name}, n = {n_modes}"
    if rate:  # the sampled-data table of the report
        dt = min(base.simulation.dt, 1.0 / rate)
        base = base.replace("simulation", mode="sampled", dt=dt, control_period=1.0 / rate)
        name = f"{name}, {rate:g} Hz"
    for scheme in schemes:
        runs = []
        for k in range(k_runs):
            theta = tuple(np.asarray(base.initial.theta) + k * 1e-13)
            runs.append(run(base.replace("initial", theta=theta), scheme).metrics())
        parts = []
        for key in KEYS:
            v = np.array([m[key] for m in runs], float)
            rel = (v.max(axis=0) - v.min(axis=0)) / np.abs(v).max(axis=0)
            parts.append(f"{key} {np.array2string(rel, precision=1, separator=', ')}")
        print(f"{name:18s} | {scheme:20s} | " + "; ".join(parts))


if __name__ == "__main__":
    k = int(sys.argv[1]) if len(sys.argv) > 1 else 6
    for name in ("paper", "paper_as_printed"):
        spread(name, k)
    for n in (4, 6):  # the n-modes study of the report (hybrid + RBF, dt fitted to the modes)
        spread("paper", k, n, ("hybrid",))
    for rate in (10000.0, 1000.0, 100.0):
        spread("paper", k, 2, ("computed_torque", "hybrid"), rate)

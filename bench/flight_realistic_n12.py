"""The test bench (bundled:flight_realistic: the arm as built, the 2-mode flight design on sensors
and drives at T = 1 ms) with truth models of n = 2, 6 and 12 modes: the plant on generalized-alpha
at dt = T against RK4 at its automatic step (omega_max dt <= 0.5), one design per n for both. Prints
how far the joint angles differ on the 1 ms samples (over the time both runs lasted) and the cost
of the C++ loop (`wall_time_s`, the best of REPEATS runs), every n in one run of this script.
`--oracle` hands the controller the plant's modal coordinates (`sensors.modal = "oracle"`), the
idealised variant of the same bench.

    taskset -c 1 python3 bench/flight_realistic_n12.py [--oracle]
"""

import sys

import numpy as np
from flexspace import specs
from flexspace.overrides import load_with_overrides
from flexspace.simulation import run

REPEATS = 2
PERIOD = 1e-3  # [s] the scenario's control period
MODES = (2, 6, 12)
GA = 'simulation.integrator="generalized_alpha"'
EXTRA = ['sensors.modal="oracle"'] if "--oracle" in sys.argv[1:] else []


def best_run(sets: list[str], spec):
    sc, _ = load_with_overrides("bundled:flight_realistic", EXTRA + sets)
    runs = [run(sc, spec=spec) for _ in range(REPEATS)]
    return runs[0], min(r.wall_time_s for r in runs)


def on_samples(r) -> np.ndarray:
    return r["q"][:: round(PERIOD / r.scenario.simulation.dt), :3]


for n in MODES:
    plant = [f"plant.n_modes={n}"]
    spec = specs.controller_spec(load_with_overrides("bundled:flight_realistic", EXTRA + plant)[0])
    rk, rk_wall = best_run(plant, spec)
    ga, ga_wall = best_run(plant + [GA, f"simulation.dt={PERIOD!r}"], spec)
    a, b = on_samples(ga), on_samples(rk)
    k = min(len(a), len(b))
    d = np.abs(a[:k] - b[:k]).max(axis=1)
    t = PERIOD * np.arange(k)
    print(
        f"n={n:2d} rk4 dt {rk.scenario.simulation.dt:.4g} s: wall {rk_wall * 1e3:.1f} ms, {rk.status[:40]} | "
        f"ga dt {ga.scenario.simulation.dt:.4g} s: wall {ga_wall * 1e3:.1f} ms, {ga.status[:40]} | "
        f"max |th_ga - th_rk4| {d.max():.3g} rad at t = {t[d.argmax()]:.3f} s over {t[-1]:.3f} s"
        + (f", after 0.1 s {d[t >= 0.1].max():.3g}" if t[-1] >= 0.1 else "")
    )

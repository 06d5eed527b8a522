"""The flight scenario with n = 6 (and 5, 4) at T = 1 ms on the implicit integrator
(generalized-alpha) at its automatic step (omega_max dt <= 1.5 in sampled mode: T/3 for n = 6, T/2
for n = 4, 5) and at T, against RK4 at dt = 6.25e-5 s, one design per n for all: how far the
joint angles differ (over the whole run, and where) and what the C++ loop costs (`wall_time_s`,
the best of REPEATS runs), beside n = 2 on its default (RK4 at its automatic 1 ms) and on
generalized-alpha (its automatic step, T).

    taskset -c 1 python bench/flight_n6_integrators.py
"""

import numpy as np
from flexspace import specs
from flexspace.overrides import load_with_overrides
from flexspace.simulation import run

REPEATS = 5
PERIOD = 1e-3  # [s] the flight scenario's control period
FINE = 6.25e-5  # [s] the reference step
MODES = (6, 5, 4)

GA = 'simulation.integrator="generalized_alpha"'
cases = {
    "rk4 6.25e-5": ["simulation.dt=6.25e-5"],
    "ga auto": [GA],
    "ga T": [GA, f"simulation.dt={PERIOD!r}"],
}


def best_run(sets: list[str], spec=None):
    sc, _ = load_with_overrides("bundled:flight", sets)
    runs = [run(sc, spec=spec) for _ in range(REPEATS)]
    return runs[0], min(r.wall_time_s for r in runs)


n2, n2_wall = best_run([])
print(f"n=2 rk4 dt {n2.scenario.simulation.dt:.4g} s: {n2.status}, wall {n2_wall * 1e3:.1f} ms")
n2_ga, n2_ga_wall = best_run([GA])
print(f"n=2 ga  dt {n2_ga.scenario.simulation.dt:.4g} s: {n2_ga.status}, wall {n2_ga_wall * 1e3:.1f} ms")
for n_modes in MODES:
    # one design per n (RK4 at its auto step), run on the plant integrations above
    base, _ = load_with_overrides("bundled:flight", [f"plant.n_modes={n_modes}"])
    spec = specs.controller_spec(base)
    ref = None
    for name, sets in cases.items():
        r, wall = best_run([f"plant.n_modes={n_modes}"] + sets, spec)
        line = f"n={n_modes} {name:12s} dt {r.scenario.simulation.dt:.4g} s: {r.status[:30]}, wall {wall * 1e3:.1f} ms"
        if ref is None:
            ref = r
            print(line)
            continue
        # both on the 1 ms samples
        q = r["q"][:: round(PERIOD / r.scenario.simulation.dt)]
        qr = ref["q"][:: round(PERIOD / FINE)]
        k = min(len(q), len(qr))
        d = np.abs(q[:k, :3] - qr[:k, :3]).max(axis=1)
        t = PERIOD * np.arange(k)
        print(
            f"{line} ({wall / n2_wall:.2f}x n=2 rk4, {wall / n2_ga_wall:.2f}x n=2 ga); max |th - th_rk4| {d.max():.3g} rad at t = {t[d.argmax()]:.3f} s,"
            f" after 0.1 s {d[t >= 0.1].max():.3g}, after 2 s {d[t >= 2].max():.3g}"
        )

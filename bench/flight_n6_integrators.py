"""The flight scenario with n = 6 at T = 1 ms on the implicit integrator at its automatic step
(generalized-alpha, dt = 1 ms) against RK4 at dt = 6.25e-5 s, one design for all: how far the
joint angles differ and what the C++ loop costs (`wall_time_s`), beside n = 2.

    python bench/flight_n6_integrators.py
"""

import numpy as np
from flexspace import specs
from flexspace.overrides import load_with_overrides
from flexspace.simulation import run

# one design (RK4 at its auto step), run on three plant integrations
base, _ = load_with_overrides("bundled:flight", ["plant.n_modes=6"])
spec = specs.controller_spec(base)
res = {}
for name, sets in {
    "rk4_fine": ["simulation.dt=6.25e-5"],
    "ga_auto": ['simulation.integrator="generalized_alpha"'],
    "rk4_auto": [],
}.items():
    sc, _ = load_with_overrides("bundled:flight", ["plant.n_modes=6"] + sets)
    r = run(sc, spec=spec)
    res[name] = r
    print(
        name,
        r.scenario.simulation.dt,
        r.status[:30],
        f"wall {r.wall_time_s * 1e3:.1f} ms",
        np.max(r.metrics()["tracking_error_after"]),
    )
ref = res["rk4_fine"]
for name in ("ga_auto",):  # on the 1 ms grid (RK4's automatic step, 1/9 ms, is not on the reference grid)
    r = res[name]
    stride = round(r.scenario.simulation.dt / ref.scenario.simulation.dt)
    n = min(r["q"].shape[0], ref["q"][::stride].shape[0])
    d = np.abs(r["q"][:n, :3] - ref["q"][::stride][:n, :3]).max()
    print(name, "max |th - th_rk4(6.25e-5)| =", d)
sc2, _ = load_with_overrides("bundled:flight", ['simulation.integrator="generalized_alpha"'])
r2 = run(sc2)
print("n=2 ga", r2.scenario.simulation.dt, f"wall {r2.wall_time_s * 1e3:.1f} ms", r2.status)
sc2, _ = load_with_overrides("bundled:flight", [])
r2 = run(sc2)
print("n=2 rk4", r2.scenario.simulation.dt, f"wall {r2.wall_time_s * 1e3:.1f} ms", r2.status)
r = res["ga_auto"]
t = r["t"]
stride = 16
qr = ref["q"][::stride][: t.size, :3]
d = np.abs(r["q"][:, :3] - qr).max(axis=1)
k = int(np.argmax(d))
print("max diff at t =", t[k], "late (t>=4) max diff", d[t >= 4].max(), "t>=2", d[t >= 2].max())

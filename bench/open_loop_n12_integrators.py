"""The arm as built (bundled rotors, 0.5 % damping) open loop for 2 s under smooth joint torques,
n = 2, 6 and 12: generalized-alpha at 1 ms against RK4 at its automatic step (omega_max dt <= 0.5),
wall time of each rollout (Python's clock around the C++ call) and the largest joint-angle
difference on the 1 ms samples. All n in one run:

    python3 bench/open_loop_n12_integrators.py
"""

import time

import flexspace
import numpy as np
from flexspace import PlantParams

for n in (2, 6, 12):
    p = PlantParams.paper(n_modes=n, rotor_inertia=(1e-5, 2e-6), gear_ratio=(100.0, 100.0), damping_ratio=(0.005,) * n)
    plant = flexspace.Plant(p)
    q0 = np.r_[0.1, 1.5, -0.5, np.zeros(n)]
    qd0 = np.zeros(3 + n)
    wmax = plant.natural_frequencies(q0, "free").max()
    k = int(np.ceil(wmax * 1e-3 / 0.5))
    fine = 1e-3 / k
    T = 2.0
    steps = int(T / 1e-3)
    t = 1e-3 * np.arange(steps)
    tau = np.column_stack([np.zeros(steps), 2.0 * np.sin(1.3 * t), 0.3 - 0.5 * np.cos(2.1 * t)])
    s = time.perf_counter()
    rk = plant.rollout(q0, qd0, np.repeat(tau, k, axis=0), steps * k, fine)
    w_rk = time.perf_counter() - s
    s = time.perf_counter()
    ga = plant.rollout(q0, qd0, tau, steps, 1e-3, integrator="generalized_alpha")
    w_ga = time.perf_counter() - s
    d = np.abs(ga.q[:, :3] - rk.q[::k, :3]).max()
    print(
        f"n={n}: omega_max {wmax:.4g} rad/s, rk4 dt 1 ms/{k} {w_rk * 1e3:.1f} ms, ga 1 ms {w_ga * 1e3:.1f} ms ({ga.status or 'ok'}), max |th_ga - th_rk4| {d:.3g} rad",
        flush=True,
    )

"""The output-feedback flight file on the test bench (sensors, drives, one period late, T = 1 ms)
with truth models of n = 2, 6 and 12 modes: the plant on generalized-alpha at dt = T/4 and at
dt = T against RK4 at the explicit bound (omega_max dt <= 0.5, free modes at the start state).
Prints the joint angles' largest difference on the 1 ms samples and the C++ loop's wall time
(best of REPEATS), every n in one run of this script. The controller is designed once, on the
2-mode model, as `flexspace design --structure output_feedback` designs it (checked on the 6-mode
plant and the corners of the default uncertainty set).

    taskset -c 1 python3 bench/output_feedback_n12_integrators.py
"""

import math

import numpy as np
from flexspace import _core
from flexspace import output_feedback as of
from flexspace.params import PlantParams
from flexspace.plant import Plant

T = 1e-3
REPEATS = 2
Q0 = np.array([0.1, 1.5, -0.5])  # the paper's start state [rad]


def realistic(n: int) -> PlantParams:
    return PlantParams(n_modes=n, damping_ratio=(0.005,) * n, rotor_inertia=(1e-5, 2e-6), gear_ratio=(100.0, 100.0))


def best(plant: PlantParams, cfg, dt: float, integrator: str):
    sim = of.bench_simulation(of.SensorSet(), of.Actuators(), T, dt, 8.0, integrator, 0)
    q = np.zeros(3 + plant.n_modes)
    q[:3] = Q0
    runs = [of.run_bench(plant, cfg, q, np.zeros_like(q), sim) for _ in range(REPEATS)]
    return runs[0], min(r["wall_time_s"] for r in runs)


design = of.design_and_check(
    realistic(2), realistic(6), T, _core.DesiredTrajectory.paper(), Q0, np.zeros(3), nonlinear=False
)
for n in (2, 6, 12):
    plant = realistic(n)
    omega_max = float(np.max(Plant(plant).natural_frequencies(np.concatenate([Q0, np.zeros(n)]))))
    dt_rk = T / math.ceil(T * omega_max / 0.5)
    rk, rk_wall = best(plant, design.config, dt_rk, "rk4")
    line = f"n={n:2d} rk4 dt {dt_rk:.3g} s: {rk_wall * 1e3:.1f} ms, late max|e| {np.max(of.bench_figures(rk)['late_error']):.3g}"
    for dt in (T / 4, T):
        ga, ga_wall = best(plant, design.config, dt, "generalized_alpha")
        a, b = ga["q"][:, :3], rk["q"][:, :3]  # both recorded once per control period
        k = min(len(a), len(b))
        line += (
            f" | ga dt {dt:.3g} s: {ga['status']}, {ga_wall * 1e3:.1f} ms ({ga_wall / rk_wall:.2f}x rk4), "
            f"max |th_ga - th_rk4| {np.abs(a[:k] - b[:k]).max():.3g} rad"
        )
    print(line, flush=True)

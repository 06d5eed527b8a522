"""The implicit generalized-alpha integrator: accuracy against RK4, order, energy, momentum.

Set-up (physically reasonable): the paper's arm and initial configuration th = (0.1, 1.5,
-0.5) rad, joint rates (0, 0.1, -0.1) rad/s, the link initially straight (eta = 0), 1 s, with a
joint torque either smooth (0.2 sin(2 pi t) N m on joint 1, 5 mN m sin(3 pi t) on joint 2) or
sharp (steps: 0.2 -> -0.1 N m at 0.3 s, 5 -> 0 mN m at 0.5 s), held over 1 ms periods (what a
flight computer applies). The reference is RK4 at 1/64 ms on the same held torque.

1. Accuracy at dt = 1 ms, n = 2, 4, 6 (omega_max dt = 0.48, 1.8, 4.1 against the free-free
   modes; RK4 is unstable beyond 2.8): angles and modal coordinates at every 1 ms sample.
   Measured: smooth 9.5e-7, 9.0e-7, 8.7e-7 rad (angles), sharp 2.8e-5, 2.4e-5, 2.5e-5 rad.
   Bounds: 3x the measured values.
2. Order: halving dt from 0.25 to 0.125 ms divides the n = 2 error by 3.9 (smooth) and 3.7
   (sharp): second order.
3. tau = 0, rho_inf = 1, 8 s at dt = 1 ms, the energy-rich initial state of the RK4 energy test
   (eta = (5, -0.1) mm, joint rates 1 rad/s): the relative energy error stays bounded
   (measured 3.6e-5) and does not grow (second half within 10% of the first half).
4. rho_inf < 1 dissipates the stiff mode: with rho_inf = 0 the energy decays; with rho_inf = 1
   it does not.
5. tau0 = 0: the angular momentum about the centre of mass is conserved to the integrator's
   accuracy, and its drift falls as dt^2.
"""

from __future__ import annotations

import dataclasses

import flexspace
import numpy as np
import pytest

BASE = 1e-3  # [s] torque hold period
STEPS = 1000  # 1 s
FINE = 64  # reference: RK4 at BASE / FINE


def arm(n: int) -> flexspace.Plant:
    return flexspace.Plant(dataclasses.replace(flexspace.PlantParams.paper(), n_modes=n))


def initial(n: int) -> tuple[np.ndarray, np.ndarray]:
    return np.r_[0.1, 1.5, -0.5, np.zeros(n)], np.r_[0.0, 0.1, -0.1, np.zeros(n)]


def torques(kind: str) -> np.ndarray:
    t = BASE * np.arange(STEPS)
    tau = np.zeros((STEPS, 3))
    if kind == "smooth":
        tau[:, 1] = 0.2 * np.sin(2 * np.pi * t)
        tau[:, 2] = 0.005 * np.sin(3 * np.pi * t)
    else:
        tau[:, 1] = np.where(t < 0.3, 0.2, -0.1)
        tau[:, 2] = np.where(t < 0.5, 0.005, 0.0)
    return tau


def errors(plant: flexspace.Plant, n: int, kind: str, sub: int) -> tuple[float, float]:
    """Max |angle| and |eta| differences to the fine RK4 at every hold period, GA at BASE / sub."""
    q0, qd0 = initial(n)
    tau = torques(kind)
    ref = plant.rollout(q0, qd0, np.repeat(tau, FINE, axis=0), STEPS * FINE, BASE / FINE)
    ga = plant.rollout(q0, qd0, np.repeat(tau, sub, axis=0), STEPS * sub, BASE / sub, integrator="generalized_alpha")
    assert ref.ok and ga.ok, (ref.status, ga.status)
    d = np.abs(ga.q[::sub] - ref.q[::FINE])
    return float(d[:, :3].max()), float(d[:, 3:].max())


@pytest.mark.parametrize("n", [2, 4, 6])
@pytest.mark.parametrize(("kind", "bound"), [("smooth", 3e-6), ("sharp", 9e-5)])
def test_accuracy_against_fine_rk4_at_one_millisecond(n: int, kind: str, bound: float) -> None:
    angle, modal = errors(arm(n), n, kind, 1)
    assert angle < bound
    assert modal < bound  # [m]; the modal coordinates carry the same error (measured 0.56x the angles')


@pytest.mark.parametrize("kind", ["smooth", "sharp"])
def test_second_order_convergence(kind: str) -> None:
    plant = arm(2)
    coarse, fine = errors(plant, 2, kind, 4), errors(plant, 2, kind, 8)
    for c, f in zip(coarse, fine):
        assert 3.4 < c / f < 4.6  # 4 for a second-order method (RK4 gives 16)


def test_step_equals_rollout_and_restarts_from_a_new_state() -> None:
    plant = arm(2)
    q0, qd0 = initial(2)
    tau = torques("sharp")[:50]
    traj = plant.rollout(q0, qd0, tau, 50, BASE, integrator="generalized_alpha", rho_inf=0.6)
    q, qd = q0.copy(), qd0.copy()
    for k in range(50):
        plant.step(q, qd, tau[k], BASE, integrator="generalized_alpha", rho_inf=0.6)
    np.testing.assert_array_equal(q, traj.q[-1])
    np.testing.assert_array_equal(qd, traj.qd[-1])
    again = plant.rollout(q0, qd0, tau, 50, BASE, integrator="generalized_alpha", rho_inf=0.6)
    np.testing.assert_array_equal(again.q, traj.q)  # a rollout forgets the previous run's history


ENERGY_Q0 = np.array([0.1, 1.5, -0.5, 5e-3, -1e-4])
ENERGY_QD0 = np.array([0.0, 1.0, -1.0, 0.0, 0.0])


def energy_history(rho_inf: float) -> np.ndarray:
    plant = arm(2)
    traj = plant.rollout(
        ENERGY_Q0, ENERGY_QD0, np.zeros(3), 8000, BASE, integrator="generalized_alpha", rho_inf=rho_inf
    )
    assert traj.ok, traj.status
    return np.array([plant.energy(q, qd) for q, qd in zip(traj.q[::5], traj.qd[::5])])


def test_energy_bounded_without_growth_for_rho_one() -> None:
    E = energy_history(1.0)
    rel = np.abs(E - E[0]) / E[0]
    half = rel.size // 2
    assert rel.max() < 1e-4
    assert rel[half:].max() < 1.1 * rel[:half].max()


def test_rho_below_one_dissipates() -> None:
    E1, E0 = energy_history(1.0), energy_history(0.0)
    assert E1[-1] / E1[0] > 1.0 - 1e-4
    assert E0[-1] / E0[0] < 1.0 - 1e-3  # measured 0.9985: the 478 rad/s mode's energy removed
    # and it is removed, not exchanged: the late energy stays below the early minimum
    assert E0[-len(E0) // 4 :].max() < E0[: len(E0) // 4].min()


def test_angular_momentum_with_free_base_torque() -> None:
    plant = arm(4)
    q0 = np.r_[0.1, 1.5, -0.5, 1e-3, 0.0, 0.0, 0.0]
    qd0 = np.r_[0.0, 1.0, -1.0, 0.0, 0.0, 0.0, 0.0]
    drift = []
    for sub in (1, 2):
        t = (BASE / sub) * np.arange(2000 * sub)
        tau = np.zeros((t.size, 3))
        tau[:, 1] = 0.2 * np.sin(3 * t)
        tau[:, 2] = 0.01 * np.cos(2 * t)
        traj = plant.rollout(q0, qd0, tau, t.size, BASE / sub, integrator="generalized_alpha")
        assert traj.ok, traj.status
        L = np.array([plant.angular_momentum(q, qd) for q, qd in zip(traj.q, traj.qd)])
        drift.append(np.abs(L - L[0]).max() / np.abs(L[0]))
    assert drift[0] < 1e-3
    assert drift[0] / drift[1] > 3.0  # second order


def test_rho_inf_is_validated() -> None:
    plant = arm(2)
    q0, qd0 = initial(2)
    with pytest.raises(ValueError, match="rho_inf"):
        plant.rollout(q0, qd0, np.zeros(3), 3, BASE, integrator="generalized_alpha", rho_inf=1.5)


@pytest.mark.parametrize("rho", [-0.5, 1.01, "1"])
def test_scenario_rho_inf_is_validated(rho) -> None:
    from flexspace.config import ConfigError, scenario_from_mapping

    with pytest.raises(ConfigError, match=r"\[simulation\]\.rho_inf"):
        scenario_from_mapping({"simulation": {"integrator": "generalized_alpha", "rho_inf": rho}})


def test_scenario_runs_on_generalized_alpha_and_tracks_like_rk4() -> None:
    # The paper scenario (continuous mode, 8 s) with computed torque: generalized-alpha with the
    # controller coupled by Heun (two evaluations per 1 ms step) against RK4 (four). Measured
    # 4.0e-4 rad.
    from flexspace import simulation
    from flexspace.config import scenario_from_mapping

    runs = {}
    for integrator in ("rk4", "generalized_alpha"):
        sc = scenario_from_mapping({"simulation": {"integrator": integrator, "rho_inf": 1.0}})
        runs[integrator] = simulation.run(sc, "computed_torque")
        assert runs[integrator].completed, runs[integrator].numerics_status  # (joint 2 is lost: CT alone)
    d = np.abs(runs["rk4"]["q"][:, :3] - runs["generalized_alpha"]["q"][:, :3]).max()
    assert d < 1.2e-3  # [rad]


def test_closed_loop_refuses_rho_inf_outside_the_unit_interval() -> None:
    from flexspace import _core

    sim = _core.SimulationConfig()
    sim.integrator = "generalized_alpha"
    sim.rho_inf = 1.5
    with pytest.raises(ValueError, match=r"SimulationConfig\.rho_inf = 1\.5 must be in \[0, 1\]"):
        _core.ClosedLoop(_core.PlantParamsCpp(), _core.ControllerConfig(), sim)

"""Plant.rollout and Plant.step: shapes, torque layouts, the integrators' formulas, failure.

* The trajectory holds N+1 samples (t, q, qd) starting at the initial state.
* A torque of shape (3,) is held for the whole run and gives exactly the run with that row
  repeated per step; with shape (N, 3) row k acts over [t_k, t_{k+1}] only (causality).
* rollout is bit-identical to N calls of step; one RK4 / semi-implicit Euler step equals the
  textbook formula evaluated in Python over Plant.forward_dynamics.
* A run that blows up (a torque of 1e300 N m makes the state non-finite) stops, reports why in
  ``status``, and keeps every step computed before; step leaves its arrays unchanged and raises.
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest

Q0 = np.array([0.1, 1.5, -0.5, 2e-3, -1e-4])
QD0 = np.array([0.02, 0.5, -0.4, 0.0, 0.01])


@pytest.fixture(scope="module")
def plant() -> flexspace.Plant:
    return flexspace.Plant(flexspace.PlantParams.paper())


def torques(steps: int, dt: float) -> np.ndarray:
    t = dt * np.arange(steps)
    return np.column_stack([0.2 * np.sin(t), np.cos(3 * t), -0.5 * np.sin(2 * t)])


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_rollout_shapes_and_first_sample(plant: flexspace.Plant, integrator: str) -> None:
    steps, dt = 25, 2e-3
    traj = plant.rollout(Q0, QD0, np.zeros(3), steps, dt, integrator=integrator)
    assert isinstance(traj, flexspace.Rollout)
    assert traj.t.shape == (steps + 1,) and traj.q.shape == (steps + 1, 5) and traj.qd.shape == (steps + 1, 5)
    np.testing.assert_allclose(traj.t, dt * np.arange(steps + 1), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(traj.q[0], Q0)
    np.testing.assert_array_equal(traj.qd[0], QD0)
    assert traj.ok and traj.status == "" and traj.steps_completed == steps
    assert np.all(np.isfinite(traj.q)) and np.all(np.isfinite(traj.qd))


def test_rollout_of_zero_steps_is_the_initial_state(plant: flexspace.Plant) -> None:
    traj = plant.rollout(Q0, QD0, np.zeros((0, 3)), 0, 1e-3)
    assert traj.q.shape == (1, 5) and traj.ok and traj.steps_completed == 0
    np.testing.assert_array_equal(traj.q[0], Q0)


def test_rollout_shapes_follow_the_number_of_modes() -> None:
    plant = flexspace.Plant(flexspace.PlantParams.paper(n_modes=4))
    traj = plant.rollout(np.zeros(7), np.zeros(7), np.ones(3), 10, 1e-3)
    assert traj.q.shape == (11, 7) and traj.qd.shape == (11, 7)


def test_rollout_does_not_modify_its_inputs(plant: flexspace.Plant) -> None:
    q0, qd0, tau = Q0.copy(), QD0.copy(), torques(20, 1e-3)
    tau_copy = tau.copy()
    plant.rollout(q0, qd0, tau, 20, 1e-3)
    np.testing.assert_array_equal(q0, Q0)
    np.testing.assert_array_equal(qd0, QD0)
    np.testing.assert_array_equal(tau, tau_copy)


def test_constant_torque_equals_repeated_per_step_torque(plant: flexspace.Plant) -> None:
    steps, dt = 200, 1e-3
    tau = np.array([0.3, -1.0, 0.25])
    held = plant.rollout(Q0, QD0, tau, steps, dt)
    per_step = plant.rollout(Q0, QD0, np.tile(tau, (steps, 1)), steps, dt)
    np.testing.assert_array_equal(held.q, per_step.q)
    np.testing.assert_array_equal(held.qd, per_step.qd)
    assert np.abs(held.q[-1, :3] - Q0[:3]).max() > 1e-3  # the torque did move the arm


def test_per_step_torque_acts_over_its_own_step_only(plant: flexspace.Plant) -> None:
    steps, dt, k = 100, 1e-3, 40
    tau = torques(steps, dt)
    base = plant.rollout(Q0, QD0, tau, steps, dt)
    changed = tau.copy()
    changed[k:] += np.array([0.0, 0.5, 0.0])
    other = plant.rollout(Q0, QD0, changed, steps, dt)
    np.testing.assert_array_equal(other.q[: k + 1], base.q[: k + 1])  # before the change: same
    assert np.all(other.qd[k + 1, :3] != base.qd[k + 1, :3])  # the next sample responds


@pytest.mark.parametrize("integrator", ["rk4", "semi_implicit_euler"])
def test_rollout_equals_repeated_steps(plant: flexspace.Plant, integrator: str) -> None:
    steps, dt = 50, 1e-3
    tau = torques(steps, dt)
    traj = plant.rollout(Q0, QD0, tau, steps, dt, integrator=integrator)
    q, qd = Q0.copy(), QD0.copy()
    for k in range(steps):
        plant.step(q, qd, tau[k], dt, integrator=integrator)
        np.testing.assert_array_equal(q, traj.q[k + 1])
        np.testing.assert_array_equal(qd, traj.qd[k + 1])


def test_rk4_step_is_the_classical_formula(plant: flexspace.Plant) -> None:
    dt, tau = 2e-3, np.array([0.1, -0.7, 0.3])

    def f(y: np.ndarray) -> np.ndarray:
        return np.concatenate([y[5:], plant.forward_dynamics(y[:5], y[5:], tau)])

    y = np.concatenate([Q0, QD0])
    k1 = f(y)
    k2 = f(y + dt / 2 * k1)
    k3 = f(y + dt / 2 * k2)
    k4 = f(y + dt * k3)
    expected = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    q, qd = Q0.copy(), QD0.copy()
    plant.step(q, qd, tau, dt)
    np.testing.assert_allclose(np.concatenate([q, qd]), expected, rtol=1e-14, atol=1e-15)


def test_semi_implicit_euler_step_is_the_symplectic_euler_formula(plant: flexspace.Plant) -> None:
    dt, tau = 2e-3, np.array([0.1, -0.7, 0.3])
    qd1 = QD0 + dt * plant.forward_dynamics(Q0, QD0, tau)
    q1 = Q0 + dt * qd1
    q, qd = Q0.copy(), QD0.copy()
    plant.step(q, qd, tau, dt, integrator="semi_implicit_euler")
    np.testing.assert_allclose(qd, qd1, rtol=1e-15, atol=1e-16)
    np.testing.assert_allclose(q, q1, rtol=1e-15, atol=1e-16)


def test_integrators_converge_at_their_orders(plant: flexspace.Plant) -> None:
    """Final-state error against a fine RK4 reference: order 4 (RK4) and 1 (symplectic Euler)."""
    duration = 0.2
    ref = plant.rollout(Q0, QD0, np.array([0.1, -0.7, 0.3]), 8000, duration / 8000)
    orders = {}
    # step sizes in the asymptotic range (omega dt <= 0.25 for the ~480 rad/s free-free mode)
    for integrator, steps in (("rk4", (400, 800)), ("semi_implicit_euler", (4000, 8000))):
        errs = []
        for n in steps:
            traj = plant.rollout(Q0, QD0, np.array([0.1, -0.7, 0.3]), n, duration / n, integrator=integrator)
            errs.append(np.abs(traj.q[-1] - ref.q[-1]).max())
        orders[integrator] = np.log2(errs[0] / errs[1])
    assert orders["rk4"] == pytest.approx(4.0, abs=0.3)
    assert orders["semi_implicit_euler"] == pytest.approx(1.0, abs=0.15)


def test_blow_up_keeps_what_was_computed(plant: flexspace.Plant) -> None:
    steps, dt, good = 30, 1e-3, 10
    tau = torques(steps, dt)
    clean = plant.rollout(Q0, QD0, tau, steps, dt)
    tau[good:] = 1e300  # finite (so accepted) but drives the state to inf/NaN within a step
    traj = plant.rollout(Q0, QD0, tau, steps, dt)
    assert not traj.ok
    assert "non-finite" in traj.status
    assert traj.steps_completed == good
    assert traj.q.shape == (good + 1, 5) and traj.qd.shape == (good + 1, 5) and traj.t.shape == (good + 1,)
    np.testing.assert_array_equal(traj.q, clean.q[: good + 1])
    np.testing.assert_array_equal(traj.qd, clean.qd[: good + 1])
    assert np.all(np.isfinite(traj.q))


def test_blow_up_on_the_first_step(plant: flexspace.Plant) -> None:
    traj = plant.rollout(Q0, QD0, np.full(3, 1e300), 5, 1e-3)
    assert not traj.ok and traj.steps_completed == 0 and traj.q.shape == (1, 5)
    np.testing.assert_array_equal(traj.q[0], Q0)


def test_failed_step_raises_and_leaves_the_state_unchanged(plant: flexspace.Plant) -> None:
    q, qd = Q0.copy(), QD0.copy()
    with pytest.raises(RuntimeError, match="step failed: state became non-finite"):
        plant.step(q, qd, np.full(3, 1e300), 1e-3)
    np.testing.assert_array_equal(q, Q0)
    np.testing.assert_array_equal(qd, QD0)

"""Energy and angular momentum identities of the free-floating arm, measured along RK4 runs.

Initial state (physically reasonable, and used by every test here): the paper's initial
configuration th = (0.1, 1.5, -0.5) rad; the joints moving at 1 rad/s in opposite senses
(the order of the desired trajectory's peak joint rates, pi/3 rad/s); the link bent by
eta_1 = 5 mm (the order of the quasi-static deflection under the desired motion) with a small
second-mode component eta_2 = -0.1 mm, so that the fast mode (~480 rad/s free-free) carries
energy and the integrator's order is measured on the stiff part of the motion too.

1. tau = 0: E = T + U is conserved. RK4's energy error at dt = 1e-4 over 8 s must be below
   1e-7 relative and fall by >= 16x (the order 4) each time dt halves (4e-4 -> 2e-4 -> 1e-4).
2. tau0 = 0, arbitrary joint torques: the angular momentum about the system's centre of mass
   is conserved (tau1, tau2 are internal) to 1e-9 relative; it also equals the generalized
   momentum conjugate to th0, (D q')_0.
3. Any torques: E(t) - E(0) equals the work of the torques, to 1e-7 relative:
   a. per-step torques through the C++ rollout: with tau held constant over each step the
      exact work over the step is tau_k . (th(t_{k+1}) - th(t_k)), so W is a sum over the
      returned samples; the difference E - E0 - W is then the integrator's error only;
   b. smooth torques with the work integrated alongside as an extra state, W' = tau(t) . th',
      by a small Python RK4 over Plant.forward_dynamics (same stages for state and work).
   With tau0 != 0 also L(t) - L(0) = int tau0 dt.
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest

Q0 = np.array([0.1, 1.5, -0.5, 5e-3, -1e-4])
QD0 = np.array([0.0, 1.0, -1.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def plant() -> flexspace.Plant:
    return flexspace.Plant(flexspace.PlantParams.paper())


def energies(plant: flexspace.Plant, traj: flexspace.Rollout) -> np.ndarray:
    return np.array([plant.energy(q, qd) for q, qd in zip(traj.q, traj.qd)])


def relative_energy_drift(plant: flexspace.Plant, dt: float, duration: float = 8.0) -> float:
    traj = plant.rollout(Q0, QD0, np.zeros(3), int(round(duration / dt)), dt)
    assert traj.ok, traj.status
    E = energies(plant, traj)
    return float(np.max(np.abs(E - E[0])) / E[0])


def test_energy_conserved_by_rk4_with_fourth_order_convergence(plant: flexspace.Plant) -> None:
    drifts = [relative_energy_drift(plant, dt) for dt in (4e-4, 2e-4, 1e-4)]
    assert drifts[-1] < 1e-7, drifts
    ratios = [drifts[i] / drifts[i + 1] for i in range(2)]
    assert min(ratios) >= 16.0, (drifts, ratios)
    # Measured (x86-64, paper parameters): drifts ~ 7.7e-6, 2.4e-7, 7.5e-9; ratios ~ 32.


def joint_torques(t: np.ndarray, with_base: bool) -> np.ndarray:
    tau = np.column_stack([np.zeros_like(t), 2.0 * np.sin(1.3 * t), 0.3 - 0.5 * np.cos(2.1 * t)])
    if with_base:
        tau[:, 0] = 0.4 * np.sin(3.0 * t) + 0.1
    return tau


def test_angular_momentum_conserved_with_joint_torques(plant: flexspace.Plant) -> None:
    dt, duration = 1e-4, 4.0
    steps = int(round(duration / dt))
    qd0 = QD0 + np.array([0.05, 0.0, 0.0, 0.0, 0.0])  # a base spin too, so that L0 != 0
    tau = joint_torques(dt * np.arange(steps), with_base=False)
    traj = plant.rollout(Q0, qd0, tau, steps, dt)
    assert traj.ok, traj.status
    L = np.array([plant.angular_momentum(q, qd) for q, qd in zip(traj.q, traj.qd)])
    assert abs(L[0]) > 1.0
    assert np.max(np.abs(L - L[0])) <= 1e-9 * abs(L[0])
    # The joints did real work meanwhile (the test is not trivially at rest).
    E = energies(plant, traj)
    assert np.ptp(E) > 0.1 * E[0]
    # L is computed body by body; it must equal dT/dth0' = (D q')_0 (th0 is cyclic).
    for q, qd, momentum in zip(traj.q[::1000], traj.qd[::1000], L[::1000]):
        assert (plant.mass_matrix(q) @ qd)[0] == pytest.approx(momentum, rel=1e-13)


def test_energy_change_equals_work_of_per_step_torques(plant: flexspace.Plant) -> None:
    dt, duration = 1e-4, 4.0
    steps = int(round(duration / dt))
    tau = joint_torques(dt * np.arange(steps), with_base=True)
    traj = plant.rollout(Q0, QD0, tau, steps, dt)
    assert traj.ok, traj.status
    E = energies(plant, traj)
    # exact work of a torque held over [t_k, t_{k+1}]: tau_k . (th_{k+1} - th_k)
    W = np.concatenate([[0.0], np.cumsum(np.sum(tau * np.diff(traj.q[:, :3], axis=0), axis=1))])
    assert np.max(np.abs(W)) > 0.5 * E[0]
    assert np.max(np.abs(E - E[0] - W)) <= 1e-7 * np.max(np.abs(W))
    # the base torque is the only external one: dL/dt = tau0
    L = np.array([plant.angular_momentum(q, qd) for q, qd in zip(traj.q[::500], traj.qd[::500])])
    impulse = np.concatenate([[0.0], np.cumsum(tau[:, 0] * dt)])[::500]
    assert np.max(np.abs(L - L[0] - impulse)) <= 1e-9 * np.max(np.abs(L))


def test_energy_change_equals_work_integrated_alongside(plant: flexspace.Plant) -> None:
    """Smooth torques tau(t) and W' = tau(t) . th' integrated by one Python RK4 with the state.

    dt = 1e-4 as in the energy test: E - E0 - W is RK4's own error, O(dt^4) (measured: 1.1e-7
    of max |W| at dt = 2.5e-4, 1.1e-9 at 1e-4), not a property of the model."""
    dt, duration = 1e-4, 0.5

    def tau_of(t: float) -> np.ndarray:
        return 2.0 * joint_torques(np.array([t]), with_base=True)[0]

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        q, qd = y[:5], y[5:10]
        tau = tau_of(t)
        return np.concatenate([qd, plant.forward_dynamics(q, qd, tau), [tau @ qd[:3]]])

    y = np.concatenate([Q0, QD0, [0.0]])
    E0 = plant.energy(Q0, QD0)
    worst, w_max = 0.0, 0.0
    for k in range(int(round(duration / dt))):
        t = k * dt
        k1 = rhs(t, y)
        k2 = rhs(t + dt / 2, y + dt / 2 * k1)
        k3 = rhs(t + dt / 2, y + dt / 2 * k2)
        k4 = rhs(t + dt, y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        W = y[10]
        w_max = max(w_max, abs(W))
        worst = max(worst, abs(plant.energy(y[:5], y[5:10]) - E0 - W))
    assert w_max > 0.1 * E0
    assert worst <= 1e-7 * w_max


def test_twelve_modes_conserve_angular_momentum_and_balance_energy() -> None:
    """n = 12 with the bundled rotors and a payload (mass and rotary inertia), every mode bent at
    the start (eta_i = 5 mm / i^4: the strain energy falls with the mode's stiffness) and the base
    spinning. tau0 = 0: the angular momentum about the centre of mass stays constant to 1e-9 of
    |L| while the joint torques do work, and equals (D q')_0; with a base torque too, E - E0 is the
    work of the torques held over each step, to 1e-7, and L - L0 the base torque's impulse. The
    step, 2e-5 s, is 0.5 / omega_max of the free-joint modes (the step rule's explicit bound)."""
    n = 12
    params = flexspace.PlantParams.paper(
        n_modes=n, tip_mass=0.5, tip_inertia=1e-2, rotor_inertia=(1e-5, 2e-6), gear_ratio=(100.0, 100.0)
    )
    plant = flexspace.Plant(params)
    q0 = np.concatenate([Q0[:3], 5e-3 / np.arange(1, n + 1) ** 4])
    qd0 = np.concatenate([[0.05, 1.0, -1.0], np.zeros(n)])
    omega_max = plant.natural_frequencies(q0 * np.r_[1, 1, 1, np.zeros(n)], "free").max()
    dt, steps = 2e-5, 25_000
    assert omega_max * dt <= 0.5, omega_max
    t = dt * np.arange(steps)
    joint = joint_torques(t, with_base=False)
    run = plant.rollout(q0, qd0, joint, steps, dt)
    assert run.ok, run.status
    L = np.array([plant.angular_momentum(q, qd) for q, qd in zip(run.q[::500], run.qd[::500])])
    assert abs(L[0]) > 1.0
    assert np.max(np.abs(L - L[0])) <= 1e-9 * abs(L[0])
    for q, qd, momentum in zip(run.q[::2500], run.qd[::2500], L[::5]):
        assert (plant.mass_matrix(q) @ qd)[0] == pytest.approx(momentum, rel=1e-12)

    tau = joint_torques(t, with_base=True)
    run = plant.rollout(q0, qd0, tau, steps, dt)
    assert run.ok, run.status
    W = np.concatenate([[0.0], np.cumsum(np.sum(tau * np.diff(run.q[:, :3], axis=0), axis=1))])[::100]
    E = np.array([plant.energy(q, qd) for q, qd in zip(run.q[::100], run.qd[::100])])
    assert np.max(np.abs(W)) > 0.3  # [J] the torques did work worth checking (E0 = 5.4 J)
    assert np.max(np.abs(E - E[0] - W)) <= 1e-7 * np.max(np.abs(W))
    L = np.array([plant.angular_momentum(q, qd) for q, qd in zip(run.q[::500], run.qd[::500])])
    impulse = np.concatenate([[0.0], np.cumsum(tau[:, 0] * dt)])[::500]
    assert np.max(np.abs(L - L[0] - impulse)) <= 1e-9 * np.max(np.abs(L))

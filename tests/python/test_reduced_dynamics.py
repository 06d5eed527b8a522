"""Reduced rigid dynamics (docs/conventions.md, C5): D_req th'' + C_req = tau, exactly.

D_req = Drr - Drf Dff^-1 Dfr and C_req = h_r - Drf Dff^-1 h_f (K eta inside h_f). The identity
holds for any motion of the full model, so it is checked (a) at random states and torques with
q'' from Plant.forward_dynamics, and (b) along an RK4 solution with time-varying torques, with
th'' taken from the forward dynamics at each sampled state. Also: the blocks are built from D
and h as the spec says, D_req is symmetric positive definite, and it is independent of th0.
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest
from flexspace import PlantParams

RTOL = 1e-10


def check_identity(plant: flexspace.Plant, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> None:
    D_req, C_req = plant.reduced_dynamics(q, qd)
    qdd = plant.forward_dynamics(q, qd, tau)
    lhs = D_req @ qdd[:3] + C_req
    scale = np.abs(D_req @ qdd[:3]).max() + np.abs(C_req).max() + np.abs(tau).max()
    np.testing.assert_allclose(lhs, tau, rtol=0, atol=RTOL * scale)


@pytest.mark.parametrize(("n", "shapes"), [(1, "cantilever"), (2, "cantilever"), (6, "cantilever"), (3, "polynomial")])
def test_reduced_dynamics_identity_at_random_states(n: int, shapes: str) -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=n, shapes=shapes))
    rng = np.random.default_rng(20 + n)
    for _ in range(20):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.02 * rng.standard_normal(n)])
        qd = rng.standard_normal(3 + n)
        check_identity(plant, q, qd, 5 * rng.standard_normal(3))


def test_reduced_dynamics_identity_along_a_forward_dynamics_solution() -> None:
    plant = flexspace.Plant(PlantParams.paper())
    dt, steps = 1e-3, 2000
    t = dt * np.arange(steps)
    tau = np.column_stack([0.5 * np.sin(t), 1.5 * np.cos(2 * t), -0.4 + 0.2 * np.sin(5 * t)])
    traj = plant.rollout(np.array([0.1, 1.5, -0.5, 0.0, 0.0]), np.zeros(5), tau, steps, dt)
    assert traj.ok
    assert np.abs(traj.q[:, 3]).max() > 1e-4  # the link does bend along the way
    for k in range(0, steps, 50):
        check_identity(plant, traj.q[k], traj.qd[k], tau[k])


def test_reduced_dynamics_blocks_follow_the_spec() -> None:
    plant = flexspace.Plant(PlantParams.paper(n_modes=3))
    rng = np.random.default_rng(2)
    for _ in range(10):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, 3), 0.05 * rng.standard_normal(3)])
        qd = rng.standard_normal(6)
        D = plant.mass_matrix(q)
        h = plant.bias_forces(q, qd)
        X = np.linalg.solve(D[3:, 3:], D[3:, :3])  # Dff^-1 Dfr
        D_req, C_req = plant.reduced_dynamics(q, qd)
        np.testing.assert_allclose(D_req, D[:3, :3] - D[:3, 3:] @ X, rtol=0, atol=1e-13 * np.abs(D).max())
        np.testing.assert_allclose(C_req, h[:3] - X.T @ h[3:], rtol=0, atol=1e-12 * np.abs(h).max())
        # D_req is a Schur complement of a positive definite matrix: symmetric positive definite
        np.testing.assert_allclose(D_req, D_req.T, rtol=0, atol=1e-14 * np.abs(D_req).max())
        np.linalg.cholesky(D_req)
        q2 = q.copy()
        q2[0] += 1.0
        np.testing.assert_allclose(plant.reduced_dynamics(q2, qd)[0], D_req, rtol=0, atol=1e-13 * np.abs(D_req).max())


def test_reduced_inertia_of_joint_2_is_small_at_the_paper_configuration() -> None:
    """The spec's warning: D_req[2, 2] is of order 1e-3 kg m^2 at th = (0.1, 1.5, -0.5), because
    the first cantilever mode is nearly a rigid rotation of link 2."""
    plant = flexspace.Plant(PlantParams.paper())
    D_req, _ = plant.reduced_dynamics(np.array([0.1, 1.5, -0.5, 0.0, 0.0]), np.zeros(5))
    assert 1e-4 < D_req[2, 2] < 1e-2
    assert D_req[2, 2] < 0.05 * plant.mass_matrix(np.array([0.1, 1.5, -0.5, 0.0, 0.0]))[2, 2]

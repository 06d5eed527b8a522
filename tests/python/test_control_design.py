"""Lyapunov P (Eq. 21) and the hybrid trajectory's LQR (Eq. 35-40), checked against their
defining equations, and their failure modes."""

import numpy as np
import pytest
from flexspace import Plant
from flexspace.design import error_state_matrices, hybrid_lqr, lyapunov_matrix, tracking_error_matrix


def test_tracking_error_matrix_uses_the_corrected_gain_order():
    A = tracking_error_matrix([1, 2, 3], [4, 5, 6])
    # e'' = -kp e - kv e' (docs/conventions.md, E1: the paper prints the gains swapped)
    np.testing.assert_array_equal(A[3:, :3], -np.diag([1, 2, 3]))
    np.testing.assert_array_equal(A[3:, 3:], -np.diag([4, 5, 6]))


def test_lyapunov_matrix_solves_its_equation_and_is_positive_definite():
    A = tracking_error_matrix(1.0, 3.0)
    P = lyapunov_matrix(1.0, 3.0, 50.0)
    np.testing.assert_allclose(P @ A + A.T @ P, -50 * np.eye(6), atol=1e-10)
    assert np.all(np.linalg.eigvalsh(P) > 0)
    # Closed form for the scalar channel: p2 = q/2 = 25, p3 = q/3 = 16.67, p1 = 3 p2 + p3.
    np.testing.assert_allclose([P[0, 3], P[3, 3], P[0, 0]], [25.0, 100 / 6, 75 + 100 / 6], rtol=1e-12)


def test_lqr_solves_the_riccati_equation_and_stabilises():
    plant = Plant()
    q0 = np.array([0.1, 1.5, -0.5, 0.0, 0.0])
    D = plant.mass_matrix(q0)
    d = hybrid_lqr(D, plant.stiffness, plant.damping, 1.0, 50.0, np.eye(10), np.eye(3), q_design=q0)
    c, dd, G = d.c, d.d, d.G
    residual = G @ c + c.T @ G - G @ dd @ dd.T @ G + np.eye(10)
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(G))
    assert np.max(d.closed_loop_eigenvalues.real) < 0
    N = 2 * np.eye(10) + c.T @ G + G @ c
    assert d.mu == pytest.approx(np.linalg.eigvalsh(N)[0] / (2 * np.linalg.eigvalsh(G)[-1]), rel=1e-12)
    assert d.mu > 0
    np.testing.assert_allclose(d.K_F, dd.T @ G, rtol=1e-12)


def test_error_state_matrices_match_eq_35():
    plant = Plant()
    D = plant.mass_matrix(np.array([0.1, 1.5, -0.5, 0.0, 0.0]))
    c, d = error_state_matrices(D, plant.stiffness, np.zeros((2, 2)), [1, 1, 1], [50, 50, 50])
    Dg_inv = np.linalg.inv(D[3:, 3:])
    np.testing.assert_allclose(c[5:7, 0:2], -Dg_inv @ plant.stiffness)
    np.testing.assert_allclose(c[5:7, 2:5], Dg_inv @ D[3:, :3] * 50)
    np.testing.assert_allclose(c[7:10, 2:5], -50 * np.eye(3))
    np.testing.assert_allclose(d[5:7], -Dg_inv @ D[3:, :3])
    np.testing.assert_allclose(d[7:], np.eye(3))


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"kp": [1, 0, 1]}, "kp"),
        ({"kv": [1, 1, np.nan]}, "kv"),
        ({"Q": -1.0}, "Q"),
        ({"Q": np.ones((6, 6))}, "Q"),
    ],
)
def test_lyapunov_refuses_bad_gains(kwargs, needle):
    args = {"kp": 1.0, "kv": 3.0, "Q": 50.0} | kwargs
    with pytest.raises(ValueError, match=needle):
        lyapunov_matrix(args["kp"], args["kv"], args["Q"])


def test_lqr_refuses_unstabilizable_design():
    # Without stiffness, damping or coupling the modal coordinates are double integrators that
    # F cannot reach: the design must be refused, not solved into garbage.
    D = np.eye(5)
    with pytest.raises(ValueError, match="stabilizable"):
        hybrid_lqr(D, np.zeros((2, 2)), np.zeros((2, 2)), 1.0, 50.0, np.eye(10), np.eye(3))


def test_lqr_refuses_bad_weights():
    plant = Plant()
    D = plant.mass_matrix(np.array([0.1, 1.5, -0.5, 0.0, 0.0]))
    with pytest.raises(ValueError, match="lqr.r"):
        hybrid_lqr(D, plant.stiffness, plant.damping, 1.0, 50.0, np.eye(10), -np.eye(3))
    with pytest.raises(ValueError, match="lqr.q"):
        hybrid_lqr(D, plant.stiffness, plant.damping, 1.0, 50.0, np.eye(9), np.eye(3))

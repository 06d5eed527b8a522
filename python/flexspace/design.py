"""Control design in SciPy: the Lyapunov matrix P of the RBF law and the LQR of the hybrid
trajectory (paper Eq. 21, 35-40; docs/conventions.md, E1, E5, E6).

Every check fails with a ``ValueError`` that names the offending input.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg


def _diag3(name: str, value) -> np.ndarray:
    v = np.atleast_1d(np.asarray(value, dtype=float))
    if v.size == 1:
        v = np.repeat(v, 3)
    if v.shape != (3,):
        raise ValueError(f"{name} must be a scalar or 3 diagonal entries, got shape {v.shape}")
    if not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"{name} = {v.tolist()} must be positive and finite (a positive definite diagonal)")
    return v


def tracking_error_matrix(kp, kv) -> np.ndarray:
    """A of x' = A x + B f for x = (e, e'): A = [[0, I], [-kp, -kv]] (E1 of docs/conventions.md: the paper swaps
    the gains)."""
    kp, kv = _diag3("kp", kp), _diag3("kv", kv)
    A = np.zeros((6, 6))
    A[:3, 3:] = np.eye(3)
    A[3:, :3] = -np.diag(kp)
    A[3:, 3:] = -np.diag(kv)
    return A


def _spd(name: str, M, size: int) -> np.ndarray:
    M = np.asarray(M, dtype=float)
    if M.ndim == 0 or (M.ndim == 1 and M.size == 1):
        M = float(M) * np.eye(size)
    elif M.ndim == 1:
        M = np.diag(M)
    if M.shape != (size, size):
        raise ValueError(f"{name} must be a scalar, {size} diagonal entries or a {size}x{size} matrix, got {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError(f"{name} contains NaN or inf")
    if not np.allclose(M, M.T, rtol=1e-12, atol=1e-12):
        raise ValueError(f"{name} must be symmetric")
    lam = np.linalg.eigvalsh(M)
    if lam[0] <= 0:
        raise ValueError(f"{name} must be positive definite; smallest eigenvalue {lam[0]:.3g}")
    return M


def lyapunov_matrix(kp, kv, Q) -> np.ndarray:
    """P solving P A + A^T P = -Q (paper Eq. 21), checked symmetric positive definite."""
    A = tracking_error_matrix(kp, kv)
    Q = _spd("Q", Q, 6)
    if np.max(np.linalg.eigvals(A).real) >= 0:
        raise ValueError("kp, kv do not make A = [[0, I], [-kp, -kv]] Hurwitz: every gain must be positive")
    # Solve in the scaled state (sqrt(kp) e, e'), where A is balanced (entries ~ sqrt(kp) and kv
    # instead of 1 and kp): with kp = 1e12 the unscaled solve loses every digit of P.
    s = np.concatenate([np.sqrt(np.diag(A[3:, :3]) * -1.0), np.ones(3)])
    A_s = A * s[:, None] / s[None, :]
    Q_s = Q / s[:, None] / s[None, :]
    P = scipy.linalg.solve_continuous_lyapunov(A_s.T, -Q_s) * s[:, None] * s[None, :]
    P = 0.5 * (P + P.T)
    if np.linalg.eigvalsh(P)[0] <= 0 or not np.all(np.isfinite(P)):
        raise ValueError(
            "the Lyapunov solution P is not positive definite to double precision (A is Hurwitz, but "
            f"kp = {np.diag(-A[3:, :3]).tolist()}, kv = {np.diag(-A[3:, 3:]).tolist()} are too far apart in scale)"
        )
    return P


@dataclasses.dataclass
class HybridDesign:
    """The LQR of the hybrid trajectory at one design point."""

    K_F: np.ndarray  # (3, 2n+6): F = -K_F z, z = (eta, e, eta', e')
    G: np.ndarray  # Riccati solution
    c: np.ndarray  # system matrix of Eq. 35
    d: np.ndarray  # input matrix of Eq. 35
    closed_loop_eigenvalues: np.ndarray
    mu: float  # Eq. 40 bound min eig(N) / (2 max eig(G)), N = 2q + c^T G + G c
    q_design: np.ndarray  # configuration at which the nominal blocks were evaluated


def error_state_matrices(D: np.ndarray, K: np.ndarray, C_ff: np.ndarray, a, b):
    """c, d of Eq. 35 from the nominal flexible blocks (D_g of the paper is D_ff, E5).

    z = (eta, e, eta', e'), z' = c z + d F + E with E treated as a disturbance.
    """
    a, b = np.diag(_diag3("a", a)), np.diag(_diag3("b", b))
    n = D.shape[0] - 3
    D_ff, D_fr = D[3:, 3:], D[3:, :3]
    Dg_inv = np.linalg.inv(D_ff)
    Z_nn, Z_n3, Z_3n = np.zeros((n, n)), np.zeros((n, 3)), np.zeros((3, n))
    I_n, I_3 = np.eye(n), np.eye(3)
    c = np.block(
        [
            [Z_nn, Z_n3, I_n, Z_n3],
            [Z_3n, np.zeros((3, 3)), Z_3n, I_3],
            [-Dg_inv @ K, Dg_inv @ D_fr @ b, -Dg_inv @ C_ff, Dg_inv @ D_fr @ a],
            [Z_3n, -b, Z_3n, -a],
        ]
    )
    d = np.vstack([Z_n3, np.zeros((3, 3)), -Dg_inv @ D_fr, I_3])
    return c, d


def hybrid_lqr(D: np.ndarray, K: np.ndarray, C_ff: np.ndarray, a, b, q_weight, r_weight, q_design=None) -> HybridDesign:
    """LQR virtual force F = -r^-1 d^T G z of Eq. 37-38 at the configuration whose nominal mass
    matrix is D (n_dof x n_dof). Raises ValueError if (c, d) is not stabilizable or q, r are not
    positive definite."""
    n_z = 2 * D.shape[0]
    c, d = error_state_matrices(D, K, C_ff, a, b)
    q = _spd("lqr.q", q_weight, n_z)
    r = _spd("lqr.r", r_weight, 3)
    # Stabilizability (PBH test on the unstable and marginal modes).
    for lam in np.linalg.eigvals(c):
        if lam.real >= -1e-12:
            rank = np.linalg.matrix_rank(np.hstack([lam * np.eye(n_z) - c, d]), tol=1e-9)
            if rank < n_z:
                raise ValueError(
                    f"hybrid LQR design is not stabilizable: mode with eigenvalue {lam:.4g} is uncontrollable by F"
                )
    try:
        G = scipy.linalg.solve_continuous_are(c, d, q, r)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise ValueError(f"hybrid LQR design failed: the Riccati equation has no stabilizing solution ({exc})") from exc
    G = 0.5 * (G + G.T)
    K_F = np.linalg.solve(r, d.T @ G)
    eig = np.linalg.eigvals(c - d @ K_F)
    if np.max(eig.real) >= 0:
        raise ValueError("hybrid LQR design: the closed loop c - d K_F is not stable")
    N = 2 * q + c.T @ G + G @ c
    N = 0.5 * (N + N.T)
    mu = float(np.linalg.eigvalsh(N)[0] / (2 * np.linalg.eigvalsh(G)[-1]))
    return HybridDesign(
        K_F=K_F,
        G=G,
        c=c,
        d=d,
        closed_loop_eigenvalues=eig,
        mu=mu,
        q_design=None if q_design is None else np.asarray(q_design, float),
    )

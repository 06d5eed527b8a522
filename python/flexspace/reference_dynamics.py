"""Pure-NumPy reference dynamics of the plant, derived independently of the C++ core.

This module recomputes D(q), h(q, q') and q'' straight from the kinematics of
docs/conventions.md, C2, without any of the C++ core's algebra (no basis Gram matrices, no factored
Jacobians, no subtraction of the momentum term): every body is a set of mass points whose
velocity *relative to the system's centre of mass* is written as a Jacobian times q'.

With r_b the position of mass point b relative to the base centroid O0, J_b = dr_b/dq and
J_c = (1/M) sum_b m_b J_b the Jacobian of the system's centre of mass, the kinetic energy is

    T = 1/2 sum_b m_b |(J_b - J_c) q'|^2 + 1/2 J0 phi0'^2 + 1/2 J1 phi1'^2,

because the linear momentum is zero and the base translation drops out (Koenig's theorem).
So, with R_b = J_b - J_c and a_b = (d/dt J_b) q' the velocity-product acceleration,

    D = sum_b m_b R_b^T R_b + rotational terms,
    h = sum_b m_b R_b^T (a_b - a_c) + [0; K eta + C_d eta'],   a_c = (1/M) sum_b m_b a_b.

The mass points are the base centroid (m0, J_b = 0: positions are relative to it), the
centroid of link 1 (m1) and the flexible link sampled at composite Gauss-Legendre nodes
(weight rho w_g). The quadrature here (12 panels x 24 points, NumPy's ``leggauss``) is a
different rule from the C++ core's (16 panels x 20 points); both are exact to rounding for
these integrands, which is part of what the comparison checks.

The shape functions are evaluated from their own formula (no call into the C++ core); the
cantilever roots are found here by Newton's method on cos z + 1/cosh z = 0.

Public functions take a :class:`flexspace.PlantParams`: :func:`mass_matrix`,
:func:`bias_forces`, :func:`forward_dynamics`, plus :func:`kinetic_energy`,
:func:`stiffness_matrix`, :func:`shape_functions` and :func:`cantilever_roots`. Everything that
depends only on the parameters is cached per parameter set (:func:`beam_samples`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .params import PlantParams

__all__ = [
    "BeamSamples",
    "beam_samples",
    "bias_forces",
    "cantilever_roots",
    "damping_matrix",
    "forward_dynamics",
    "kinetic_energy",
    "mass_matrix",
    "mass_matrix_and_bias",
    "shape_functions",
    "stiffness_matrix",
]

_PANELS = 12
_POINTS = 24


def cantilever_roots(n: int) -> np.ndarray:
    """First n roots z_i of 1 + cos z cosh z = 0 (z_i = b_i l2), to rounding."""
    z = (np.arange(1, n + 1) - 0.5) * np.pi  # asymptotically exact start
    for _ in range(50):
        g = np.cos(z) + 1.0 / np.cosh(z)  # same roots, well scaled for large z
        dg = -np.sin(z) - np.tanh(z) / np.cosh(z)
        step = g / dg
        z = z - step
        if np.all(np.abs(step) <= 1e-15 * z):
            break
    return z


def shape_functions(params: PlantParams, x: np.ndarray, derivative: int = 0) -> np.ndarray:
    """phi_i^(derivative)(x) for i = 1..n, shape (n, len(x)).

    Cantilever: phi = cosh bx - cos bx - s (sinh bx - sin bx). The large terms cosh bx and
    s sinh bx nearly cancel when b x is large, so cosh bx - s sinh bx is evaluated as
    e^{-bx} + (1 - s) sinh bx with 1 - s = (sin bl - cos bl - e^{-bl}) / (sinh bl + sin bl).
    Polynomial: phi_i = (x / l2)^(i + 1).
    """
    x = np.asarray(x, dtype=float)
    n, l2 = params.n_modes, params.l2
    if params.shapes == "polynomial":
        p = np.arange(2, n + 2)[:, None]
        xi = x[None, :] / l2
        if derivative == 0:
            return xi**p
        if derivative == 1:
            return p * xi ** (p - 1) / l2
        return p * (p - 1) * xi ** (p - 2) / l2**2
    bl = cantilever_roots(n)[:, None]
    b = bl / l2
    bx = b * x[None, :]
    den = np.sinh(bl) + np.sin(bl)
    s = (np.cosh(bl) + np.cos(bl)) / den
    one_minus_s = (np.sin(bl) - np.cos(bl) - np.exp(-bl)) / den
    # hyperbolic part H(bx) = cosh bx - s sinh bx and its derivatives in bx
    e_minus = np.exp(-bx)
    sh, ch = np.sinh(bx), np.cosh(bx)
    c, sn = np.cos(bx), np.sin(bx)
    if derivative == 0:
        return e_minus + one_minus_s * sh - c + s * sn
    if derivative == 1:
        # d/d(bx) H = sinh bx - s cosh bx = -e^{-bx} + (1 - s) cosh bx
        return b * (-e_minus + one_minus_s * ch + sn + s * c)
    return b**2 * (e_minus + one_minus_s * sh + c - s * sn)


@dataclass(frozen=True)
class BeamSamples:
    """Quadrature of the flexible link: nodes x (G,), mass weights rho*w (G,), phi (n, G)."""

    x: np.ndarray
    mass: np.ndarray
    phi: np.ndarray
    point_mass: np.ndarray  # (G+2,): m0, m1, then the beam's mass weights
    stiffness: np.ndarray  # K (n, n)
    damping: np.ndarray  # C_d (n, n)
    total_mass: float


@functools.lru_cache(maxsize=32)
def beam_samples(params: PlantParams) -> BeamSamples:
    """Everything that depends only on the parameters, cached per (hashable) parameter set."""
    g, w = np.polynomial.legendre.leggauss(_POINTS)
    h = params.l2 / _PANELS
    left = h * np.arange(_PANELS)[:, None]
    x = (left + 0.5 * h * (g[None, :] + 1.0)).ravel()
    wx = np.tile(0.5 * h * w, _PANELS)
    phi = shape_functions(params, x)
    phi_dd = shape_functions(params, x, derivative=2)
    stiffness = params.EI * (phi_dd * wx) @ phi_dd.T
    modal_mass = params.rho * np.einsum("ig,g,ig->i", phi, wx, phi)
    zeta = np.zeros(params.n_modes)
    zeta[: len(params.damping_ratio)] = params.damping_ratio
    damping = np.diag(2.0 * zeta * np.sqrt(np.diag(stiffness) * modal_mass))
    mass = params.rho * wx
    point_mass = np.concatenate(([params.m0, params.m1], mass))
    for a in (x, mass, phi, point_mass, stiffness, damping):
        a.setflags(write=False)
    return BeamSamples(
        x=x,
        mass=mass,
        phi=phi,
        point_mass=point_mass,
        stiffness=stiffness,
        damping=damping,
        total_mass=params.m0 + params.m1 + params.rho * params.l2,
    )


def stiffness_matrix(params: PlantParams) -> np.ndarray:
    """K_ij = EI int phi_i'' phi_j'' dx, by quadrature."""
    return beam_samples(params).stiffness


def damping_matrix(params: PlantParams) -> np.ndarray:
    """C_d = diag(2 zeta_i sqrt(K_ii rho int phi_i^2 dx)) (zero unless damping_ratio is set)."""
    return beam_samples(params).damping


def _kinematics(params: PlantParams, q: np.ndarray, qd: np.ndarray | None):
    """Masses m (B,), Jacobians J (B, 2, n_dof) and, if qd is given, velocity-product
    accelerations a (B, 2) of every mass point; positions are relative to O0.

    Points: 0 = base centroid O0 (J = 0, a = 0), 1 = link-1 centroid C1, 2.. = beam nodes.
    """
    p = params
    beam = beam_samples(p)
    nd = 3 + p.n_modes
    ph0 = q[0]
    ph1 = ph0 + q[1]
    ph2 = ph1 + q[2]
    # e(a) = (cos a, sin a), n(a) = (-sin a, cos a); d e(a)/da = n(a), d n(a)/da = -e(a).
    e0 = np.array([math.cos(ph0), math.sin(ph0)])
    e1 = np.array([math.cos(ph1), math.sin(ph1)])
    e2 = np.array([math.cos(ph2), math.sin(ph2)])
    n0 = np.array([-e0[1], e0[0]])
    n1 = np.array([-e1[1], e1[0]])
    n2 = np.array([-e2[1], e2[0]])
    x = beam.x
    u = q[3:] @ beam.phi  # (G,) deflection along n2

    J = np.zeros((x.size + 2, 2, nd))
    # C1 = l0 e(phi0) + a1 e(phi1). th0 turns phi0, phi1, phi2; th1 turns phi1, phi2; th2 phi2.
    J[1, :, 0] = p.l0 * n0 + p.a1 * n1
    J[1, :, 1] = p.a1 * n1
    # r(x) = l0 e0 + l1 e1 + x e2 + u(x) n2;  d/dphi2 (x e2 + u n2) = x n2 - u e2.
    turn2 = np.outer(x, n2) - np.outer(u, e2)  # (G, 2)
    J[2:, :, 2] = turn2
    J[2:, :, 1] = turn2 + p.l1 * n1
    J[2:, :, 0] = J[2:, :, 1] + p.l0 * n0
    J[2:, :, 3:] = n2[None, :, None] * beam.phi.T[:, None, :]  # d r / d eta_i = phi_i n2
    if qd is None:
        return beam.point_mass, J, None

    w0 = qd[0]
    w1 = w0 + qd[1]
    w2 = w1 + qd[2]
    ud = qd[3:] @ beam.phi  # deflection rate u'(x)
    a = np.zeros((x.size + 2, 2))
    # d^2/dt^2 (l e(phi)) with phi'' = 0 is -l phi'^2 e(phi)
    a[1] = -p.l0 * w0**2 * e0 - p.a1 * w1**2 * e1
    # d^2/dt^2 (x e2 + u n2) with zero second derivatives: -(x w2^2 + 2 u' w2) e2 - u w2^2 n2
    a[2:] = (-p.l0 * w0**2 * e0 - p.l1 * w1**2 * e1) - np.outer(x * w2**2 + 2.0 * ud * w2, e2) - np.outer(u * w2**2, n2)
    return beam.point_mass, J, a


def _add_rotational_inertia(params: PlantParams, D: np.ndarray) -> None:
    """Adds J0 phi0'^2 + J1 phi1'^2 and the joint rotors' J_r,i (omega_up,i + N_i th_i')^2 as
    quadratic forms in q' (phi0' = th0', phi1' = th0' + th1'; rotor 1 rides on the base, rotor 2
    on the rigid link): each is J w w^T for the row w with w . q' the body's angular rate."""
    rates = [(params.J0, [1.0, 0.0, 0.0]), (params.J1, [1.0, 1.0, 0.0])]
    (n1, n2), (j1, j2) = params.gear_ratio, params.rotor_inertia
    rates += [(j1, [1.0, n1, 0.0]), (j2, [1.0, 1.0, n2])]
    for inertia, row in rates:
        w = np.array(row)
        D[:3, :3] += inertia * np.outer(w, w)


def _relative(m: np.ndarray, J: np.ndarray, a: np.ndarray | None):
    """Jacobians and accelerations relative to the system's centre of mass, as (2B, n_dof) and
    (2B,) stacks, with the point masses repeated per axis."""
    M = m.sum()
    R = J - np.tensordot(m, J, axes=1) / M
    R = R.reshape(-1, J.shape[2])
    m2 = np.repeat(m, 2)
    if a is None:
        return m2, R, None
    return m2, R, (a - (m @ a) / M).ravel()


def _mass_and_bias(params: PlantParams, q: np.ndarray, qd: np.ndarray | None):
    q = np.asarray(q, dtype=float)
    m, J, a = _kinematics(params, q, None if qd is None else np.asarray(qd, dtype=float))
    m2, R, ar = _relative(m, J, a)
    Rm = R * m2[:, None]
    D = Rm.T @ R
    _add_rotational_inertia(params, D)
    if qd is None:
        return D, None
    beam = beam_samples(params)
    h = Rm.T @ ar
    h[3:] += beam.stiffness @ q[3:] + beam.damping @ np.asarray(qd, dtype=float)[3:]
    return D, h


def mass_matrix(params: PlantParams, q: np.ndarray) -> np.ndarray:
    """D(q), (3+n, 3+n): sum over mass points of m (J - J_c)^T (J - J_c), plus J0, J1 terms."""
    return _mass_and_bias(params, q, None)[0]


def bias_forces(params: PlantParams, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """h(q, q') = sum m (J - J_c)^T (a - a_c) + [0; K eta + C_d eta']."""
    return _mass_and_bias(params, q, qd)[1]


def mass_matrix_and_bias(params: PlantParams, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(D, h) from one kinematics pass."""
    return _mass_and_bias(params, q, qd)


def kinetic_energy(params: PlantParams, q: np.ndarray, qd: np.ndarray) -> float:
    """1/2 q'^T D q'."""
    qd = np.asarray(qd, dtype=float)
    return 0.5 * float(qd @ mass_matrix(params, q) @ qd)


def forward_dynamics(params: PlantParams, q: np.ndarray, qd: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """q'' from D q'' + h = [tau; 0] by a Cholesky factorisation of D (which raises
    ``numpy.linalg.LinAlgError`` if D is not positive definite)."""
    D, h = _mass_and_bias(params, q, qd)
    rhs = -h
    rhs[:3] += np.asarray(tau, dtype=float)
    return scipy.linalg.cho_solve((np.linalg.cholesky(D), True), rhs, check_finite=False)

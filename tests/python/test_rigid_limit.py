"""Rigid limit: at eta = 0, D's rigid 3x3 block is the textbook free-floating three-body chain.

Built here with barycentric vectors (Vafa & Dubowsky's virtual-manipulator construction, as in
Papadopoulos & Dubowsky 1991), which shares nothing with the C++ core's formulation:

Bodies 0 (base), 1 (rigid link), 2 (the flexible link taken rigid: a uniform rod of mass
m2 = rho l2 and inertia m2 l2^2 / 12 about its centroid at l2/2 from O2). For each body k its
barycentre B_k is the centre of mass of body k with the mass of every body inboard of it
lumped at its inboard joint and the mass of every body outboard lumped at its outboard joint.
With V_ki the body-fixed vector from B_k to the centroid of body k (i = k) or to the joint
of body k that leads towards body i (i != k), the position of body i's centroid relative to
the system's centre of mass is

    r_i = sum_k V_ki,

each V_ki turning with body k only. Hence r_i' = sum_k phi_k' perp(V_ki) and, in absolute
angle rates, T = 1/2 phi'^T H phi' with H_kl = sum_i m_i V_ki . V_li + delta_kl J_k. With
phi' = S th' (phi0 = th0, phi1 = th0 + th1, phi2 = th0 + th1 + th2), D_rr = S^T H S.
"""

from __future__ import annotations

import flexspace
import numpy as np
import pytest
from flexspace import PlantParams


def e(a: float) -> np.ndarray:
    return np.array([np.cos(a), np.sin(a)])


def barycentric_vectors(p: PlantParams, th: np.ndarray) -> np.ndarray:
    """V[k, i] (3, 3, 2) for the chain at relative angles th."""
    phi = np.cumsum(th)
    m = np.array([p.m0, p.m1, p.rho * p.l2])
    M = m.sum()
    # Along each body's axis: positions (from the body's own inboard reference point) of its
    # centroid, its inboard joint and its outboard joint; the base's reference is its centroid.
    centroid = np.array([0.0, p.a1, p.l2 / 2])
    inboard = np.array([np.nan, 0.0, 0.0])
    outboard = np.array([p.l0, p.l1, np.nan])
    V = np.zeros((3, 3, 2))
    for k in range(3):
        mass_in = m[:k].sum()
        mass_out = m[k + 1 :].sum()
        moment = m[k] * centroid[k]
        if k > 0:
            moment += mass_in * inboard[k]
        if k < 2:
            moment += mass_out * outboard[k]
        b = moment / M  # barycentre along body k's axis
        for i in range(3):
            if i == k:
                s = centroid[k] - b
            elif i > k:
                s = outboard[k] - b
            else:
                s = inboard[k] - b
            V[k, i] = s * e(phi[k])
    return V


def textbook_rigid_block(p: PlantParams, th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    V = barycentric_vectors(p, th)
    m = np.array([p.m0, p.m1, p.rho * p.l2])
    J = np.array([p.J0, p.J1, p.rho * p.l2**3 / 12])
    H = np.einsum("i,kix,lix->kl", m, V, V) + np.diag(J)
    S = np.tril(np.ones((3, 3)))
    r = V.sum(axis=0)  # (3 bodies, 2): centroid positions relative to the system centre of mass
    return S.T @ H @ S, r


PARAMETER_SETS = [
    PlantParams.paper(),
    PlantParams.paper(n_modes=5),
    PlantParams.paper(shapes="polynomial", n_modes=3),
    PlantParams(m0=3.0, l0=0.7, J0=0.4, m1=5.0, l1=1.1, a1=0.0, J1=0.9, l2=2.2, rho=2.5, EI=3.0, n_modes=1),
    PlantParams(m0=12.0, l0=2.0, J0=6.0, m1=0.5, l1=0.5, a1=0.5, J1=0.01, l2=0.4, rho=0.2, EI=90.0, n_modes=4),
]


@pytest.mark.parametrize("params", PARAMETER_SETS, ids=lambda p: f"n{p.n_modes}-{p.shapes}-m0={p.m0}")
def test_rigid_block_equals_barycentric_three_body_chain(params: PlantParams) -> None:
    plant = flexspace.Plant(params)
    rng = np.random.default_rng(int(params.m0 * 10) + params.n_modes)
    for _ in range(20):
        th = rng.uniform(-np.pi, np.pi, 3)
        q = np.concatenate([th, np.zeros(params.n_modes)])
        D_ref, r = textbook_rigid_block(params, th)
        D = plant.mass_matrix(q)
        np.testing.assert_allclose(D[:3, :3], D_ref, rtol=0, atol=1e-13 * np.abs(D_ref).max())
        # the barycentric construction itself: the centroids balance about the centre of mass ...
        m = np.array([params.m0, params.m1, params.rho * params.l2])
        np.testing.assert_allclose(m @ r, 0.0, atol=1e-14 * m.sum())
        # ... and agree with the plant's drawing positions (centre of mass at the origin)
        b = plant.body_positions(q)
        np.testing.assert_allclose(b["base"], r[0], atol=1e-14)
        np.testing.assert_allclose(b["link1_centroid"], r[1], atol=1e-14)
        mid = plant.flexible_link_points(q, np.array([params.l2 / 2]))[0]
        np.testing.assert_allclose(mid, r[2], atol=1e-14)


def test_rigid_block_at_straight_configuration_by_hand() -> None:
    """All links aligned (th = 0): the reduced masses are hand-checkable numbers."""
    p = PlantParams.paper()
    D = flexspace.Plant(p).mass_matrix(np.zeros(5))
    m0, m1, m2 = p.m0, p.m1, p.rho * p.l2
    M = m0 + m1 + m2
    # centroid abscissae on the common axis, origin at O0
    x = np.array([0.0, p.l0 + p.a1, p.l0 + p.l1 + p.l2 / 2])
    m = np.array([m0, m1, m2])
    xc = m @ x / M
    I_about_com = m @ (x - xc) ** 2 + p.J0 + p.J1 + m2 * p.l2**2 / 12
    assert D[0, 0] == pytest.approx(I_about_com, rel=1e-14)
    # joint 2 turns link 2 about O2 against the rest, which recoils (reduced mass m2 (m0+m1)/M)
    lever = p.l2 / 2
    assert D[2, 2] == pytest.approx(m2 * (m0 + m1) / M * lever**2 + m2 * p.l2**2 / 12, rel=1e-14)

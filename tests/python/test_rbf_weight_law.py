"""The RBF network (C++ RbfNetwork) and the sign and form of its adaptive law (paper Eq. 25).

With the uncertainty exactly representable, f = W*^T alpha(X), the tracking error obeys
x' = A x + B (W*^T alpha - W^T alpha) under the compensated law, and with W' = gamma alpha x^T P B
the function V = 1/2 x^T P x + 1/(2 gamma) |W - W*|_F^2 has V' = -1/2 x^T Q x <= 0.
The test integrates that system with RK4 using _core.RbfNetwork for alpha and W'.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from flexspace import _core

N_MODES = 2
N_FEATURES = 15 + 2 * N_MODES  # X = (th, th', th'', eta, eta', e_r, e_r')
KP, KV, GAMMA = np.ones(3), np.full(3, 3.0), 20.0
A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.diag(KP), -np.diag(KV)]])  # docs/conventions.md, E1
B = np.vstack([np.zeros((3, 3)), np.eye(3)])
Q = 50.0 * np.eye(6)
P = scipy.linalg.solve_continuous_lyapunov(A.T, -Q)  # A^T P + P A = -Q


def make_config(n_nodes=15, seed=1, bound="none", **extra):
    rng = np.random.default_rng(seed)
    cfg = _core.RbfConfig()
    cfg.n_nodes = n_nodes
    cfg.input_indices = [0, 1, 2, 3, 4, 5]  # th, th'
    cfg.input_offset = np.array([0.0, 1.0, -1.0, 0.0, 0.0, 0.0])
    cfg.input_scale = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
    cfg.centres = rng.uniform(-1.5, 1.5, (n_nodes, 6))
    cfg.widths = np.full(n_nodes, 2.0)
    cfg.gamma = GAMMA
    cfg.P = P
    cfg.bound = bound
    for k, v in extra.items():
        setattr(cfg, k, v)
    return cfg


def test_lyapunov_P():
    assert np.allclose(P @ A + A.T @ P, -Q)
    assert np.all(np.linalg.eigvalsh(P) > 0)


def test_forward_pass_and_law_formulas():
    cfg = make_config()
    net = _core.RbfNetwork(cfg, N_MODES)
    assert (net.n_nodes, net.n_inputs, net.n_features) == (15, 6, N_FEATURES)
    rng = np.random.default_rng(7)
    X = rng.normal(size=N_FEATURES)
    W = rng.normal(size=(15, 3))
    x = rng.normal(size=6)
    scaled = (X[cfg.input_indices] - cfg.input_offset) / cfg.input_scale
    alpha = np.exp(-np.sum((scaled - cfg.centres) ** 2, axis=1) / cfg.widths**2)
    np.testing.assert_allclose(net.activations(X), alpha, rtol=1e-14)
    np.testing.assert_allclose(net.output(W, X), W.T @ alpha, rtol=1e-13)
    # W' = gamma alpha x^T P B, and x^T P B = (P x)[3:6] for symmetric P
    expected = GAMMA * np.outer(alpha, x @ P @ B)
    np.testing.assert_allclose(net.weight_derivative(x, W, X), expected, rtol=1e-13)
    np.testing.assert_allclose(expected, GAMMA * np.outer(alpha, (P @ x)[3:]), rtol=1e-13)


def test_sigma_modification():
    cfg = make_config(bound="sigma", sigma=0.05)
    net = _core.RbfNetwork(cfg, N_MODES)
    rng = np.random.default_rng(2)
    X, W, x = rng.normal(size=N_FEATURES), rng.normal(size=(15, 3)), rng.normal(size=6)
    alpha = net.activations(X)
    np.testing.assert_allclose(
        net.weight_derivative(x, W, X), GAMMA * np.outer(alpha, (P @ x)[3:]) - GAMMA * 0.05 * W, rtol=1e-12
    )


def test_projection_removes_outward_component():
    cfg = make_config(bound="projection", max_weight_norm=1.0)
    net = _core.RbfNetwork(cfg, N_MODES)
    rng = np.random.default_rng(4)
    X, x = rng.normal(size=N_FEATURES), rng.normal(size=6)
    alpha = net.activations(X)
    raw = GAMMA * np.outer(alpha, (P @ x)[3:])
    # inside the ball: unchanged
    W_in = 0.5 * raw / np.linalg.norm(raw)
    np.testing.assert_allclose(net.weight_derivative(x, W_in, X), raw, rtol=1e-13)
    # on the boundary, pointing outwards: the component along W is removed
    W_out = 1.2 * raw / np.linalg.norm(raw) + 0.1 * rng.normal(size=raw.shape)
    assert np.linalg.norm(W_out) >= 1.0 and np.sum(W_out * raw) > 0
    dW = net.weight_derivative(x, W_out, X)
    assert abs(np.sum(dW * W_out)) < 1e-12 * np.linalg.norm(raw) * np.linalg.norm(W_out)
    np.testing.assert_allclose(dW, raw - np.sum(raw * W_out) / np.sum(W_out**2) * W_out, rtol=1e-12, atol=1e-14)
    # on the boundary, pointing inwards: unchanged
    np.testing.assert_allclose(net.weight_derivative(x, -W_out, X), raw, rtol=1e-13)


def simulate(law_sign=1.0, duration=12.0, dt=5e-3, seed=1):
    """RK4 on (x, W) with X = (th_d + e, th_d' + e', th_d'', eta(t), eta'(t))."""
    cfg = make_config(seed=seed)
    net = _core.RbfNetwork(cfg, N_MODES)
    W_star = np.random.default_rng(seed + 10).normal(0.0, 1.0, (cfg.n_nodes, 3))
    traj = _core.DesiredTrajectory.paper()

    def features(t, x):
        p, v, a = traj.evaluate(t)
        eta = [0.01 * np.sin(5 * t), 0.002 * np.cos(3 * t)]
        etad = [0.05 * np.cos(5 * t), -0.006 * np.sin(3 * t)]
        return np.concatenate([p + x[:3], v + x[3:], a, eta, etad, x[:3], x[3:]])  # ..., e_r, e_r'

    def rhs(t, x, W):
        X = features(t, x)
        alpha = net.activations(X)
        return A @ x + B @ ((W_star - W).T @ alpha), law_sign * net.weight_derivative(x, W, X)

    def lyapunov(x, W):
        return 0.5 * x @ P @ x + 0.5 / GAMMA * np.sum((W - W_star) ** 2)

    x, W = np.array([0.1, -0.2, 0.3, 0.0, 0.1, 0.0]), np.zeros((cfg.n_nodes, 3))
    steps = int(round(duration / dt))
    V, xn, dissipation = np.empty(steps + 1), np.empty(steps + 1), np.empty(steps + 1)
    V[0], xn[0], dissipation[0] = lyapunov(x, W), np.linalg.norm(x), 0.5 * x @ Q @ x
    for k in range(steps):
        t = k * dt
        k1 = rhs(t, x, W)
        k2 = rhs(t + dt / 2, x + dt / 2 * k1[0], W + dt / 2 * k1[1])
        k3 = rhs(t + dt / 2, x + dt / 2 * k2[0], W + dt / 2 * k2[1])
        k4 = rhs(t + dt, x + dt * k3[0], W + dt * k3[1])
        x = x + dt / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        W = W + dt / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        V[k + 1], xn[k + 1], dissipation[k + 1] = lyapunov(x, W), np.linalg.norm(x), 0.5 * x @ Q @ x
    return V, xn, dissipation, dt


def test_lyapunov_function_non_increasing_and_error_converges():
    V, xn, dissipation, dt = simulate()
    dV = np.diff(V)
    # V' = -1/2 x^T Q x exactly; RK4's local error is O(dt^5) and we allow it 1e-10 V(0) per
    # step. Measured: every step decreases V (max dV = -3e-8 V(0)).
    assert dV.max() <= 1e-10 * V[0]
    # energy balance V(T) - V(0) = -int 1/2 x^T Q x dt (trapezoid rule error O(dt^2));
    # measured |balance| = 3.5e-7 V(0)
    trapezoid = getattr(np, "trapezoid", None) or np.trapz  # noqa: NPY201 (numpy < 2 has only trapz)
    balance = V[-1] - V[0] + trapezoid(dissipation, dx=dt)
    assert abs(balance) < 1e-5 * V[0]
    # the tracking error goes to zero (Barbalat): measured |x(12 s)| / |x(0)| = 5.5e-3, and
    # V(12 s) = 0.22 V(0) (what remains is the weight error, which need not vanish)
    assert xn[-1] < 0.03 * xn[0]
    assert xn[int(len(xn) * 0.75) :].max() < 0.05 * xn[0]
    assert V[-1] < 0.5 * V[0]


def test_wrong_sign_law_increases_V():
    # The test can fail: with the sign flipped (the paper's Eq. 10 sign error propagated), V grows.
    V, _, _, _ = simulate(law_sign=-1.0, duration=2.0)
    assert np.diff(V).max() > 1e-6 * V[0]
    assert V[-1] > V[0]


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("n_nodes", 0, r"RbfConfig.n_nodes = 0"),
        ("input_indices", [0, N_FEATURES], rf"RbfConfig.input_indices\[1\] = {N_FEATURES} is out of range"),
        ("widths", np.full(15, -1.0), r"RbfConfig.widths\[0\] = -1 must be positive"),
        ("centres", np.zeros((2, 6)), r"RbfConfig.centres has 12 entries, expected n_nodes\*n_inputs = 90"),
        ("P", -P, r"RbfConfig.P is not positive definite"),
        ("gamma", -1.0, r"RbfConfig.gamma = -1"),
        ("input_scale", np.zeros(6), r"RbfConfig.input_scale\[0\] = 0 must be positive"),
        ("initial_weights", np.zeros((4, 3)), r"RbfConfig.initial_weights has 12 entries"),
    ],
)
def test_network_validation(field, value, message):
    cfg = make_config()
    setattr(cfg, field, value)
    with pytest.raises(ValueError, match=message):
        _core.RbfNetwork(cfg, N_MODES)


def test_array_arguments_checked():
    net = _core.RbfNetwork(make_config(), N_MODES)
    with pytest.raises(ValueError, match=rf"X must have shape \({N_FEATURES},\)"):
        net.activations(np.zeros(N_FEATURES - 1))
    with pytest.raises(ValueError, match=r"W must have shape \(15, 3\)"):
        net.output(np.zeros((14, 3)), np.zeros(N_FEATURES))
    with pytest.raises(ValueError, match=r"x\[2\] = nan is not finite"):
        net.weight_derivative(np.array([0, 0, np.nan, 0, 0, 0.0]), np.zeros((15, 3)), np.zeros(N_FEATURES))

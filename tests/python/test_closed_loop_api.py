"""Closed-loop simulator (C++ ClosedLoop) through the binding: records, failures, modes, limits,
determinism, and the Controller's flight-software entry points."""

from __future__ import annotations

import threading

import numpy as np
import pytest
import scipy.linalg
from flexspace import _core

Q0 = np.array([0.1, 1.5, -0.5, 0.0, 0.0])
QD0 = np.zeros(5)
KEYS_3 = ("tau", "th_d", "th_h", "e", "f_hat", "F")


def lyapunov_P(kp, kv, q=50.0):
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.diag(kp), -np.diag(kv)]])
    return scipy.linalg.solve_continuous_lyapunov(A.T, -q * np.eye(6))


def sim_config(**kw):
    s = _core.SimulationConfig()
    for k, v in kw.items():
        setattr(s, k, v)
    return s


def run(cfg=None, **sim):
    cfg = _core.ControllerConfig() if cfg is None else cfg
    return _core.ClosedLoop(_core.PlantParamsCpp(), cfg, sim_config(**sim)).run(Q0, QD0)


def rbf_hybrid_config(gamma=20.0):
    """A small RBF (one node per axis of th, wide) plus a hybrid trajectory with a fixed K_F."""
    cfg = _core.ControllerConfig()
    r = _core.RbfConfig()
    r.n_nodes = 5
    r.input_indices = [1, 2, 4, 5, 6, 7]
    r.centres = np.linspace(-1, 1, 5)[:, None] * np.ones((5, 6))
    r.widths = np.full(5, 3.0)
    r.gamma = gamma
    r.P = lyapunov_P(cfg.kp, cfg.kv)
    cfg.use_rbf = True
    cfg.rbf = r
    cfg.hybrid.enabled = True
    K = np.zeros((3, 10))
    K[:, 0], K[:, 5] = 0.3, 0.05  # eta_1, eta_1'
    K[np.arange(3), 2 + np.arange(3)] = 0.5  # e
    K[np.arange(3), 7 + np.arange(3)] = 0.2  # e'
    cfg.hybrid.K_F = K
    return cfg


def test_record_shapes_and_keys():
    rec = run()
    assert rec["status"] == "" and rec["steps_completed"] == 8000 and rec["t_stop"] == pytest.approx(8.0)
    n = 8001
    assert rec["t"].shape == (n,) and rec["weight_norm"].shape == (n,)
    assert rec["q"].shape == (n, 5) and rec["qd"].shape == (n, 5)
    for k in KEYS_3:
        assert rec[k].shape == (n, 3), k
        assert np.isfinite(rec[k]).all(), k
    np.testing.assert_allclose(rec["t"], 1e-3 * np.arange(n), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(rec["q"][0], Q0)
    # row 0 is the controller evaluated at t = 0 on the initial state
    ctl = _core.Controller(_core.ControllerConfig(), 2)
    np.testing.assert_array_equal(rec["tau"][0], ctl.evaluate(0.0, Q0, QD0, np.zeros(3))["tau"])
    # th_d and e are the desired trajectory at each row's time
    P, _, _ = _core.DesiredTrajectory.paper().sample(rec["t"])
    np.testing.assert_array_equal(rec["th_d"], P)
    np.testing.assert_array_equal(rec["e"], rec["q"][:, :3] - P)
    # hybrid off: th_h = th_d, F = 0; RBF off: f_hat = 0, |W| = 0
    np.testing.assert_array_equal(rec["th_h"], rec["th_d"])
    assert not rec["F"].any() and not rec["f_hat"].any() and not rec["weight_norm"].any()


def test_record_every_and_final_row():
    full = run(duration=1.0)
    sub = run(duration=1.0, record_every=30)  # 1000 steps: rows at 0, 30, ..., 990 and 1000
    idx = list(range(0, 1000, 30)) + [1000]
    assert sub["t"].shape == (len(idx),)
    np.testing.assert_array_equal(sub["q"], full["q"][idx])
    np.testing.assert_array_equal(sub["tau"], full["tau"][idx])


def test_torque_limit_stops_the_run_and_keeps_rows():
    rec = run(max_abs_torque=10.0)  # |tau0| exceeds 10 N m near t = 0.76 s
    assert "diverged" in rec["status"]
    k = rec["steps_completed"]
    assert 100 < k < 8000
    assert rec["t"].shape == (k + 1,) and rec["q"].shape == (k + 1, 5)
    assert rec["t_stop"] == pytest.approx(k * 1e-3)
    np.testing.assert_array_equal(rec["q"], run()["q"][: k + 1])  # identical up to the stop
    # a limit below the initial torque stops the run at once with row 0 only
    rec0 = run(max_abs_torque=1.0)
    assert "diverged" in rec0["status"] and rec0["steps_completed"] == 0 and rec0["t"].shape == (1,)


def test_absurd_gains_diverge_with_finite_rows():
    cfg = _core.ControllerConfig()
    cfg.kp = np.full(3, 1e8)
    cfg.kv = np.full(3, 1e4)  # far beyond RK4's stability at dt = 1 ms
    rec = run(cfg)
    assert rec["status"] != ""
    assert rec["steps_completed"] < 100
    assert rec["q"].shape[0] >= 1 and np.isfinite(rec["q"]).all()


def test_saturation_clips_the_applied_torque():
    sat = np.array([3.0, 1.0, 0.05])
    rec = run(duration=2.0, torque_saturation=sat)
    assert rec["status"] == ""
    assert np.all(np.abs(rec["tau"]) <= sat)
    for i in range(3):
        assert np.isclose(np.abs(rec["tau"][:, i]).max(), sat[i]), f"axis {i} never saturates"
    free = run(duration=2.0)
    assert np.abs(free["tau"]).max(axis=0)[0] > 3.0  # the limit did bind
    assert not np.array_equal(rec["q"], free["q"])


def test_sampled_1khz_agrees_with_continuous():
    # Paper scenario, computed torque on the 0.9-scaled nominal model. The difference is the
    # zero-order hold: first order in the control period (halving it halves the difference).
    # Measured (T = 1 ms): 5.8e-5, 4.1e-4, 8.2e-3 rad on th0, th1, th2 (joint 2's reduced
    # inertia is ~1.5e-3 kg m^2, so it is the most sensitive to the hold).
    ref = run(dt=5e-4, record_every=2)
    s1 = run(mode="sampled", dt=5e-4, control_period=1e-3, record_every=2)
    s2 = run(mode="sampled", dt=5e-4, control_period=5e-4, record_every=2)
    assert ref["status"] == s1["status"] == s2["status"] == ""
    d1 = np.abs(s1["e"] - ref["e"]).max(axis=0)
    d2 = np.abs(s2["e"] - ref["e"]).max(axis=0)
    assert np.all(d1 < np.array([2e-4, 2e-3, 3e-2])), d1
    assert np.all(d1 / d2 > 1.6) and np.all(d1 / d2 < 2.6), d1 / d2
    # at dt = control period = 1 ms as well
    s = run(mode="sampled", control_period=1e-3)
    c = run()
    assert np.all(np.abs(s["e"] - c["e"]).max(axis=0) < np.array([2e-4, 2e-3, 3e-2]))


def test_sampled_mode_holds_torque_between_samples():
    rec = run(mode="sampled", dt=1e-4, control_period=1e-3, duration=0.1)
    tau = rec["tau"]
    assert rec["t"].shape == (1001,)
    for k in range(0, 1000, 10):
        assert np.all(tau[k : k + 10] == tau[k])  # held over each 10-step control period
    assert not np.array_equal(tau[0], tau[10])
    rec_fd = run(mode="sampled", dt=1e-4, control_period=1e-3, duration=0.5, acceleration_source="finite_difference")
    assert rec_fd["status"] == ""


def test_runs_are_bit_identical():
    for cfg_factory, sim in (
        (_core.ControllerConfig, {}),
        (rbf_hybrid_config, {}),
        (rbf_hybrid_config, {"mode": "sampled", "dt": 5e-4, "control_period": 1e-3}),
    ):
        loop = _core.ClosedLoop(_core.PlantParamsCpp(), cfg_factory(), sim_config(duration=3.0, **sim))
        a = loop.run(Q0, QD0)
        b = loop.run(Q0, QD0)  # same object, reset by run
        c = _core.ClosedLoop(_core.PlantParamsCpp(), cfg_factory(), sim_config(duration=3.0, **sim)).run(Q0, QD0)
        assert a["wall_time_s"] > 0.0  # a measurement, not a result: the only key that may differ
        for k, v in a.items():
            if k == "wall_time_s":
                continue
            if isinstance(v, np.ndarray):
                assert np.array_equal(v, b[k]) and np.array_equal(v, c[k]), k
            else:
                assert v == b[k] == c[k], k


def test_gil_is_released_and_threads_agree():
    loops = [_core.ClosedLoop(_core.PlantParamsCpp(), rbf_hybrid_config(), sim_config(duration=2.0)) for _ in range(2)]
    out = [None, None]

    def work(i):
        out[i] = loops[i].run(Q0, QD0)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert np.array_equal(out[0]["q"], out[1]["q"])


def test_manual_stepping_matches_run():
    loop = _core.ClosedLoop(_core.PlantParamsCpp(), rbf_hybrid_config(), sim_config(duration=0.05))
    assert loop.total_steps == 50
    full = loop.run(Q0, QD0)
    loop.reset(Q0, QD0)
    assert loop.t == 0.0 and np.array_equal(loop.q, Q0)
    for _ in range(50):
        loop.step()
    assert loop.t == pytest.approx(0.05)
    np.testing.assert_array_equal(loop.q, full["q"][-1])
    np.testing.assert_array_equal(loop.qd, full["qd"][-1])
    rec = loop.record()
    np.testing.assert_array_equal(rec["tau"], full["tau"])


def test_step_raises_with_status_text():
    loop = _core.ClosedLoop(_core.PlantParamsCpp(), _core.ControllerConfig(), sim_config(max_abs_torque=10.0))
    loop.reset(Q0, QD0)
    with pytest.raises(RuntimeError, match="diverged"):
        for _ in range(8000):
            loop.step()
    assert "diverged" in loop.status
    with pytest.raises(RuntimeError, match="diverged"):  # stays failed until reset
        loop.step()
    loop.reset(Q0, QD0)
    assert loop.status == ""


def test_hybrid_with_zero_gain_is_computed_torque_and_F_is_minus_KF_z():
    cfg = _core.ControllerConfig()
    cfg.hybrid.enabled = True
    cfg.hybrid.K_F = np.zeros((3, 10))
    np.testing.assert_array_equal(run(cfg, duration=2.0)["q"], run(duration=2.0)["q"])

    cfg = rbf_hybrid_config()
    rec = run(cfg, duration=2.0)
    assert rec["status"] == ""
    _, V, _ = _core.DesiredTrajectory.paper().sample(rec["t"])
    z = np.hstack([rec["q"][:, 3:], rec["e"], rec["qd"][:, 3:], rec["qd"][:, :3] - V])
    np.testing.assert_allclose(rec["F"], -z @ cfg.hybrid.K_F.T, rtol=1e-12, atol=1e-14)
    assert np.abs(rec["th_h"] - rec["th_d"]).max() > 1e-4  # the hybrid trajectory moves
    assert rec["weight_norm"][-1] > 0


def test_adaptive_bias_lowers_tracking_error():
    # Sign check of the whole loop (docs/conventions.md, E3): one very wide node = an adaptive
    # constant compensation. On the paper scenario it must lower every joint's late error
    # relative to computed torque alone (measured: 0.027 -> 0.0008, 0.17 -> 0.015, 9.9 -> 0.47 rad).
    cfg = _core.ControllerConfig()
    r = _core.RbfConfig()
    r.n_nodes, r.input_indices, r.centres, r.widths = 1, [0], np.zeros((1, 1)), np.array([1e3])
    r.gamma, r.P = 200.0, lyapunov_P(cfg.kp, cfg.kv)
    cfg.use_rbf, cfg.rbf = True, r
    ct, ad = run(), run(cfg)
    late = slice(4000, None)
    assert np.all(np.abs(ad["e"][late]).max(axis=0) < 0.5 * np.abs(ct["e"][late]).max(axis=0))


def test_controller_step_semantics():
    cfg = rbf_hybrid_config()
    ctl = _core.Controller(cfg, 2)
    q = Q0 + np.array([0.0, 0.01, -0.02, 0.001, -0.0005])
    qd = np.array([0.01, -0.02, 0.03, 0.1, -0.2])
    est = np.array([0.1, -0.2, 0.3])
    dt = 1e-3
    ctl.eh = np.array([0.01, 0.0, -0.01])
    ctl.ehd = np.array([0.0, 0.02, 0.0])
    W0, eh0, ehd0 = ctl.weights, ctl.eh, ctl.ehd
    d = ctl.evaluate(0.3, q, qd, est)  # pure: the state does not move
    np.testing.assert_array_equal(ctl.weights, W0)
    tau = ctl.step(0.3, q, qd, est, dt)
    np.testing.assert_array_equal(tau, d["tau"])
    np.testing.assert_allclose(ctl.weights, W0 + dt * d["dW"], rtol=1e-15, atol=1e-300)  # explicit Euler
    np.testing.assert_allclose(ctl.ehd, ehd0 + dt * d["dehd"], rtol=1e-15)  # semi-implicit Euler
    np.testing.assert_allclose(ctl.eh, eh0 + dt * ctl.ehd, rtol=1e-15)
    np.testing.assert_array_equal(d["deh"], ehd0)
    # tau = D0 (th''_h - kv e_r' - kp e_r - f_hat) + C0 with the 0.9-scaled reduced model
    plant = _core.PlantCore(_core.PlantParamsCpp())
    D, C = plant.reduced_dynamics(q, qd)
    v = d["thdd_h"] - cfg.kv * d["erd"] - cfg.kp * d["er"] - d["f_hat"]
    np.testing.assert_allclose(d["tau"], 0.9 * (D @ v + C), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(d["th_h"], d["th_d"] + eh0, rtol=1e-15)
    np.testing.assert_allclose(d["er"], q[:3] - d["th_h"], rtol=1e-15)
    np.testing.assert_allclose(d["e"], q[:3] - d["th_d"], rtol=1e-15)
    # step_into writes the same torque in place
    ctl2 = _core.Controller(cfg, 2)
    ctl2.eh, ctl2.ehd = eh0, ehd0
    out = np.zeros(3)
    assert ctl2.step_into(out, 0.3, q, qd, est, dt) is None
    np.testing.assert_array_equal(out, tau)
    np.testing.assert_array_equal(ctl2.weights, ctl.weights)
    ctl.reset()
    assert not ctl.weights.any() and not ctl.eh.any() and not ctl.ehd.any()


def test_controller_rejects_bad_arrays():
    ctl = _core.Controller(_core.ControllerConfig(), 2)
    with pytest.raises(ValueError, match=r"q must have shape \(5,\)"):
        ctl.evaluate(0.0, np.zeros(4), QD0, np.zeros(3))
    with pytest.raises(ValueError, match=r"qd\[1\] = nan is not finite"):
        ctl.step(0.0, Q0, np.array([0, np.nan, 0, 0, 0.0]), np.zeros(3), 1e-3)
    with pytest.raises(ValueError, match=r"tau_out must be a writable"):
        ctl.step_into(np.zeros(3, dtype=np.float32), 0.0, Q0, QD0, np.zeros(3), 1e-3)
    with pytest.raises(ValueError, match=r"qdd_estimate\[0\] = inf"):
        ctl.step_into(np.zeros(3), 0.0, Q0, QD0, np.array([np.inf, 0, 0]), 1e-3)
    with pytest.raises(ValueError, match=r"dt = "):
        ctl.step(0.0, Q0, QD0, np.zeros(3), 0.0)
    with pytest.raises(ValueError, match=r"weights must have shape \(0, 3\)"):
        ctl.weights = np.zeros((2, 3))
    loop = _core.ClosedLoop(_core.PlantParamsCpp(), _core.ControllerConfig(), sim_config())
    with pytest.raises(ValueError, match=r"q0 must have shape \(5,\)"):
        loop.run(np.zeros(3), QD0)
    with pytest.raises(ValueError, match=r"qd0\[4\] = nan"):
        loop.reset(Q0, np.array([0, 0, 0, 0, np.nan]))


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_projection_bound_holds_along_the_run(mode):
    cfg = rbf_hybrid_config(gamma=200.0)
    free = run(cfg, duration=2.0, mode=mode)
    assert free["weight_norm"].max() > 1.0
    cfg.rbf.bound = "projection"
    cfg.rbf.max_weight_norm = 0.5
    rec = run(cfg, duration=2.0, mode=mode)
    assert rec["status"] == ""
    assert rec["weight_norm"].max() <= 0.5 * (1 + 1e-12)
    assert rec["weight_norm"].max() > 0.49  # the bound is reached
    cfg.rbf.bound = "sigma"
    cfg.rbf.sigma = 1.0
    sig = run(cfg, duration=2.0, mode=mode)
    assert sig["status"] == "" and sig["weight_norm"].max() < free["weight_norm"].max()

"""A controller of the user's own in the C++ sampled-data loop: run(scenario, controller=obj).

It gets the bench's sensors (quantised encoders, gyros, gauges, no modal coordinates on
bundled:flight_realistic) and drives (30 N m limit, 1e4 N m/s, one period of delay), once per
control period; a Python wrapper of the built-in controller reproduces the built-in run bit for
bit; a Python PD holds the arm; failures of the user's step stop the run with what was computed.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from flexspace import _core, load_scenario, run
from flexspace.own_controller import Controller, own_controller, trajectory
from flexspace.plant import Plant
from flexspace.specs import controller_spec, core_controller_config


@pytest.fixture(scope="module")
def bench():
    """bundled:flight_realistic, short."""
    return load_scenario("bundled:flight_realistic").replace("simulation", duration=0.3)


class PD:
    """tau = M (th_d'' + kd (th_d' - rate) + kp (th_d - angle)) within the drives' 30 N m, M the
    rigid block of the mass matrix at the start pose: only what the sensors give, never the modal
    coordinates (examples/pd_feedforward.hpp is the same law in C++)."""

    def __init__(self, scenario, wn=20.0):
        self.reference = trajectory(scenario)
        q0 = np.concatenate([scenario.initial.theta, np.zeros(scenario.plant.n_modes)])
        self.inertia = Plant(scenario.plant).mass_matrix(q0)[:3, :3]
        self.kp, self.kd = wn**2, 2.0 * wn
        self.calls, self.resets = [], 0

    def reset(self):
        self.calls, self.resets = [], self.resets + 1

    def step(self, t, m):
        self.calls.append((t, m))
        position, velocity, acceleration = self.reference.evaluate(t)
        tau = self.inertia @ (acceleration + self.kd * (velocity - m.rate) + self.kp * (position - m.angle))
        return np.clip(tau, -30.0, 30.0)


def test_a_python_pd_holds_the_arm_on_the_bench():
    scenario = load_scenario("bundled:flight_realistic").replace("simulation", duration=3.0)
    scenario = scenario.replace("status", t_settle=2.5, tracking_error=0.02)
    pd = PD(scenario)
    result = run(scenario, controller=pd)
    assert result.controller == "PD.step" and result.exception is None
    assert result.ok, result.status
    assert result.completed and result.t_stop == pytest.approx(3.0)
    assert pd.resets == 1 and len(pd.calls) == 3001  # t = 0, 1 ms, ..., 3 s
    np.testing.assert_allclose([t for t, _ in pd.calls], 1e-3 * np.arange(3001), rtol=0, atol=1e-12)
    late = result.metrics(t_settle=2.5)["tracking_error_after"]
    # the same law at a tenth of the bandwidth tracks far worse: the check above can fail
    slow = run(scenario, controller=PD(scenario, wn=2.0))
    assert np.max(slow.metrics(t_settle=2.5)["tracking_error_after"]) > 5.0 * np.max(late)
    assert slow.status.startswith("tracking_lost")


def test_the_measurement_is_what_the_bench_sensors_give(bench):
    pd = PD(bench)
    run(bench, controller=pd)
    _, m = pd.calls[5]
    assert isinstance(m, _core.Measurement)
    assert m.t == pytest.approx(5e-3)
    assert m.curvature.shape == (3,)  # three strain gauges
    assert m.eta.shape == (0,) and m.eta_rate.shape == (0,)  # modal = "none"
    assert not m.has_tip_acceleration
    quanta = m.angle / 6e-6  # 20-bit encoders
    np.testing.assert_allclose(quanta, np.round(quanta), atol=1e-6)
    # the measurements are copies: the one of t = 5 ms is not overwritten by later samples
    assert pd.calls[5][1].t != pd.calls[6][1].t
    oracle = PD(bench.replace("sensors", modal="oracle"))
    run(bench.replace("sensors", modal="oracle"), controller=oracle)
    assert oracle.calls[5][1].eta.shape == (bench.plant.n_modes,)


def test_a_wrapped_builtin_controller_reproduces_the_builtin_run_bit_for_bit(bench):
    # The computed-torque law on the bench, once as the built-in scheme and once as a Python
    # controller that steps a second copy of it on the measurement it is given.
    scenario = bench.with_scheme("computed_torque")
    builtin = run(scenario)
    spec = controller_spec(scenario)

    class Wrapped:
        period = scenario.simulation.control_period

        def reset(self):
            self.law = _core.Controller(core_controller_config(spec), scenario.n_model)

        def step(self, t, m):
            return self.law.step_measurement(m, self.period)

    own = run(scenario, controller=Wrapped())
    assert own.status == builtin.status and own.numerics_status == builtin.numerics_status == ""
    assert own.saturated_fraction == builtin.saturated_fraction
    for key in ("t", "q", "qd", "tau", "tau_command", "th_d", "e"):
        np.testing.assert_array_equal(own[key], builtin[key], err_msg=key)
    assert own.metrics()["peak_torque"].tolist() == builtin.metrics()["peak_torque"].tolist()


def test_the_drives_clip_and_delay_the_request_and_the_record_shows_it(bench):
    # 50 N m asked of joint 1: the drive gives at most 30 N m, from one period after the sample,
    # rising at 1e4 N m/s (2.5 N m per plant step of 0.25 ms).
    result = run(bench.replace("simulation", duration=0.02), controller=lambda t, m: [0.0, 50.0, -2.0])
    t, tau, command = result["t"], result["tau"], result["tau_command"]
    assert result.status.startswith("unverified")  # 20 ms verify no tracking: not ok
    assert np.all(command[:, 1] == 50.0)
    assert np.max(tau[:, 1]) == 30.0
    np.testing.assert_array_equal(tau[t < 1e-3 - 1e-12], 0.0)
    rising = tau[(t > 1e-3) & (t < 1.6e-3), 1]
    np.testing.assert_allclose(np.diff(rising), 2.5, rtol=1e-12)
    np.testing.assert_allclose(tau[t >= 4e-3, 2], -2.0, rtol=0, atol=1e-12)
    assert result.saturated_fraction > 0.7
    assert "saturated" in result.status


@pytest.mark.parametrize(
    ("returned", "message"),
    [
        (np.zeros(2), "returned an array of shape (2,) at t = 0.01 s: it must return 3 torques"),
        (np.zeros((3, 1)), "returned an array of shape (3, 1) at t = 0.01 s"),
        (None, "returned None at t = 0.01 s"),
        ("abc", "returned a str at t = 0.01 s"),
        (np.array([0.0, math.nan, 0.0]), "returned a non-finite torque array(["),
        ([math.inf, 0.0, 0.0], "returned a non-finite torque [inf, 0.0, 0.0] at t = 0.01 s"),
    ],
)
def test_a_bad_torque_stops_the_run_naming_the_controller_with_the_rows_kept(bench, returned, message):
    def law(t, m):
        return returned if t >= 0.0095 else np.zeros(3)

    result = run(bench, controller=law)
    assert result.status.startswith("controller_error: ")
    assert f"controller_error: law {message}" in result.status
    assert not result.ok and not result.completed
    assert result.t_stop == pytest.approx(0.01)
    assert result["t"][-1] == pytest.approx(0.01) and len(result["t"]) == 41  # 0.25 ms rows up to it
    assert np.all(np.isfinite(result["q"])) and np.all(np.isfinite(result["tau"]))
    assert result.exception is None


def test_an_exception_stops_the_run_and_is_kept(bench):
    class Boom:
        def step(self, t, m):
            if t >= 0.05 - 1e-9:
                raise ZeroDivisionError("the user's bug")
            return np.zeros(3)

    result = run(bench, controller=Boom())
    assert result.status == "controller_error: Boom.step raised ZeroDivisionError: the user's bug at t = 0.05 s"
    assert isinstance(result.exception, ZeroDivisionError) and result.exception.__traceback__ is not None
    assert result.t_stop == pytest.approx(0.05) and result["t"][-1] == pytest.approx(0.05)
    assert repr(result).startswith("<Result 'flight_realistic'/Boom.step: controller_error")


def test_keyboard_interrupt_in_the_step_ends_the_run_as_interrupted(bench):
    def law(t, m):
        if t > 0.02:
            raise KeyboardInterrupt
        return np.zeros(3)

    result = run(bench, controller=law)
    assert result.status == "interrupted"
    assert result.t_stop == pytest.approx(0.021)


def test_period_attribute_runs_a_continuous_scenario_sampled_and_reset_is_called():
    scenario = load_scenario("bundled:paper").replace("simulation", duration=0.05)

    class Hold:
        period = 2e-3
        resets = 0

        def reset(self):
            self.resets += 1
            self.times = []

        def step(self, t, m):
            self.times.append(t)
            return np.zeros(3)

    law = Hold()
    result = run(scenario, controller=law)
    assert result.scenario.simulation.mode == "sampled"
    assert result.scenario.simulation.control_period == 2e-3
    assert law.resets == 1 and len(law.times) == 26
    assert isinstance(law, Controller)
    with pytest.raises(ValueError, match=r"mode = 'continuous': give the controller a `period` attribute"):
        run(scenario, controller=lambda t, m: np.zeros(3))


def test_controller_arguments_are_checked(bench):
    with pytest.raises(TypeError, match="expected an object with a step"):
        run(bench, controller=42)
    with pytest.raises(ValueError, match="not both"):
        run(bench, scheme="hybrid", controller=lambda t, m: np.zeros(3))

    class BadPeriod:
        period = -1.0

        def step(self, t, m):
            return np.zeros(3)

    with pytest.raises(ValueError, match=r"BadPeriod.step: period = -1.0 s must be positive"):
        run(bench, controller=BadPeriod())
    assert own_controller(lambda t, m: 0).reset is None

    class ResetRaises:
        def reset(self):
            raise RuntimeError("not ready")

        def step(self, t, m):
            return np.zeros(3)

    with pytest.raises(RuntimeError, match="not ready"):  # before any step: raised as it is
        run(bench, controller=ResetRaises())


def test_a_run_of_an_own_controller_saves_and_names_it(bench, tmp_path):
    from flexspace import load_result

    result = run(bench.replace("simulation", duration=0.01), controller=lambda t, m: np.zeros(3))
    signals, meta = load_result(result.save(tmp_path / "own"))
    assert meta["controller"].endswith("<lambda>") and meta["scheme"] == ""
    np.testing.assert_array_equal(signals["q"], result["q"])


def test_the_docs_example_runs_as_written(capsys):
    import re
    from pathlib import Path

    page = Path(__file__).resolve().parents[2] / "docs" / "controllers.md"
    blocks = [b for b in re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S) if "controller=" in b]
    assert len(blocks) == 1
    exec(compile(blocks[0], str(page), "exec"), {})
    status, *_ = capsys.readouterr().out.split()
    assert status == "tracking_lost:"  # a status as a built-in scheme gets: a PD misses 1e-3 rad

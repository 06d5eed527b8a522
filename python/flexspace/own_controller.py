"""A controller of your own in the C++ sampled-data loop: ``run(scenario, controller=obj)``.

``obj`` is either an object with ``step(t, measurement) -> tau`` or a plain callable
``obj(t, measurement) -> tau``. The C++ loop calls it once per control period (at t = 0, T, 2T,
...; the loop runs with the GIL released and takes it for that call only) with

- ``t`` [s], the sample instant, and
- ``measurement``, a :class:`flexspace._core.Measurement` (a copy, yours to keep) of what the
  scenario's sensors give at t: ``angle`` (3,) [rad] the base attitude and joint encoders,
  ``rate`` (3,) [rad/s], ``curvature`` (gauges,) [1/m] of the strain gauges, ``tip_acceleration``
  [m/s^2] when ``has_tip_acceleration``, and ``eta``, ``eta_rate`` (modes,) [m, m/s] only when the
  modal coordinates are handed over (ideal sensors, or ``[sensors].modal = "oracle"``; empty
  otherwise). Frames and units: docs/conventions.md.

and must return the torques (tau0, tau1, tau2) [N m] for [t, t + T): anything NumPy turns into 3
finite floats. The torque then goes through the scenario's actuators ([actuators]: limit, rate
limit, lag, delay) and [simulation].torque_saturation exactly as a built-in scheme's does, and the
run is judged by the same statuses and metrics. The scenario's trajectory th_d, which the
record's e and the statuses measure against, is ``trajectory(scenario).evaluate(t)`` ->
(position, velocity, acceleration). Optional attributes:

- ``reset()``: called once before the run's first step (so one object can serve several runs);
- ``period`` [s]: the control period the controller is written for; the run uses it as
  [simulation].control_period, in sampled mode (so a continuous-mode scenario such as
  bundled:paper runs too). Without it the scenario must be in sampled mode already.

An exception raised by ``step``, or a return value that is not 3 finite numbers, stops the run:
the result keeps every row computed up to then, its status is ``controller_error: ...`` naming
the controller, the time and the cause, and ``Result.exception`` holds what was raised.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable, Protocol, runtime_checkable

from . import _core
from .config import Scenario


@runtime_checkable
class Controller(Protocol):
    """What ``run(scenario, controller=...)`` accepts besides a plain callable."""

    def step(self, t: float, measurement: Any) -> Any:  # -> (3,) torques [N m]
        ...


@dataclasses.dataclass(frozen=True)
class OwnController:
    """A user controller taken apart: what the C++ loop calls, and its name for messages."""

    step: Callable[[float, Any], Any]
    reset: Callable[[], Any] | None
    name: str  # "PD.step", "my_law"
    period: float | None


def own_controller(obj: Any) -> OwnController:
    """The parts of `obj` (see the module's docstring), or TypeError / ValueError saying what is wrong."""
    step = getattr(obj, "step", None)
    if callable(step):
        name = f"{type(obj).__name__}.step"
    elif callable(obj):
        step = obj
        name = getattr(obj, "__name__", None) or type(obj).__name__
    else:
        raise TypeError(
            f"controller = {obj!r}: expected an object with a step(t, measurement) method, or a callable "
            "(t, measurement) -> tau"
        )
    reset = getattr(obj, "reset", None)
    if reset is not None and not callable(reset):
        raise TypeError(f"controller {name}: its reset attribute ({reset!r}) is not callable")
    period = getattr(obj, "period", None)
    if period is not None:
        try:
            period = float(period)
        except (TypeError, ValueError):
            raise TypeError(f"controller {name}: period = {period!r} is not a number of seconds") from None
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"controller {name}: period = {period!r} s must be positive and finite")
    return OwnController(step=step, reset=reset, name=name, period=period)


def scenario_for(scenario: Scenario, own: OwnController) -> Scenario:
    """`scenario` as the user's controller runs it: sampled mode at its period (when it has one)."""
    if own.period is not None:
        return scenario.replace("simulation", mode="sampled", control_period=own.period)
    if scenario.simulation.mode != "sampled":
        raise ValueError(
            f"controller {own.name}: it runs once per control period in the sampled-data loop, but scenario "
            f"{scenario.name!r} has [simulation].mode = {scenario.simulation.mode!r}: give the controller a "
            "`period` attribute [s], or run scenario.replace('simulation', mode='sampled', control_period=...)"
        )
    return scenario


def trajectory(scenario: Scenario) -> _core.DesiredTrajectory:
    """The scenario's desired trajectory th_d: ``.evaluate(t)`` -> (position, velocity,
    acceleration) (3,) each, ``.sample(t_array)`` for many times."""
    from .specs import core_trajectory

    return core_trajectory(scenario.trajectory)

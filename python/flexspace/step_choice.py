"""The plant step for ``[simulation] dt = "auto"``: chosen from the plant's modes for the integrator.

The rule (docs/model.md, section 9, "Choosing the step"): the step is ``T / k`` with ``T`` the
control period (sampled mode) or 1 ms (continuous mode; the paper's step) and ``k`` the smallest
integer meeting the integrator's condition on the free-joint natural frequencies at the initial
configuration (``Plant.natural_frequencies(q0, "free")``, the highest of the modal analyses):

* ``rk4`` and ``semi_implicit_euler`` (explicit): ``omega_max dt <= 0.5``, a margin of 5.6x under
  RK4's stability limit 2.785 (4x under symplectic Euler's 2), so that the stiffest mode is
  integrated, not merely kept bounded.
* ``generalized_alpha`` (implicit, stable for any step): ``omega_1 dt <= 0.11`` for the lowest
  free mode, the one that carries the deflection: the trapezoidal rule's relative frequency
  error ``(omega dt)^2 / 12`` is then below 1e-3. The stiffer modes are left unresolved; they
  carry little energy (the accuracy measured with them unresolved is in docs/model.md). In
  sampled mode also ``omega_max dt <= 1.5``: a sampled-data controller sees the stiffest mode in
  the joint rates at its samples, and a step that turns it by a phase far from its true one
  (2 atan(omega dt / 2) per step) feeds a wrong rate back (docs/model.md, "Sampled-data control
  at n = 6": the n = 6 flight scenario is within 1.2e-4 rad of a resolved run at T = 1 ms, 3.2e-5
  at T / 3 = this rule; T / 2 makes its closed loop burst).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .config import Scenario
from .plant import Plant

CONTINUOUS_PERIOD = 1e-3  # [s] the reference period of continuous mode
EXPLICIT_OMEGA_DT = 0.5
IMPLICIT_OMEGA_DT = 0.11
IMPLICIT_SAMPLED_OMEGA_MAX_DT = 1.5


@dataclasses.dataclass(frozen=True)
class StepBound:
    """One condition of the rule on the plant step: ``omega dt <= bound`` for free mode ``mode``."""

    which: str  # "omega_1" or "omega_max"
    mode: int  # 1-based index of the free mode among the n_modes
    omega: float  # [rad/s]
    bound: float  # the largest omega dt the rule accepts

    def value(self, dt: float) -> float:
        return self.omega * dt

    def met(self, dt: float) -> bool:
        return self.omega * dt <= self.bound * (1 + 1e-12)


def step_bounds(scenario: Scenario) -> list[StepBound]:
    """The integrator's conditions on the plant step for this scenario's plant and mode (free-joint
    natural frequencies at the initial configuration)."""
    from .specs import initial_state  # specs imports the config layer; avoid an import cycle

    sim = scenario.simulation
    omega = np.asarray(Plant(scenario.plant).natural_frequencies(initial_state(scenario)[0], "free"))
    lowest, highest = int(np.argmin(omega)), int(np.argmax(omega))
    if sim.integrator == "generalized_alpha":
        bounds = [StepBound("omega_1", lowest + 1, float(omega[lowest]), IMPLICIT_OMEGA_DT)]
        if sim.mode == "sampled":
            bounds.append(StepBound("omega_max", highest + 1, float(omega[highest]), IMPLICIT_SAMPLED_OMEGA_MAX_DT))
        return bounds
    return [StepBound("omega_max", highest + 1, float(omega[highest]), EXPLICIT_OMEGA_DT)]


def choose_step(scenario: Scenario) -> tuple[float, str]:
    """(dt [s], the rule as text) for the scenario's plant, integrator and mode."""
    sim = scenario.simulation
    period = sim.control_period if sim.mode == "sampled" else CONTINUOUS_PERIOD
    bounds = step_bounds(scenario)
    k = max(max(1, math.ceil(b.omega * period / b.bound - 1e-12)) for b in bounds)
    dt = period / k
    conditions = " and ".join(f"{b.which} dt <= {b.bound:g}" for b in bounds)
    values = ", ".join(f"{b.which} = {b.omega:.6g} rad/s" for b in bounds)
    return dt, f"auto: {conditions} ({values}, free joints), dt = {period:g} s / {k}"


def bound_report(scenario: Scenario, bounds: list[StepBound] | None = None) -> str:
    """The step's accuracy bound as one line, e.g. ``omega_max dt = 0.478 (bound 0.5, free mode 2 of 2
    at 478 rad/s)``, for a scenario whose dt is a number."""
    dt = scenario.simulation.dt
    n = scenario.plant.n_modes
    return "; ".join(
        f"{b.which} dt = {b.value(dt):.3g} (bound {b.bound:g}, free mode {b.mode} of {n} at {b.omega:.4g} rad/s)"
        + ("" if b.met(dt) else ": BROKEN")
        for b in bounds or step_bounds(scenario)
    )


def step_warning(scenario: Scenario, bounds: list[StepBound] | None = None) -> str:
    """A warning for a numeric dt that breaks the integrator's accuracy bound ("" when it does not)."""
    sim = scenario.simulation
    broken = [b for b in bounds or step_bounds(scenario) if not b.met(sim.dt)]
    if not broken:
        return ""
    largest = min(b.bound / b.omega for b in broken)
    what = "; ".join(
        f"free mode {b.mode} of {scenario.plant.n_modes} ({b.omega:.4g} rad/s) gives {b.which} dt = "
        f"{b.value(sim.dt):.3g}, above the {sim.integrator} accuracy bound {b.bound:g}"
        for b in broken
    )
    return (
        f"[simulation].dt = {sim.dt:g} s is too long for this plant: {what}; the results are not those of the "
        f'model. Set dt = "auto" (the step is then chosen for the plant) or dt <= {largest:.3g} s'
    )


class StepBoundWarning(UserWarning):
    """An explicit plant step breaks the integrator's accuracy bound for the plant's modes."""


def resolve_step(scenario: Scenario) -> tuple[Scenario, str]:
    """The scenario with a numeric dt (chosen if it was "auto") and how dt was set."""
    sim = scenario.simulation
    if sim.dt != "auto":
        return scenario, "fixed"
    dt, rule = choose_step(scenario)
    period = sim.control_period if sim.mode == "sampled" else dt
    return dataclasses.replace(scenario, simulation=dataclasses.replace(sim, dt=dt, control_period=period)), rule


__all__ = [
    "StepBound",
    "StepBoundWarning",
    "bound_report",
    "choose_step",
    "resolve_step",
    "step_bounds",
    "step_warning",
]

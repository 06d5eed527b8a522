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


def choose_step(scenario: Scenario) -> tuple[float, str]:
    """(dt [s], the rule as text) for the scenario's plant, integrator and mode."""
    from .specs import initial_state  # specs imports the config layer; avoid an import cycle

    sim = scenario.simulation
    period = sim.control_period if sim.mode == "sampled" else CONTINUOUS_PERIOD
    omega = np.asarray(Plant(scenario.plant).natural_frequencies(initial_state(scenario)[0], "free"))
    if sim.integrator == "generalized_alpha":
        bounds = [("omega_1", float(omega.min()), IMPLICIT_OMEGA_DT)]
        if sim.mode == "sampled":
            bounds.append(("omega_max", float(omega.max()), IMPLICIT_SAMPLED_OMEGA_MAX_DT))
    else:
        bounds = [("omega_max", float(omega.max()), EXPLICIT_OMEGA_DT)]
    k = max(max(1, math.ceil(w * period / bound - 1e-12)) for _, w, bound in bounds)
    dt = period / k
    conditions = " and ".join(f"{which} dt <= {bound:g}" for which, _, bound in bounds)
    values = ", ".join(f"{which} = {w:.6g} rad/s" for which, w, _ in bounds)
    return dt, f"auto: {conditions} ({values}, free joints), dt = {period:g} s / {k}"


def resolve_step(scenario: Scenario) -> tuple[Scenario, str]:
    """The scenario with a numeric dt (chosen if it was "auto") and how dt was set."""
    sim = scenario.simulation
    if sim.dt != "auto":
        return scenario, "fixed"
    dt, rule = choose_step(scenario)
    period = sim.control_period if sim.mode == "sampled" else dt
    return dataclasses.replace(scenario, simulation=dataclasses.replace(sim, dt=dt, control_period=period)), rule


__all__ = ["choose_step", "resolve_step"]

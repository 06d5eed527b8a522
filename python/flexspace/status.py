"""What a run's status means: whether the control did what it was for, not only the numerics.

A run is ``ok`` only when the integration reached its duration AND the controller held the
trajectory: late tracking error, peak torque and tip deflection within the scenario's
``[status]`` limits. Otherwise the status names the first failure and the measured value:

- ``interrupted``: stopped by the user (Ctrl-C); what was computed is kept.
- ``non_finite: ...`` / ``diverged: ...``: the numerics or a divergence guard stopped the run.
- ``controller_error: ...``: a controller of the user's own (``run(scenario, controller=obj)``)
  raised, or returned something other than 3 finite torques; the message names it.
- ``torque_absurd: ...``: a torque beyond the limit (no actuator of this arm gives it). With an
  actuator torque limit set ([actuators].torque_limit), the applied torque cannot pass it, so the
  controller's *command* is judged instead: beyond ABSURD_OVER_LIMIT times the drive's limit (or
  [status].torque, whichever is lower) it is absurd.
- ``deflection_absurd: ...``: a tip deflection no real link survives.
- ``tracking_lost: ...``: max |e| after t_settle above the limit on some joint.
- ``unverified: ...``: the run completed within its limits but holds no sample at or after
  t_settle (a duration shorter than t_settle, or t_settle beyond it), so tracking was never
  measured: nothing verified is not ``ok``.

Notes in parentheses follow the status: ``ok (saturated 3.2 %)`` when a torque limit or rate
limit was active more than SATURATION_NOTE of the run's time, ``(modal oracle)`` when a run with
a sensor model was still handed the plant's modal coordinates (an idealised study).
The report, ``flexspace run``'s exit message and the sweeps' success column all use this.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

OK = "ok"
ABSURD_OVER_LIMIT = 10.0  # a command this many times the actuator's limit is absurd
SATURATION_NOTE = 0.01  # fraction of the run's time at a limit from which the status says so
FAILURE_KINDS = (
    "interrupted",
    "non_finite",
    "diverged",
    "controller_error",
    "torque_absurd",
    "deflection_absurd",
    "tracking_lost",
    "unverified",
)


@dataclasses.dataclass(frozen=True)
class ControlLimits:
    tracking_error: float = 0.05  # [rad] max |e| for t >= t_settle, any joint
    torque: float = 1e3  # [N m] peak |tau|, any axis
    tip_deflection: float = 0.5  # [m] peak |u(l2)|: half the paper's link, where the beam model means nothing
    t_settle: float = math.nan  # [s] where the tracking window starts (for the unverified message)
    actuator_torque_limit: tuple[float, ...] = (math.inf, math.inf, math.inf)  # [N m] per axis

    @classmethod
    def from_scenario(cls, scenario) -> ControlLimits:
        s = scenario.status
        return cls(
            tracking_error=s.tracking_error,
            torque=s.torque,
            tip_deflection=s.tip_deflection,
            t_settle=s.t_settle,
            actuator_torque_limit=tuple(scenario.actuators.torque_limit),
        )


def _max(value: Any) -> float:
    a = np.asarray(value if value is not None else [math.nan], dtype=float)
    return float(np.nanmax(np.abs(a))) if a.size and not np.all(np.isnan(a)) else math.nan


def control_status(
    numerics_status: str, metrics: Mapping[str, Any], limits: ControlLimits, modal_oracle: bool = False
) -> str:
    """``ok`` or the first failure, with its notes. `numerics_status` is the closed loop's own (""
    when it reached its duration); `metrics` needs tracking_error_after, peak_torque and
    tip_deflection_max, and with an actuator limit peak_torque_command; saturated_fraction (if
    present) gives the saturation note; `modal_oracle` adds "(modal oracle)"."""
    status = _status(numerics_status, metrics, limits)
    if status == "interrupted":
        return status
    notes = []
    saturated = metrics.get("saturated_fraction", math.nan)
    if saturated is not None and saturated > SATURATION_NOTE:
        notes.append(f"saturated {100.0 * saturated:.1f} %")
    if modal_oracle:
        notes.append("modal oracle")
    return f"{status} ({', '.join(notes)})" if notes else status


def _status(numerics_status: str, metrics: Mapping[str, Any], limits: ControlLimits) -> str:
    if numerics_status:
        text = numerics_status.strip()
        if text.startswith("interrupted"):
            return "interrupted"
        if text.startswith("tracking lost"):  # the C++ controller's own monitor (kTrackingLost)
            return f"tracking_lost: {text}"
        if text.startswith("controller error"):  # a controller of the user's own failed
            return f"controller_error: {text.removeprefix('controller error').lstrip(': ')}"
        kind = "non_finite" if ("finite" in text or "nan" in text.lower()) else "diverged"
        return f"{kind}: {text}"
    drive = np.asarray(limits.actuator_torque_limit, dtype=float)
    if np.isfinite(drive).any():
        command = np.abs(np.asarray(metrics.get("peak_torque_command", [math.nan] * 3), dtype=float))
        bound = np.minimum(limits.torque, ABSURD_OVER_LIMIT * drive)
        over = np.flatnonzero(command > bound)
        if over.size:
            i = int(over[0])
            return (
                f"torque_absurd: peak commanded |tau_{i}| = {command[i]:.4g} N m > {bound[i]:g} N m "
                f"({ABSURD_OVER_LIMIT:g} x the actuator's {drive[i]:g} N m)"
                if bound[i] < limits.torque
                else f"torque_absurd: peak commanded |tau_{i}| = {command[i]:.4g} N m > {limits.torque:g} N m"
            )
    torque = _max(metrics.get("peak_torque"))
    if torque > limits.torque:
        return f"torque_absurd: peak |tau| = {torque:.4g} N m > {limits.torque:g} N m"
    tip = _max(metrics.get("tip_deflection_max"))
    if tip > limits.tip_deflection:
        return f"deflection_absurd: peak tip deflection = {tip:.4g} m > {limits.tip_deflection:g} m"
    e = np.asarray(metrics.get("tracking_error_after", [math.nan]), dtype=float)
    if e.size == 0 or np.any(np.isnan(e)):
        end = _max(metrics.get("t_end"))
        return (
            "unverified: no sample at or after t_settle"
            + (f" = {limits.t_settle:g} s" if math.isfinite(limits.t_settle) else "")
            + (f" (the run ends at t = {end:g} s)" if math.isfinite(end) else "")
            + ": tracking was never measured"
        )
    worst = int(np.nanargmax(np.abs(e)))
    if abs(e[worst]) > limits.tracking_error:
        return (
            f"tracking_lost: max |e| after settling = {abs(e[worst]):.4g} rad on joint {worst} "
            f"> {limits.tracking_error:g} rad"
        )
    return OK


def is_ok(status: str) -> bool:
    """The run did what it was for (its notes, e.g. "ok (saturated 3.2 %)", do not change that)."""
    return status == OK or status.startswith(OK + " (")

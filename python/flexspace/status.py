"""What a run's status means: whether the control did what it was for, not only the numerics.

A run is ``ok`` only when the integration reached its duration AND the controller held the
trajectory: late tracking error, peak torque and tip deflection within the scenario's
``[status]`` limits. Otherwise the status names the first failure and the measured value:

- ``interrupted``: stopped by the user (Ctrl-C); what was computed is kept.
- ``non_finite: ...`` / ``diverged: ...``: the numerics or a divergence guard stopped the run.
- ``torque_absurd: ...``: a commanded torque beyond the limit (no actuator of this arm gives it).
- ``deflection_absurd: ...``: a tip deflection no real link survives.
- ``tracking_lost: ...``: max |e| after t_settle above the limit on some joint.

A run that ends before t_settle has no tracking figure and is judged on the other criteria only.
The report, ``flexspace run``'s exit message and the sweeps' success column all use this.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

OK = "ok"
FAILURE_KINDS = ("interrupted", "non_finite", "diverged", "torque_absurd", "deflection_absurd", "tracking_lost")


@dataclasses.dataclass(frozen=True)
class ControlLimits:
    tracking_error: float = 0.05  # [rad] max |e| for t >= t_settle, any joint
    torque: float = 1e3  # [N m] peak |tau|, any axis
    tip_deflection: float = 0.5  # [m] peak |u(l2)|: half the paper's link, where the beam model means nothing

    @classmethod
    def from_scenario(cls, scenario) -> ControlLimits:
        s = scenario.status
        return cls(tracking_error=s.tracking_error, torque=s.torque, tip_deflection=s.tip_deflection)


def _max(value: Any) -> float:
    a = np.asarray(value if value is not None else [math.nan], dtype=float)
    return float(np.nanmax(np.abs(a))) if a.size and not np.all(np.isnan(a)) else math.nan


def control_status(numerics_status: str, metrics: Mapping[str, Any], limits: ControlLimits) -> str:
    """``ok`` or the first failure. `numerics_status` is the closed loop's own ("" when it reached
    its duration); `metrics` needs tracking_error_after, peak_torque and tip_deflection_max."""
    if numerics_status:
        text = numerics_status.strip()
        if text.startswith("interrupted"):
            return "interrupted"
        if text.startswith("tracking lost"):  # the C++ controller's own monitor (kTrackingLost)
            return f"tracking_lost: {text}"
        kind = "non_finite" if ("finite" in text or "nan" in text.lower()) else "diverged"
        return f"{kind}: {text}"
    torque = _max(metrics.get("peak_torque"))
    if torque > limits.torque:
        return f"torque_absurd: peak |tau| = {torque:.4g} N m > {limits.torque:g} N m"
    tip = _max(metrics.get("tip_deflection_max"))
    if tip > limits.tip_deflection:
        return f"deflection_absurd: peak tip deflection = {tip:.4g} m > {limits.tip_deflection:g} m"
    e = np.asarray(metrics.get("tracking_error_after", [math.nan]), dtype=float)
    if e.size == 0 or np.all(np.isnan(e)):
        return OK  # a run shorter than t_settle: judged on numerics, torque and deflection only
    worst = int(np.nanargmax(np.abs(e)))
    if abs(e[worst]) > limits.tracking_error:
        return (
            f"tracking_lost: max |e| after settling = {abs(e[worst]):.4g} rad on joint {worst} "
            f"> {limits.tracking_error:g} rad"
        )
    return OK


def is_ok(status: str) -> bool:
    return status == OK

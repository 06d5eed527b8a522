"""The reproduction report: our numbers beside the paper's, every open choice stated."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .config import Scenario

# The paper's Section 4 figures (JESTR 14(1) 2021): tracking errors "at approximately 4 s later"
# and Table 1's modal amplitudes late in the run.
PAPER_TRACKING_ERROR = (5e-4, 7.5e-3, 2e-3)  # rad: th0, th1, th2 under hybrid + RBF
PAPER_TABLE1 = {"rbf": (0.1, 0.001), "hybrid": (0.002, 0.00005)}  # m: eta1, eta2

SCHEME_TITLES = {
    "computed_torque": "computed torque alone (Eq. 8)",
    "rbf": "RBF compensation (Eq. 17, 25)",
    "hybrid": "hybrid trajectory + RBF (Eq. 29, 25)",
    "hybrid_without_rbf": "hybrid trajectory, RBF off (ablation)",
}


def _fmt(x: float) -> str:
    return f"{x:.3g}" if x == x else "n/a"


def cell(text: str) -> str:
    """Text for a markdown table cell: a status such as "max |e| = ..." must not split the row."""
    return str(text).replace("|", "\\|")


def _vec(v) -> str:
    return ", ".join(_fmt(float(x)) for x in v)


# What each scheme's law reads of the scenario (docs/controllers.md, docs/flight.md): a report lists
# only the choices its scheme uses.
_USES = {
    "computed_torque": {"pd"},
    "rbf": {"pd", "rbf"},
    "hybrid": {"pd", "rbf", "lqr"},
    "hybrid_without_rbf": {"pd", "lqr"},
    "rbf_normalized": {"pd_from_rate", "rbf"},
    "observer_lqr": {"flight"},
    "hybrid_observer_lqr": {"flight", "lqr"},
}
_PAPER_USES = {"pd", "rbf", "lqr"}  # the four schemes of the paper together


def choices_table(s: Scenario, scheme: str | None = None, design: Mapping[str, Any] | None = None) -> str:
    """The choices a run of ``scheme`` used (every paper scheme's when None). ``design``: the run's
    Result.design, for what the flight design chose (bandwidth, observer gain, spectral radii)."""
    from .step_choice import bound_report, resolve_step

    uses = _PAPER_USES if scheme is None else _USES.get(scheme, _PAPER_USES)
    s, dt_rule = resolve_step(s)
    r, lq, sim = s.rbf, s.lqr, s.simulation
    step = f"{sim.integrator}, dt = {sim.dt:g} s, {sim.mode} mode" + (
        f", control period {sim.control_period:g} s" if sim.mode == "sampled" else ""
    )
    rows: list[tuple[str, str, str]] = [
        ("", "integrator, step", step + ("" if dt_rule == "fixed" else f" ({dt_rule})")),
        ("", "step accuracy bound", bound_report(s)),
        (
            "rbf",
            "RBF input th''",
            "plant's rigid acceleration at the first stage of the previous step"
            if sim.acceleration_source == "previous"
            else "finite difference of measured th' over the control period",
        ),
        ("rbf", "RBF inputs", ", ".join(r.inputs)),
        ("rbf", "RBF input scaling", ", ".join(f"{g}/{r.scale.get(g, 1.0):g}" for g in r.inputs)),
        (
            "rbf",
            "RBF nodes, centres, width",
            f"{r.nodes}, {r.centres} over {list(r.centre_range)}, sigma = {r.width:g}",
        ),
        ("rbf", "adaptation gain gamma, Q", f"{r.gamma:g}, {r.Q}"),
        ("rbf", "weight bound", r.bound),
        ("lqr", "command generator a, b", f"{list(lq.a)}, {list(lq.b)}"),
        ("lqr", "LQR weights q, r", f"{lq.q}, {lq.r}"),
        (
            "lqr",
            "LQR design point",
            f"{lq.design_point} (at rest, C_ff = 0), flexible blocks from the {lq.flexible_blocks} parameters",
        ),
        ("", "modes, shapes", f"n = {s.plant.n_modes}, {s.plant.shapes} (unnormalised, int phi^2 = l2)"),
        ("pd", "gains kp, kv", f"{list(s.controller.kp)}, {list(s.controller.kv)}"),
        ("pd_from_rate", "gains kp, kv", "from the rate: wn = 2 pi / (10 T), kp = wn^2, kv = 2 wn (critically damped)"),
        (
            "",
            "nominal model",
            f"D0 = {s.nominal.mass_scale:g} D_req, C0 = {s.nominal.bias_scale:g} C_req"
            + (f", parameters {dict(s.nominal.params)}" if s.nominal.params else ""),
        ),
    ]
    if "flight" in uses:
        rows += [("flight", a, b) for a, b in _flight_choices(s, (design or {}).get("flight"))]
    rows += [("", a, b) for a, b in bench_rows(s)]
    out = ["| choice | value |", "|---|---|"]
    out += [f"| {cell(a)} | {cell(b)} |" for tag, a, b in rows if not tag or tag in uses]
    return "\n".join(out)


def bench_rows(s: Scenario) -> list[tuple[str, str]]:
    """What the controller sees and drives, for a sampled run or a model smaller than the plant."""
    if s.simulation.mode != "sampled" and s.n_model == s.plant.n_modes:
        return []
    se, a = s.sensors, s.actuators
    rows = [("plant modes, controller's model modes", f"{s.plant.n_modes}, {s.n_model}")]
    if s.simulation.mode != "sampled":
        return rows + [("modal coordinates", "the plant's first modes, read directly (continuous mode)")]
    gauges = ", ".join(f"{x:g}" for x in se.strain_gauges)
    rows += [
        (
            "modal coordinates",
            "modal oracle: the plant's eta, eta' handed to the controller (an idealised study)"
            if se.modal == "oracle"
            else "not measured (the controller gets none)",
        ),
        ("encoders: quantum, noise std [rad]", f"{list(se.encoder_quantum)}, {list(se.angle_noise_std)}"),
        (
            "rates",
            f"gyro, noise std {list(se.rate_noise_std)} rad/s"
            if se.rate_source == "gyro"
            else "backward difference of the encoder angles over the control period",
        ),
        (
            "strain gauges [m], noise std [1/m]",
            f"{gauges}, {se.strain_noise_std:g}" if se.strain_gauges else "none",
        ),
        (
            "tip accelerometer, noise std [m/s^2]",
            f"yes, {se.tip_acceleration_noise_std:g}" if se.tip_accelerometer else "none",
        ),
        (
            "drives: torque limit [N m], rate limit [N m/s], bandwidth [rad/s], delay [s]",
            f"{list(a.torque_limit)}, {list(a.torque_rate_limit)}, {list(a.bandwidth)}, {list(a.delay)}",
        ),
    ]
    return rows


def _flight_choices(s: Scenario, chosen: Mapping[str, Any] | None) -> list[tuple[str, str]]:
    """The flight structure's choices: as configured, and what the design picked when known."""
    f = s.flight
    c = chosen or {}

    def picked(key: str, configured: Any, fmt: str = ".4g") -> str:
        return f"{c[key]:{fmt}}" + (" (auto)" if configured == "auto" else "") if key in c else str(configured)

    rows = [
        ("control period T", f"{s.simulation.control_period:g} s"),
        ("bandwidth [rad/s]", picked("bandwidth_rad_s", f.bandwidth)),
        ("observer gain L", picked("observer_gain", f.observer_gain, "g")),
        (
            "LQR weights (error, rate, modal, modal rate)",
            f"{f.error_factor:g}, {f.rate_factor:g}, {picked('modal_weight', f.modal, 'g')}, {f.modal_rate:g}",
        ),
        ("observer prediction, design model", f"{f.prediction}, {f.design_model}"),
    ]
    if "schedule_theta1" in c:
        rows.append(("gain schedule", f"{len(c['schedule_theta1'])} x {len(c['schedule_theta2'])} nodes"))
    if "design_radius_max" in c:
        rows.append(
            (
                "spectral radius of the design model's A - B K (max over the schedule nodes)",
                f"{c['design_radius_max']:.6g}",
            )
        )
    if "check_max_radius" in c:
        rows.append(
            (
                "spectral radius of the sampled closed loop (stability check along the run, nominal plant)",
                f"{c['check_max_radius']:.6g}",
            )
        )
    return rows


def scheme_table(metrics: Mapping[str, Mapping[str, Any]], statuses: Mapping[str, str]) -> str:
    n = max((len(m["deflection_late"]) for m in metrics.values()), default=2)
    modes = "eta1, eta2" if n == 2 else f"eta1..{n}"
    out = [
        f"| scheme | max abs e after 4 s (th0, th1, th2) [rad] | max abs eta after 7 s ({modes}) [m] | vibration after 7 s [m] | vibration t <= 1 s [m] | peak abs tau [N m] | status |",
        "|---|---|---|---|---|---|---|",
    ]
    for scheme, m in metrics.items():  # every mode: with n = 3..6 the higher ones matter too
        out.append(
            f"| {SCHEME_TITLES.get(scheme, scheme)} | {_vec(m['tracking_error_after'])} | {_vec(m['deflection_late'])} | "
            f"{_vec(m['vibration_late'])} | {_vec(m['vibration_early'])} | {_vec(m['peak_torque'])} | {cell(statuses.get(scheme) or 'ok')} |"
        )
    return "\n".join(out)


def paper_comparison(metrics: Mapping[str, Mapping[str, Any]]) -> str:
    out = ["| figure | paper | ours |", "|---|---|---|"]
    if "hybrid" in metrics:
        ours = metrics["hybrid"]["tracking_error_after"]
        for j, name in enumerate(("th0", "th1", "th2")):
            out.append(
                f"| tracking error {name} after 4 s (hybrid + RBF) [rad] | {PAPER_TRACKING_ERROR[j]:g} | {_fmt(ours[j])} |"
            )
    for scheme in ("rbf", "hybrid"):
        if scheme in metrics:
            d, v = metrics[scheme]["deflection_late"], metrics[scheme]["vibration_late"]
            for i in range(2):
                out.append(
                    f"| Table 1, eta{i + 1}, {SCHEME_TITLES[scheme]} [m] | {PAPER_TABLE1[scheme][i]:g} | "
                    f"{_fmt(d[i])} (envelope), {_fmt(v[i])} (vibration) |"
                )
    return "\n".join(out)


def write_report(path: Path, sections: list[tuple[str, str]]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = "\n\n".join(f"## {title}\n\n{body}" if title else body for title, body in sections)
    path.write_text(text.rstrip() + "\n")
    return path

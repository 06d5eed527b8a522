"""The flight table of `flexspace paper`: every structure at the rates flight software runs it.

Each structure (the paper's four schemes and the two flight structures) x control period
(continuous, 1, 2, 4, 10 ms) x number of modes (2, 4, 6), sampled-data with the torque held over
each period and the plant step chosen for the integrator (``dt = "auto"``). The paper's schemes
run exactly as paper.toml designs them (they are continuous-time laws; "continuous" is the paper's
own setting); the flight structures are designed for each period and n by ``flexspace design``'s
procedure and refused when no candidate passes the sampled-data stability check.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .config import FLIGHT_SCHEMES, PAPER_SCHEMES
from .flight import FlightDesignError
from .outputs import save_figure
from .overrides import load_with_overrides
from .report import cell
from .simulation import Result, run

PERIODS = (None, 1e-3, 2e-3, 4e-3, 10e-3)  # None: continuous (the paper's own setting)
N2_ONLY = ("hybrid_observer_lqr", "rbf_normalized")  # variants compared at n = 2 only
MODES = (2, 4, 6)


def _fmt(v: Any) -> str:
    a = np.atleast_1d(np.asarray(v, dtype=float))
    return "(" + ", ".join("nan" if math.isnan(x) else f"{x:.2g}" for x in a) + ")"


def flight_grid(modes=MODES, periods=PERIODS) -> list[tuple[int, str, float | None]]:
    """The table's (n, structure, period) rows, in the table's order."""
    return [
        (n, scheme, period)
        for n in modes
        for scheme in PAPER_SCHEMES + FLIGHT_SCHEMES
        for period in periods
        if not (scheme in FLIGHT_SCHEMES and period is None) and not (scheme in N2_ONLY and n != 2)
    ]


def keeps_signals(n: int, period: float | None) -> bool:
    """The rows whose signals the tracking figure draws (the others keep their metrics only)."""
    return n == 2 and period == 1e-3


def row_label(n: int, scheme: str, period: float | None) -> str:
    return f"flight table n={n} {scheme} {'continuous' if period is None else f'{period * 1e3:g} ms'}"


def flight_row(paper_path, flight_path, n: int, scheme: str, period: float | None) -> dict[str, Any]:
    """One row: metrics and status, or the design's refusal (signals kept for the figure's rows)."""
    sets = [f"plant.n_modes={n}", f'controller.scheme="{scheme}"', 'simulation.dt="auto"']
    if period is not None:
        sets += ['simulation.mode="sampled"', f"simulation.control_period={period!r}"]
    base = flight_path if scheme in FLIGHT_SCHEMES else paper_path
    row: dict[str, Any] = {"n": n, "scheme": scheme, "period": period}
    try:
        scenario, _ = load_with_overrides(base, sets)
        res = run(scenario)
        row |= {"metrics": res.metrics(), "status": res.status, "dt": res.scenario.simulation.dt}
        if keeps_signals(n, period):
            row["result"] = res
    except FlightDesignError as exc:
        row |= {"status": "design refused: " + str(exc).split(";")[0], "metrics": None}
    return row


def flight_runs(paper_path, flight_path, step: Callable[[str], None] = lambda s: None) -> list[dict[str, Any]]:
    """One row per (n, structure, period), one after the other (flexspace.paper runs them in
    parallel through :func:`flight_row`)."""
    rows = []
    for n, scheme, period in flight_grid():
        rows.append(flight_row(paper_path, flight_path, n, scheme, period))
        step(row_label(n, scheme, period))
    return rows


def flight_table(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| n | structure | period | plant dt [s] | max abs e after 4 s (th0, th1, th2) [rad] | vibration after 7 s, "
        "eta1..n [m] | peak abs tau [N m] | peak tip deflection [m] | status |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        period = "continuous" if r["period"] is None else f"{r['period'] * 1e3:g} ms"
        m = r["metrics"]
        if m is None:
            lines.append(f"| {r['n']} | {r['scheme']} | {period} | - | - | - | - | - | {cell(r['status'])} |")
            continue
        lines.append(
            f"| {r['n']} | {r['scheme']} | {period} | {r['dt']:.3g} | {_fmt(m['tracking_error_after'])} | "
            f"{_fmt(m['vibration_late'])} | {_fmt(m['peak_torque'])} | {m['tip_deflection_max']:.2g} | {cell(r['status'])} |"
        )
    return "\n".join(lines)


def hybrid_on_top(rows: list[dict[str, Any]]) -> str:
    """Whether the hybrid trajectory, on top of the flight design, lowers the vibration (n = 2)."""
    out = []
    for period in PERIODS[1:]:
        pick = {
            r["scheme"]: r["metrics"]
            for r in rows
            if r["n"] == 2
            and r["period"] == period
            and r["scheme"] in ("observer_lqr", "hybrid_observer_lqr")
            and r["metrics"] is not None
        }
        if len(pick) < 2:
            continue
        a, b = pick["observer_lqr"], pick["hybrid_observer_lqr"]
        late = b["vibration_late"][0] / a["vibration_late"][0] - 1.0
        early = b["vibration_early"][0] / a["vibration_early"][0] - 1.0
        e_ratio = float(np.max(b["tracking_error_after"]) / np.max(a["tracking_error_after"]))
        out.append(
            f"- T = {period * 1e3:g} ms: eta1 vibration after 7 s {a['vibration_late'][0]:.3g} m without, "
            f"{b['vibration_late'][0]:.3g} m with the hybrid trajectory ({late:+.0%}); for t <= 1 s "
            f"{a['vibration_early'][0]:.3g} m vs {b['vibration_early'][0]:.3g} m ({early:+.0%}); late tracking "
            f"error x{e_ratio:.3g} (the hybrid reference deliberately departs from th_d)."
        )
    return "\n".join(out) if out else "- no period where both flight structures were designed"


def tracking_figure(rows: list[dict[str, Any]], path: Path) -> Path:
    """|e| of every structure at T = 1 ms, n = 2 (log scale), with the 1e-4 rad flight target and
    the status limit (the late error a run must stay within to be ``ok``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .plotting import legend_outside

    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, sharey=True)
    styles = ["-", "--", "-.", ":", "-", "--"]
    limit = None
    for k, r in enumerate(x for x in rows if x["n"] == 2 and x["period"] == 1e-3 and x["metrics"] is not None):
        res: Result = r["result"]
        limit = res.scenario.status
        t, e = res["t"], np.abs(res["e"])
        stride = max(1, t.size // 4000)
        for j, ax in enumerate(axes):
            ax.semilogy(
                t[::stride], np.maximum(e[::stride, j], 1e-12), styles[k % len(styles)], lw=1.0, label=r["scheme"]
            )
    for j, ax in enumerate(axes):
        ax.axhline(1e-4, color="k", lw=0.8, ls=":", label="flight target 1e-4 rad (docs/flight.md)" if j == 0 else None)
        if limit is not None:
            ax.hlines(
                limit.tracking_error,
                limit.t_settle,
                float(res["t"][-1]),
                color="tab:red",
                lw=0.8,
                ls="--",
                label=f"status limit {limit.tracking_error:g} rad for t >= {limit.t_settle:g} s" if j == 0 else None,
            )
        ax.set_ylabel(f"|e{j}| [rad]")
        ax.set_ylim(1e-8, 30)
        ax.grid(True, which="major", alpha=0.3)
    legend_outside(axes[0], fontsize=7)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle("Tracking error at a 1 ms control period (n = 2, torque held over each period)")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return path


INTRO = (
    "Sampled-data runs: the controller once per period, its torque held, the plant integrated by RK4 at the step "
    '`dt = "auto"` chooses. Status as in every table: `ok` only when the run completed and held the trajectory '
    "(late error, torque and tip deflection within the scenario's `[status]` limits: 0.05 rad for paper.toml, "
    "1e-3 rad for flight.toml). The flight structures are designed for each period and n and checked by the "
    "sampled-data stability check; a design no candidate of which passes is refused, not run."
)


def flight_sections(
    paper_path, flight_path, out: Path, step: Callable[[str], None], rows: list[dict[str, Any]] | None = None
) -> list[tuple[str, str]]:
    """The flight table's sections, from ``rows`` (:func:`flight_row` of each :func:`flight_grid`
    entry) or running them here."""
    rows = flight_runs(paper_path, flight_path, step) if rows is None else rows
    fig = tracking_figure(rows, out / "flight_tracking_1ms.png")
    return [
        ("Flight-rate control: every structure x period x n", INTRO + "\n\n" + flight_table(rows)),
        ("Does the hybrid trajectory on top of the flight design lower the vibration? (n = 2)", hybrid_on_top(rows)),
        ("Tracking at 1 ms", f"![flight tracking]({fig.name})"),
    ]


def expected_runs() -> int:
    return len(flight_grid())

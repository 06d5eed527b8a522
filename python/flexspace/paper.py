"""The paper-reproduction job behind ``flexspace paper``.

:func:`reproduce` runs the two bundled scenarios (``paper``: our recommended choices,
``paper_as_printed``: the paper as printed) under the four schemes, draws the figures and returns
the report's tables by name. ``flexspace paper`` writes them into ``report.md`` and, one file per
table, into ``tables.json``, from which :mod:`flexspace.docblocks` fills the generated blocks of
``docs/reproduction.md``.

To add a table: compute it in :func:`reproduce` (or in a function it calls), add it to
``tables`` under a new name and to ``sections`` under a title; then put
``<!-- begin generated: NAME -->`` / ``<!-- end generated -->`` where the docs should show it
and run ``flexspace fill-docs docs/reproduction.md --from RESULTS``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from . import plotting, report
from .config import Scenario, load_scenario
from .simulation import Result, run
from .step_choice import resolve_step

PAPER_SCHEMES = ("computed_torque", "rbf", "hybrid", "hybrid_without_rbf")
SAMPLED_RATES = (10000.0, 1000.0, 100.0)  # Hz
MODE_COUNTS = (2, 4, 6)
QUICK_RUNS = 2 * len(PAPER_SCHEMES)
SAMPLED_SCHEMES = ("computed_torque", "hybrid")
# The RBF fed the tracking errors instead of the states: the schemes with an RBF run again.
ERROR_INPUT_SCHEMES = ("rbf", "hybrid")
# e_r / 0.5 rad, e_r' / 5 rad/s: order one at the start, where the errors are largest (the arm
# starts 0.55 rad off the trajectory on joints 1 and 2). Ten times smaller scales put every input
# far out of the Gaussians' reach (alpha ~ 0) during the transient: the network never learns and
# the run is computed torque's.
ERROR_INPUT_SCALE = {"error": 0.5, "error_rate": 5.0}
STUDY_RUNS = 1 + 2 * len(SAMPLED_RATES) + len(MODE_COUNTS) - 1 + len(ERROR_INPUT_SCHEMES)


def full_runs(flight: bool = True) -> int:
    """Closed-loop runs of a full reproduction (the flight table's included when ``flight``)."""
    from . import flight_report

    return QUICK_RUNS + STUDY_RUNS + (flight_report.expected_runs() if flight else 0)


log = logging.getLogger(__name__)


@dataclasses.dataclass
class Reproduction:
    """What :func:`reproduce` computed: the runs, the report's tables by name and its figures."""

    ours: dict[str, Result]
    as_printed: dict[str, Result]
    tables: dict[str, str]
    sections: list[tuple[str, str]]
    figures: dict[str, Path]


def run_and_save(scenario: Scenario, scheme: str, out: Path) -> Result:
    """Run one scheme, save ``out/SCHEME.npz`` (and .csv), warn when it stopped early. The run's
    warnings (a step that breaks the accuracy bound, ...) go to the log, where the command-line
    tool's messages go."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = run(scenario, scheme)
    for w in caught:
        log.warning("%s: %s", scheme, w.message)
    result.save(out / f"{scheme}.npz")
    if not result.completed:
        log.warning("%s stopped at t = %.4g s: %s", scheme, result.t_stop, result.status)
    elif not result.ok:
        log.warning("%s: %s", scheme, result.status)
    return result


def relative_change(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)))


def _task(task: tuple) -> Any:
    """One independent job of the reproduction (run in a worker process by flexspace.parallel)."""
    kind, *args = task
    if kind == "save":  # (scenario, scheme, folder): a run whose files the report links
        return run_and_save(*args)
    if kind == "run":  # (scenario, scheme)
        return run(*args)
    if kind == "figures":  # (results by scheme, folder, title)
        results, where, title = args
        return plotting.report_figures(results, where, title, paper=True)
    from . import flight_report

    return flight_report.flight_row(*args)  # "flight": (paper path, flight path, n, scheme, period)


def reproduce(
    out: Path,
    scenario: Scenario | None = None,
    as_printed: Scenario | None = None,
    quick: bool = False,
    step: Callable[[str], None] = lambda what: None,
    flight: tuple[str, str] | None = ("bundled:paper", "bundled:flight"),
    workers: int = 1,
    flight_grid: list[tuple[int, str, float | None]] | None = None,
) -> Reproduction:
    """Run the reproduction into ``out``; ``step(what)`` is called after each closed-loop run
    (:data:`QUICK_RUNS` or :func:`full_runs` calls). ``flight``: the (paper, flight) scenario
    references of the flight table (full runs only), or None to leave it out; ``flight_grid``
    its rows (default: every structure x period x n, flexspace.flight_report.flight_grid).
    ``workers``: processes for the runs and designs (0: one per core); the tables do not depend
    on it. The report ends with the wall time of each part."""
    from . import flight_report, parallel

    started = time.perf_counter()
    out = Path(out)
    # A step of "auto" is fixed once here, so that the step-size check can halve it.
    paper = resolve_step(scenario or load_scenario("bundled:paper"))[0]
    printed = as_printed or load_scenario("bundled:paper_as_printed")
    sim = paper.simulation

    # Every run and design, independent of each other: (part, key, progress label, task). The
    # flight rows go first: they are the longest, so the pool ends on short jobs.
    jobs: list[tuple[str, Any, str, tuple]] = []
    grid = flight_report.flight_grid() if flight_grid is None else flight_grid
    if not quick and flight is not None:
        jobs += [("flight table", g, flight_report.row_label(*g), ("flight", *flight, *g)) for g in grid]
    for which, sc, where in (("ours", paper, out), ("as printed", printed, out / "as_printed")):
        jobs += [("Section 4 runs", (which, k), f"{sc.name}: {k}", ("save", sc, k, where)) for k in PAPER_SCHEMES]
    if not quick:
        half = paper.replace("simulation", dt=sim.dt / 2, control_period=sim.control_period / 2)
        jobs.append(("step-size check", "step halving", "step halving", ("run", half, "hybrid")))
        for scheme in SAMPLED_SCHEMES:
            for rate in SAMPLED_RATES:
                task = ("run", sampled_scenario(paper, rate), scheme)
                jobs.append(("sampled-data", (scheme, rate), f"{scheme} sampled {rate:g} Hz", task))
        for n in MODE_COUNTS:
            if n != paper.plant.n_modes:  # the step re-chosen for the stiffer modes by the rule of dt = "auto"
                task = ("run", paper.with_modes(n).replace("simulation", dt="auto"), "hybrid")
                jobs.append(("more modes", n, f"n = {n} modes", task))
        errors = error_inputs_scenario(paper)
        jobs += [("error inputs", k, f"{k} with error inputs", ("run", errors, k)) for k in ERROR_INPUT_SCHEMES]

    part_seconds: dict[str, float] = {}
    part_wall: dict[str, float] = {}

    def done(i: int, result: Any, seconds: float) -> None:
        part, _, label, _ = jobs[i]
        part_seconds[part] = part_seconds.get(part, 0.0) + seconds
        part_wall[part] = time.perf_counter() - started  # when its last job finished
        if isinstance(result, Result) and result.status.startswith("interrupted"):
            raise KeyboardInterrupt  # saved; the caller puts the results folder in place as it is
        step(label)

    results = parallel.run_ordered(_task, [task for *_, task in jobs], workers, done)
    by_key = {(part, key): r for (part, key, *_), r in zip(jobs, results)}
    ours = {k: by_key["Section 4 runs", ("ours", k)] for k in PAPER_SCHEMES}
    printed_runs = {k: by_key["Section 4 runs", ("as printed", k)] for k in PAPER_SCHEMES}
    m_ours = {k: r.metrics() for k, r in ours.items()}
    m_printed = {k: r.metrics() for k, r in printed_runs.items()}
    tables = {
        "comparison_ours": report.paper_comparison(m_ours),
        "schemes_ours": report.scheme_table(m_ours, {k: r.status for k, r in ours.items()}),
        "comparison_as_printed": report.paper_comparison(m_printed),
        "schemes_as_printed": report.scheme_table(m_printed, {k: r.status for k, r in printed_runs.items()}),
        "choices_ours": report.choices_table(paper),
        "choices_as_printed": report.choices_table(printed),
    }
    sections: list[tuple[str, str]] = [
        (
            "",
            "# Reproduction of the paper's Section 4\n\n"
            "Generated by `flexspace paper`. Two scenarios: `paper.toml` (the paper's Section 4 with our recommended "
            "choices for what it leaves open) and `paper_as_printed.toml` (the paper exactly as printed, the open choices "
            "fixed by flexspace's defaults, docs/conventions.md O1-O9). Metrics (docs/conventions.md, C6): tracking "
            "error = max |th - th_d| for t >= 4 s; envelope = max |eta| for t >= 7 s; vibration = max |eta - its 0.1 s "
            "moving average| for t >= 7 s.",
        ),
        ("Recommended choices (paper.toml): our numbers beside the paper's", tables["comparison_ours"]),
        ("Recommended choices: every scheme", tables["schemes_ours"]),
        ("As printed (paper_as_printed.toml): our numbers beside the paper's", tables["comparison_as_printed"]),
        ("As printed: every scheme", tables["schemes_as_printed"]),
        ("Choices of paper.toml", tables["choices_ours"]),
        ("Choices of paper_as_printed.toml", tables["choices_as_printed"]),
    ]
    if not quick:
        tables["step_halving"] = step_halving_table(ours["hybrid"], by_key["step-size check", "step halving"])
        sections.append((f"Step-size check (hybrid + RBF, dt = {sim.dt:g} s vs dt/2)", tables["step_halving"]))
        sampled = {(k, rate): by_key["sampled-data", (k, rate)] for k in SAMPLED_SCHEMES for rate in SAMPLED_RATES}
        tables["sampled"] = sampled_table(paper, ours, sampled)
        sections.append(("Sampled-data control (torque held between samples, plant sub-stepped)", tables["sampled"]))
        modes = {n: by_key.get(("more modes", n), ours["hybrid"]) for n in MODE_COUNTS}
        tables["modes"] = modes_table(modes)
        sections.append(("More modes (hybrid + RBF; the LQR redesigned for each n)", tables["modes"]))
        error_runs = {k: by_key["error inputs", k] for k in ERROR_INPUT_SCHEMES}
        tables["error_inputs"] = error_inputs_table(m_ours, {k: r.status for k, r in ours.items()}, error_runs)
        sections.append(("Error inputs: the RBF fed (e_r, e_r') instead of the states", tables["error_inputs"]))
        if flight is not None:
            rows = [by_key["flight table", g] for g in grid]
            flight_sections = flight_report.flight_sections(*flight, out, step, rows=rows)
            tables["flight"], tables["flight_hybrid_on_top"] = (body for _, body in flight_sections[:2])
            sections += flight_sections

    t_figures = time.perf_counter()
    figure_jobs = [
        ("figures", ours, out, "recommended choices"),
        ("figures", printed_runs, out / "as_printed", "as printed"),
    ]
    figures, figures_printed = parallel.run_ordered(_task, figure_jobs, workers)
    for title, figs in (("Figures (recommended choices)", figures), ("Figures (as printed)", figures_printed)):
        sections.append((title, "\n".join(f"![{k}]({p.relative_to(out)})" for k, p in figs.items())))
    part_seconds["figures"] = time.perf_counter() - t_figures
    part_wall["figures"] = time.perf_counter() - started
    total = time.perf_counter() - started
    sections.append(("Wall time of each part", timing_text(part_seconds, part_wall, total, workers)))
    return Reproduction(
        ours, printed_runs, tables, sections, {**figures, **{f"as_printed/{k}": p for k, p in figures_printed.items()}}
    )


def timing_text(part_seconds: dict[str, float], part_wall: dict[str, float], total: float, workers: int) -> str:
    """The report's last section: where the time went. It is not one of the tables (tables.json),
    so that two reproductions compare equal whatever the machine, the workers and the cache."""
    from . import design_cache, parallel

    n = parallel.worker_count(workers)
    rows = [
        "| part | time in its jobs [s] | finished after [s] |",
        "|---|---:|---:|",
        *(f"| {part} | {part_seconds[part]:.1f} | {part_wall[part]:.1f} |" for part in part_seconds),
        f"| **whole reproduction** | | **{total:.1f}** |",
    ]
    cache = design_cache.statistics()
    where = "off" if not design_cache.enabled() else f"on ({cache['hits']} designs reused, {cache['misses']} made)"
    return "\n".join(rows) + (
        f"\n\n{n} worker process{'es' if n > 1 else ''}; design cache {where}. A part's time in its jobs is the sum "
        "of its jobs' wall times in their workers; it finished when its last job did, counted from the start."
    )


def step_halving_table(base_run: Result, half_run: Result) -> str:
    base, half = base_run.metrics(), half_run.metrics()
    rows = ["| figure | dt | dt/2 | relative change |", "|---|---|---|---|"]
    worst = 0.0
    for k in ("tracking_error_after", "deflection_late", "vibration_late", "peak_torque"):
        c = relative_change(base[k], half[k])
        worst = max(worst, c)
        rows.append(f"| {k} | {report._vec(base[k])} | {report._vec(half[k])} | {c:.2e} |")
    rows.append(f"\nLargest relative change: {worst:.2e} (target: below 1e-2).")
    return "\n".join(rows)


def sampled_scenario(paper: Scenario, rate: float) -> Scenario:
    """``paper`` run sampled-data at ``rate`` Hz (the plant step no longer than the period)."""
    dt = min(paper.simulation.dt, 1.0 / rate)
    return paper.replace("simulation", mode="sampled", dt=dt, control_period=1.0 / rate)


def sampled_table(paper: Scenario, ours: dict[str, Result], runs: dict[tuple[str, float], Result]) -> str:
    """``runs[(scheme, rate)]``: the run of :func:`sampled_scenario` for each scheme and rate."""
    n = paper.plant.n_modes
    rows = [
        f"| scheme | mode | rate | max abs e after 4 s [rad] | envelope after 7 s, eta1..{n} [m] | vibration after 7 s [m] "
        "| max abs (q_sampled - q_continuous), th [rad] | status |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for scheme in SAMPLED_SCHEMES:
        cont = ours[scheme]
        mc = cont.metrics()
        rows.append(
            f"| {scheme} | continuous | - | {report._vec(mc['tracking_error_after'])} | "
            f"{report._vec(mc['deflection_late'])} | {report._vec(mc['vibration_late'])} | - | {report.cell(cont.status or 'ok')} |"
        )
        for rate in SAMPLED_RATES:
            res = runs[(scheme, rate)]
            m = res.metrics()
            stride = max(1, round(paper.simulation.dt / min(paper.simulation.dt, 1.0 / rate)))
            qs = res["q"][::stride, :3]
            k = min(qs.shape[0], cont["q"].shape[0])
            diff = report._vec(np.max(np.abs(qs[:k] - cont["q"][:k, :3]), axis=0))
            rows.append(
                f"| {scheme} | sampled | {rate:g} Hz | {report._vec(m['tracking_error_after'])} | "
                f"{report._vec(m['deflection_late'])} | {report._vec(m['vibration_late'])} | {diff} | {report.cell(res.status or 'ok')} |"
            )
    return "\n".join(rows)


def modes_table(runs: dict[int, Result]) -> str:
    """``runs[n]``: hybrid + RBF with n modes (the step re-chosen by the rule of dt = "auto")."""
    rows = [
        "| modes | dt [s] | max abs e after 4 s [rad] | envelope after 7 s, eta1..n [m] | vibration after 7 s [m] | status |",
        "|---|---|---|---|---|---|",
    ]
    for n, res in runs.items():
        m = res.metrics()
        rows.append(
            f"| {n} | {res.scenario.simulation.dt:.4g} | {report._vec(m['tracking_error_after'])} | "
            f"{report._vec(m['deflection_late'])} | {report._vec(m['vibration_late'])} | {report.cell(res.status or 'ok')} |"
        )
    return "\n".join(rows)


def error_inputs_scenario(paper: Scenario) -> Scenario:
    """``paper`` with the RBF fed the tracking errors e_r = th - reference and their rates."""
    return paper.replace("rbf", inputs=("error", "error_rate"), scale=ERROR_INPUT_SCALE)


def error_inputs_table(m_states: dict[str, dict], states_status: dict[str, str], runs: dict[str, Result]) -> str:
    """The schemes with an RBF run again with the error inputs (``runs``, of
    :func:`error_inputs_scenario`), beside the state inputs and the paper's Table 1; whether the
    hybrid trajectory then lowers the late vibration of both modes."""
    m_errors = {k: r.metrics() for k, r in runs.items()}
    statuses = {k: r.status or "ok" for k, r in runs.items()}
    scale = ", ".join(f"{g}/{v:g}" for g, v in ERROR_INPUT_SCALE.items())
    rows = [
        f"| figure | paper | state inputs (paper.toml) | error inputs ({scale}) |",
        "|---|---|---|---|",
    ]
    for j, name in enumerate(("th0", "th1", "th2")):
        rows.append(
            f"| tracking error {name} after 4 s (hybrid + RBF) [rad] | {report.PAPER_TRACKING_ERROR[j]:g} | "
            f"{report._fmt(m_states['hybrid']['tracking_error_after'][j])} | "
            f"{report._fmt(m_errors['hybrid']['tracking_error_after'][j])} |"
        )
    for scheme in ERROR_INPUT_SCHEMES:
        for i in range(2):
            cells = [
                f"{report._fmt(m[scheme]['deflection_late'][i])} (envelope), "
                f"{report._fmt(m[scheme]['vibration_late'][i])} (vibration)"
                for m in (m_states, m_errors)
            ]
            rows.append(
                f"| Table 1, eta{i + 1}, {report.SCHEME_TITLES[scheme]} [m] | {report.PAPER_TABLE1[scheme][i]:g} | "
                f"{cells[0]} | {cells[1]} |"
            )
    rows.append(
        f"| status (RBF; hybrid + RBF) | - | {report.cell(states_status['rbf'] or 'ok')}; "
        f"{report.cell(states_status['hybrid'] or 'ok')} | "
        f"{report.cell(statuses['rbf'])}; {report.cell(statuses['hybrid'])} |"
    )
    verdicts = []
    for label, m in (("state inputs", m_states), ("error inputs", m_errors)):
        lower = [m["hybrid"]["vibration_late"][i] < m["rbf"]["vibration_late"][i] for i in range(2)]
        ratio = ", ".join(
            f"eta{i + 1} {m['hybrid']['vibration_late'][i] / m['rbf']['vibration_late'][i]:.2g}x" for i in range(2)
        )
        verdict = "lowers" if all(lower) else "does not lower"
        verdicts.append(
            f"- {label}: the hybrid trajectory {verdict} the late vibration of both modes (hybrid / RBF: {ratio})."
        )
    return "\n".join(rows) + "\n\n" + "\n".join(verdicts)


def write(rep: Reproduction, out: Path) -> Path:
    """``out/report.md`` and ``out/tables.json`` (the tables by name, for docblocks)."""
    out = Path(out)
    (out / "tables.json").write_text(json.dumps(rep.tables, indent=1) + "\n")
    return report.write_report(out / "report.md", rep.sections)

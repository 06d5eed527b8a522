"""The ``flexspace`` command-line tool.

flexspace run SCENARIO.toml --out DIR [--scheme S]
flexspace paper --out DIR [--scenario P] [--as-printed P] [--quick]
flexspace animate RESULT.npz [--out FILE.gif] [--exaggerate K]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from importlib import resources
from pathlib import Path

import numpy as np

from . import __version__, _core, plotting, report
from .config import SCHEMES, ConfigError, Scenario
from .outputs import results_folder, write_text_atomic
from .simulation import Result, load_result, run

PAPER_SCHEMES = ("computed_torque", "rbf", "hybrid", "hybrid_without_rbf")


def bundled_scenario(name: str) -> Path:
    """Path of a scenario shipped with the package (``scenarios/NAME.toml``)."""
    return Path(str(resources.files("flexspace") / "scenarios" / f"{name}.toml"))


class Progress:
    """A minimal progress bar on stderr (no dependency); silent when stderr is not a terminal
    unless forced, so logs stay clean."""

    def __init__(self, total: int, label: str, stream=sys.stderr) -> None:
        self.total, self.done, self.label, self.stream = total, 0, label, stream
        self.t0 = time.perf_counter()

    def step(self, what: str) -> None:
        self.done += 1
        width = 30
        filled = int(width * self.done / max(self.total, 1))
        bar = "#" * filled + "-" * (width - filled)
        elapsed = time.perf_counter() - self.t0
        end = "\n" if self.done >= self.total else ""
        self.stream.write(f"\r{self.label} [{bar}] {self.done}/{self.total} {elapsed:6.1f} s  {what:<40}{end}")
        self.stream.flush()


EXIT_INTERRUPTED = 130  # the shell's code for a run ended by SIGINT


def _interrupted(result: Result) -> bool:
    return result.status.startswith("interrupted")


def _run_and_save(scenario: Scenario, scheme: str, out: Path) -> Result:
    result = run(scenario, scheme)
    result.save(out / f"{scheme}.npz")
    if not result.ok:
        sys.stderr.write(f"\nwarning: {scheme} stopped at t = {result.t_stop:.4g} s: {result.status}\n")
    return result


def _warn_if_unstable(result: Result) -> None:
    """A flight design is verified on the nominal plant when it is made; warn when its sampled
    closed loop on the plant the run used has a spectral radius >= 1 somewhere along the run."""
    flight = result.design.get("flight")
    if not flight:
        return
    from . import flight as fl
    from .specs import controller_spec, core_controller_config, initial_state

    sc = result.scenario
    spec = controller_spec(sc, check=False)
    spec.flight.observer_gain, spec.flight.prediction = flight["observer_gain"], flight["prediction"]
    q0, qd0 = initial_state(sc)
    s = sc.simulation
    chk = fl.stability_check(
        sc.plant,
        core_controller_config(spec),
        q0,
        qd0,
        s.control_period,
        s.dt,
        s.duration,
        s.integrator,
        s.torque_saturation,
        points=sc.flight.check_points,
    )
    result.design["flight"]["check_on_plant_max_radius"] = chk.max_radius
    if not chk.stable:
        sys.stderr.write(f"warning: on this plant, {chk.summary()}: the design is predicted to lose the trajectory\n")


def cmd_design(args: argparse.Namespace) -> int:
    from . import flight as fl
    from .overrides import load_with_overrides

    sets = list(args.set) + ([f"simulation.control_period={args.period!r}"] if args.period is not None else [])
    sets.append('simulation.mode="sampled"')
    scenario, doc = load_with_overrides(args.scenario, sets)
    scenario = fl.design_scenario(scenario)
    try:
        spec, cfg = fl.write_design(scenario, doc, Path(args.out))
    except fl.FlightDesignError as exc:
        sys.stderr.write(f"flexspace design: refused: {exc}\n")
        return 4
    f = spec.flight
    print(
        f"design for T = {f.design.period:g} s, n_modes = {scenario.plant.n_modes}: bandwidth {f.bandwidth:.4g} rad/s, "
        f"observer gain {f.observer_gain:g}, {f.design.schedule_theta1.size} x {f.design.schedule_theta2.size} "
        f"gain schedule; {f.check.summary()}"
    )
    print(
        f"wrote {cfg}, {Path(args.out) / 'scenario.toml'}, {Path(args.out) / 'design.json'}, {Path(args.out) / 'stability.png'}"
    )
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    from .overrides import load_with_overrides

    scenario, _ = load_with_overrides(args.scenario, args.set)
    scheme = args.scheme or scenario.controller.scheme
    with results_folder(args.out, "run") as out:
        code = _run_into(scenario, scheme, out)
    print(f"wrote {Path(args.out) / (scheme + '.npz')}, .csv, figures and {Path(args.out) / 'report.md'}")
    return code


def _run_into(scenario: Scenario, scheme: str, out: Path) -> int:
    result = _run_and_save(scenario, scheme, out)
    try:
        figures = plotting.run_figures(result.signals, out, scheme)
    except ValueError as exc:  # too few samples to draw: the report is written regardless
        figures = []
        sys.stderr.write(f"warning: figures not drawn: {exc}\n")
    m = result.metrics()
    sections = [
        ("", f"# flexspace run: {scenario.name} ({scheme})\n\n{scenario.description}"),
        ("Result", report.scheme_table({scheme: m}, {scheme: result.status})),
        ("Choices", report.choices_table(scenario)),
        ("Figures", "\n".join(f"![{p.stem}]({p.name})" for p in figures)),
    ]
    report.write_report(out / "report.md", sections)
    print(
        f"{scheme}: status {result.status or 'ok'}; max |e| after 4 s = {np.round(m['tracking_error_after'], 6).tolist()} rad"
    )
    return 0 if result.ok else EXIT_INTERRUPTED if _interrupted(result) else 3


def _schemes(scenario: Scenario, out: Path, progress: Progress) -> dict[str, Result]:
    results = {}
    for scheme in PAPER_SCHEMES:
        results[scheme] = _run_and_save(scenario, scheme, out)
        if _interrupted(results[scheme]):
            raise KeyboardInterrupt  # saved; the folder is put in place as it is
        progress.step(f"{scenario.name}: {scheme}")
    return results


def _variant(scenario: Scenario, **sim_changes) -> Scenario:
    return dataclasses.replace(scenario, simulation=dataclasses.replace(scenario.simulation, **sim_changes))


def _relative_change(a: list[float], b: list[float]) -> float:
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)))


def cmd_paper(args: argparse.Namespace) -> int:
    with results_folder(args.out, "paper") as out:
        code = _paper_into(args, out)
    print(f"wrote {Path(args.out) / 'report.md'}")
    return code


def _paper_into(args: argparse.Namespace, out: Path) -> int:
    from .overrides import load_with_overrides

    paper, _ = load_with_overrides(args.scenario or bundled_scenario("paper"), args.set)
    printed, _ = load_with_overrides(args.as_printed or bundled_scenario("paper_as_printed"), args.set)
    extra_runs = 0 if args.quick else 9
    progress = Progress(2 * len(PAPER_SCHEMES) + extra_runs, "flexspace paper")

    ours = _schemes(paper, out, progress)
    as_printed = _schemes(printed, out / "as_printed", progress)
    m_ours = {k: r.metrics() for k, r in ours.items()}
    m_printed = {k: r.metrics() for k, r in as_printed.items()}
    figs = plotting.paper_figures(ours["rbf"].signals, ours["hybrid"].signals, out)
    figs_printed = plotting.paper_figures(as_printed["rbf"].signals, as_printed["hybrid"].signals, out / "as_printed")
    err_fig = plotting.error_figure(
        {k: r.signals for k, r in ours.items()}, out / "tracking_errors.png", "tracking error, recommended choices"
    )
    err_fig_printed = plotting.error_figure(
        {k: r.signals for k, r in as_printed.items()},
        out / "as_printed" / "tracking_errors.png",
        "tracking error, as printed",
    )

    sections = [
        (
            "",
            "# Reproduction of the paper's Section 4\n\n"
            "Generated by `flexspace paper`. Two scenarios: `paper.toml` (the paper's Section 4 with our recommended "
            "choices for what it leaves open) and `paper_as_printed.toml` (the paper exactly as printed, the open choices "
            "fixed by the defaults of issue 3). Metrics: tracking error = max |th - th_d| for t >= 4 s; envelope = "
            "max |eta| for t >= 7 s; vibration = max |eta - its 0.1 s moving average| (model-spec section 4).",
        ),
        ("Recommended choices (paper.toml): our numbers beside the paper's", report.paper_comparison(m_ours)),
        ("Recommended choices: every scheme", report.scheme_table(m_ours, {k: r.status for k, r in ours.items()})),
        ("As printed (paper_as_printed.toml): our numbers beside the paper's", report.paper_comparison(m_printed)),
        ("As printed: every scheme", report.scheme_table(m_printed, {k: r.status for k, r in as_printed.items()})),
        ("Choices of paper.toml", report.choices_table(paper)),
        ("Choices of paper_as_printed.toml", report.choices_table(printed)),
    ]
    if not args.quick:
        base = ours["hybrid"].metrics()
        half = run(
            _variant(paper, dt=paper.simulation.dt / 2, control_period=paper.simulation.control_period / 2), "hybrid"
        )
        progress.step("step halving")
        keys = ("tracking_error_after", "deflection_late", "vibration_late", "peak_torque")
        rows = ["| figure | dt | dt/2 | relative change |", "|---|---|---|---|"]
        worst = 0.0
        for k in keys:
            c = _relative_change(base[k], half.metrics()[k])
            worst = max(worst, c)
            rows.append(f"| {k} | {report._vec(base[k])} | {report._vec(half.metrics()[k])} | {c:.2e} |")
        rows.append(f"\nLargest relative change: {worst:.2e} (target: below 1e-2).")
        sections.append((f"Step-size check (hybrid + RBF, dt = {paper.simulation.dt:g} s vs dt/2)", "\n".join(rows)))

        rows = [
            "| scheme | mode | rate | max abs e after 4 s [rad] | envelope after 7 s [m] | vibration after 7 s [m] "
            "| max abs (q_sampled - q_continuous), th [rad] | status |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for scheme in ("computed_torque", "hybrid"):
            cont = ours[scheme]
            mc = cont.metrics()
            rows.append(
                f"| {scheme} | continuous | - | {report._vec(mc['tracking_error_after'])} | "
                f"{report._vec(mc['deflection_late'][:2])} | {report._vec(mc['vibration_late'][:2])} | - | {cont.status} |"
            )
            for rate in (10000.0, 1000.0, 100.0):
                dt = min(paper.simulation.dt, 1.0 / rate)
                sc = _variant(paper, mode="sampled", dt=dt, control_period=1.0 / rate)
                res = run(sc, scheme)
                progress.step(f"{scheme} sampled {rate:g} Hz")
                m = res.metrics()
                stride = max(1, round(paper.simulation.dt / dt))
                qs = res["q"][::stride, :3]
                n = min(qs.shape[0], cont["q"].shape[0])
                diff = report._vec(np.max(np.abs(qs[:n] - cont["q"][:n, :3]), axis=0))
                rows.append(
                    f"| {scheme} | sampled | {rate:g} Hz | {report._vec(m['tracking_error_after'])} | "
                    f"{report._vec(m['deflection_late'][:2])} | {report._vec(m['vibration_late'][:2])} | {diff} | {res.status} |"
                )
        sections.append(("Sampled-data control (torque held between samples, plant sub-stepped)", "\n".join(rows)))

        rows = [
            "| modes | dt [s] | max abs e after 4 s [rad] | envelope after 7 s, eta1..n [m] | vibration after 7 s [m] | status |",
            "|---|---|---|---|---|---|",
        ]
        for n in (2, 4, 6):
            sc = ours_hybrid_scenario = paper if n == 2 else _with_modes(paper, n)
            res = ours["hybrid"] if n == 2 else run(sc, "hybrid")
            if n != 2:
                progress.step(f"n = {n} modes")
            m = res.metrics()
            rows.append(
                f"| {n} | {ours_hybrid_scenario.simulation.dt:g} | {report._vec(m['tracking_error_after'])} | "
                f"{report._vec(m['deflection_late'])} | {report._vec(m['vibration_late'])} | {res.status} |"
            )
        sections.append(("More modes (hybrid + RBF; the LQR redesigned for each n)", "\n".join(rows)))
        while progress.done < progress.total:
            progress.step("")

    sections.append(
        (
            "Figures (recommended choices)",
            "\n".join(f"![{k}]({p.relative_to(out)})" for k, p in figs.items())
            + f"\n![errors]({err_fig.relative_to(out)})",
        )
    )
    sections.append(
        (
            "Figures (as printed)",
            "\n".join(f"![{k}]({p.relative_to(out)})" for k, p in figs_printed.items())
            + f"\n![errors]({err_fig_printed.relative_to(out)})",
        )
    )
    report.write_report(out / "report.md", sections)
    h = m_ours["hybrid"]["tracking_error_after"]
    print(
        f"hybrid + RBF: max |e| after 4 s = {[float(f'{x:.3g}') for x in h]} rad (paper: {list(report.PAPER_TRACKING_ERROR)})"
    )
    # A scheme that loses its trajectory is a finding of the reproduction (its status says so);
    # only a run that could not be completed makes the command fail.
    return 0 if all(r.completed for r in (*ours.values(), *as_printed.values())) else 3


def stable_step(scenario: Scenario, courant: float = 0.5) -> float:
    """The scenario's dt, shrunk (by halving) until omega_max dt <= courant for the stiffest
    free flexible mode at the initial configuration: RK4 needs it for accuracy long before its
    stability limit (omega dt < 2.8)."""
    from .plant import Plant
    from .specs import initial_state

    omega = float(np.max(Plant(scenario.plant).natural_frequencies(initial_state(scenario)[0], "free")))
    dt = scenario.simulation.dt
    while omega * dt > courant:
        dt /= 2
    return dt


def _with_modes(scenario: Scenario, n: int) -> Scenario:
    """The same scenario with n assumed modes (initial modal state zero, dt fitted to the
    stiffer modes, the LQR redesigned by specs.hybrid_design for the larger z)."""
    plant = scenario.plant.replace(n_modes=n, damping_ratio=())
    initial = dataclasses.replace(scenario.initial, eta=(0.0,) * n, eta_rate=(0.0,) * n)
    if isinstance(scenario.lqr.q, tuple):
        raise ConfigError("the n-modes study needs a scalar [lqr].q")
    sc = dataclasses.replace(scenario, plant=plant, initial=initial)
    dt = stable_step(sc)
    return _variant(sc, dt=dt, control_period=dt)


def cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep as sw

    spec = sw.load_sweep(args.sweep)
    out = Path(args.out)
    bar: Progress | None = None

    def progress(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:
            bar = Progress(total, "flexspace sweep")
            bar.done = done - 1
            if done:
                bar.step(f"{done} chunks already on disk")
            return
        bar.step(f"chunk {done}/{total}")

    t0 = time.perf_counter()
    table = sw.execute(
        spec,
        out,
        executor=args.executor,
        scheduler=args.scheduler,
        resume=args.resume,
        threads=args.threads,
        progress=progress,
    )
    elapsed = time.perf_counter() - t0
    plots = sw.summary_plots(table, spec, out)
    summary = sw.summarize(table, spec)
    text = (
        f"# Sweep: {Path(args.sweep).name}\n\n{len(table['run'])} closed-loop runs "
        f"({len(table['run']) // len(spec.schemes)} drawn points x {len(spec.schemes)} schemes), seed {spec.seed}, "
        f"executor {args.executor}, {elapsed:.1f} s this invocation.\n\n{summary}\n\n"
        + "\n".join(f"![{p.stem}]({p.name})" for p in plots)
        + "\n"
    )
    write_text_atomic(out / "summary.md", text)
    print(summary)
    print(f"wrote {out / 'results.csv'}, {out / 'summary.md'} and {len(plots)} plots")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from .animation import animate

    if not (args.fps > 0):
        raise ValueError(f"--fps {args.fps} is invalid: must be a positive integer")
    if not np.isfinite(args.exaggerate) or args.exaggerate < 0:
        raise ValueError(f"--exaggerate {args.exaggerate} is invalid: must be finite and >= 0")
    if args.duration is not None and not (np.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration {args.duration} is invalid: must be positive and finite")
    try:
        signals, meta = load_result(args.result)
    except (ValueError, OSError, EOFError) as exc:
        if isinstance(exc, FileNotFoundError):
            raise
        raise ValueError(f"{args.result}: not a result file written by 'flexspace run' or 'paper' (.npz)") from None
    missing = [k for k in ("t", "q") if k not in signals]
    if missing:
        raise ValueError(f"{args.result}: has no {', '.join(missing)} signal: not a result of 'flexspace run'")
    out = Path(args.out) if args.out else Path(args.result).with_suffix(".gif")
    animate(signals, meta, out, exaggerate=args.exaggerate, fps=args.fps, duration=args.duration)
    print(f"wrote {out}")
    return 0


SET_HELP = "override one scenario key before it is validated (repeatable), e.g. plant.n_modes=6 (default: none)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="flexspace", description="Free-floating flexible space manipulator: simulate and control."
    )
    # The Eigen the C++ core was compiled with: the system's, or PyPI's when the build found none.
    version = f"flexspace {__version__} (Eigen {_core.eigen_version}, {_core.eigen_source})"
    parser.add_argument("--version", action="version", version=version)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("run", help="run one scenario TOML file")
    p.add_argument("scenario")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--scheme", choices=SCHEMES, help="override [controller].scheme")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help=SET_HELP)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "design",
        help="design the sampled-data flight controller for a control period, check it, write its files",
    )
    p.add_argument("scenario", help="scenario TOML file or bundled name (e.g. bundled:flight)")
    p.add_argument("--period", type=float, default=None, help="control period T [s] (default: the scenario's)")
    p.add_argument("--out", required=True, help="output directory (controller.cfg, scenario.toml, design.json)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help=SET_HELP)
    p.set_defaults(func=cmd_design)

    p = sub.add_parser("paper", help="reproduce the paper's Section 4 (four schemes, figures, report)")
    p.add_argument("--out", required=True)
    p.add_argument("--scenario", help="default: the bundled scenarios/paper.toml")
    p.add_argument("--as-printed", help="default: the bundled scenarios/paper_as_printed.toml")
    p.add_argument("--quick", action="store_true", help="skip the step-halving, sampled-data and n-modes studies")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help=SET_HELP)
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("sweep", help="Monte-Carlo / parameter sweep over a scenario")
    p.add_argument("sweep", help="sweep TOML file")
    p.add_argument("--out", required=True)
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument(
        "--scheduler", help="address of an existing Dask scheduler (tcp://host:port); default: a LocalCluster"
    )
    p.add_argument("--resume", action="store_true", help="keep chunks already on disk and run only the rest")
    p.add_argument(
        "--threads", type=int, default=0, help="C++ threads per chunk for the local executor (default: all cores)"
    )
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("animate", help="animate a saved run (GIF)")
    p.add_argument("result", help="a .npz written by run or paper")
    p.add_argument("--out", help="output .gif (default: beside the .npz)")
    p.add_argument("--exaggerate", type=float, default=20.0, help="deflection magnification")
    p.add_argument("--fps", type=int, default=20)
    p.add_argument("--duration", type=float, default=None, help="seconds of simulation to show (default: all)")
    p.set_defaults(func=cmd_animate)

    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, ValueError) as exc:
        sys.stderr.write(f"flexspace: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("\nflexspace: interrupted; what was computed is saved\n")
        return EXIT_INTERRUPTED
    except OSError as exc:  # one line naming the path: read-only or full folder, --out a file, ...
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"flexspace: error: {where}{exc.strerror or exc}\n")
        return 2


if __name__ == "__main__":
    raise SystemExit(main())

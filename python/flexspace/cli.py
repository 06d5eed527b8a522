"""The ``flexspace`` command-line tool (also ``python -m flexspace``).

flexspace run SCENARIO --out DIR [--scheme S] [--set SECTION.KEY=VALUE]   SCENARIO: a path,
                                                   bundled:NAME or a bundled name
flexspace design SCENARIO --out DIR [--period T]
flexspace paper --out DIR [--scenario P] [--as-printed P] [--quick]
flexspace sweep SWEEP.toml --out DIR [--executor dask] [--resume]
flexspace animate RESULT.npz [--out FILE.gif] [--exaggerate K]
flexspace fill-docs DOC.md --from DIR [--check]

Results go to stdout; everything else (progress, "wrote ...", warnings) goes to stderr through
``logging`` (logger "flexspace"), silenced to warnings by ``--quiet``. The progress bar (tqdm)
animates only when stderr is a terminal; otherwise each step is logged as one line.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
import time
from pathlib import Path

import numpy as np

from . import __version__, _core, outputs, plotting, report
from .config import SCHEMES, ConfigError, Scenario, bundled_names, bundled_scenario, load_scenario  # noqa: F401
from .guards import read_regular_text
from .outputs import mark_incomplete, results_folder, write_text_atomic
from .overrides import load_with_overrides
from .paper import PAPER_SCHEMES, run_and_save  # noqa: F401  (re-exported: older imports)
from .simulation import Result

log = logging.getLogger("flexspace")
EXIT_INTERRUPTED = 130  # the shell's code for a run ended by SIGINT


def _interrupted(result: Result) -> bool:
    return result.status.startswith("interrupted")


class Progress:
    """Progress of a long command: a tqdm bar when stderr is a terminal, one log line per step
    otherwise (no carriage-return animation in logs), nothing with ``quiet``."""

    def __init__(self, total: int, label: str, quiet: bool = False, initial: int = 0) -> None:
        self.total, self.done, self.label, self.quiet = total, initial, label, quiet
        self.bar = None
        if not quiet and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, desc=label, unit="run", file=sys.stderr, leave=True)

    def step(self, what: str = "") -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(what, refresh=False)
            self.bar.update(1)
        elif not self.quiet:
            log.info("%s: %d/%d %s", self.label, self.done, self.total, what)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _setup_logging(quiet: bool) -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("flexspace: %(levelname)s: %(message)s"))
    log.handlers[:] = [handler]
    log.setLevel(logging.WARNING if quiet else logging.INFO)
    log.propagate = False


def _warn_if_unstable(result: Result) -> None:
    """A flight design is verified on the nominal plant when it is made; warn when its sampled
    closed loop on the plant the run used has a spectral radius >= 1 somewhere along the run."""
    radius = result.design.get("sampled_check_max_radius")
    if radius is not None and not radius < 1.0:
        log.warning("the sampled closed loop's spectral radius reaches %.6f: predicted to lose the trajectory", radius)
    flight = result.design.get("flight")
    if not flight:
        return
    if result.scenario.plant == result.scenario.nominal_params:
        return  # the design's own check ran on exactly this plant and passed
    if not (result.scenario.sensors.ideal and result.scenario.actuators.pass_through):
        return  # the check models neither sensors nor drives: the run's own status is the verdict
    from . import flight as fl
    from .specs import controller_spec, core_controller_config

    # the design the run used, rebuilt from its recorded choices (the first candidate is then it)
    sc = result.scenario.replace(
        "flight",
        bandwidth=flight["bandwidth_rad_s"],
        observer_gain=flight["observer_gain"],
        modal=flight["modal_weight"],
    )
    chk = fl.check_scenario(sc, core_controller_config(controller_spec(sc, check=False)), sc.plant)
    if not chk.stable:
        log.warning("on this plant, %s: the design is predicted to lose the trajectory", chk.summary())


def cmd_design_output_feedback(args: argparse.Namespace) -> int:
    """`flexspace design --structure output_feedback`: design on the controller's model, check on
    the plant with all its modes and on the uncertainty set, refuse (exit 4) naming the cause."""
    import json

    from . import design_cache
    from . import output_feedback as ofb
    from .flight_config import controller_config_text, write_controller_config
    from .specs import core_trajectory, initial_state

    sets = list(args.set) + ([f"simulation.control_period={args.period!r}"] if args.period is not None else [])
    scenario, _ = load_with_overrides(args.scenario, sets)
    plant = scenario.plant
    model = getattr(scenario, "model_params", None)
    # --model-modes overrides the scenario's [model].n_modes (without either: 2 modes).
    n_model = args.model_modes if args.model_modes is not None else (model.n_modes if model is not None else 2)
    if not 1 <= n_model <= plant.n_modes:
        raise ConfigError(
            f"--model-modes = {n_model}: the controller's model needs 1..{plant.n_modes} modes "
            f"(the plant has {plant.n_modes})"
        )
    if model is None or model.n_modes != n_model:
        model = (model or plant).replace(n_modes=n_model, damping_ratio=tuple(plant.damping_ratio)[:n_model])
    period = scenario.simulation.control_period
    q0, qd0 = initial_state(scenario)

    def design() -> tuple[str, ofb.FlightOutputFeedback]:
        # The C++ config is kept as its file's text (the file round-trips exactly), the rest as is.
        made = ofb.design_and_check(
            model,
            plant,
            period,
            core_trajectory(scenario.trajectory),
            q0,
            qd0,
            duration=scenario.simulation.duration,
            nonlinear=not args.no_runs,
        )
        return controller_config_text(made.config), dataclasses.replace(made, config=None)

    # Everything the design reads is in the key: the resolved scenario (its name and description
    # cannot reach the design), the controller's model and whether the nonlinear runs are made.
    inputs = {
        "scenario": dataclasses.replace(scenario, name="", description=""),
        "model": model,
        "nonlinear": not args.no_runs,
    }
    try:
        result = design_cache.cached(
            "flexspace.output_feedback.design_and_check", inputs, design, keep_errors=(ofb.OutputFeedbackRefused,)
        )
        result = dataclasses.replace(result[1], config=_core.parse_controller_config(result[0]))
    except ofb.OutputFeedbackRefused as exc:
        log.error("flexspace design: refused: %s", exc)
        return 4
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    chk = result.check
    comment = (
        f"output-feedback flight design, T = {period:g} s, model n = {model.n_modes}, scenario {scenario.name!r}\n"
        f"checked on the plant with n = {plant.n_modes} and {chk.cases - 1} corners of the uncertainty set over "
        f"(th1, th2) in [{result.region[0]:.4g}, {result.region[1]:.4g}] x [{result.region[2]:.4g}, "
        f"{result.region[3]:.4g}] rad: worst radius {chk.worst_radius:.6f} ({chk.worst_case})"
    )
    cfg_path = write_controller_config(result.config, out / "controller.cfg", comment=comment)
    doc = {
        "period": period,
        "model_n_modes": model.n_modes,
        "plant_n_modes": plant.n_modes,
        "region": list(result.region),
        "worst_radius": chk.worst_radius,
        "worst_case": chk.worst_case,
        "worst_frequency_rad_s": chk.worst_frequency,
        "radius_per_case": chk.radii,
        "late_error_per_case": chk.late_errors,
    }
    (out / "design.json").write_text(json.dumps(doc, indent=1))
    print(
        f"output-feedback design for T = {period:g} s, model n = {model.n_modes}, plant n = {plant.n_modes}: "
        f"worst one-period radius {chk.worst_radius:.6f} over {chk.cases} plants"
        + (f", worst late error {chk.worst_late_error:.3g} rad" if chk.late_errors else "")
    )
    log.info("wrote %s, %s", cfg_path, out / "design.json")
    return 0


def cmd_design(args: argparse.Namespace) -> int:
    from . import flight as fl

    if args.structure == "output_feedback":
        return cmd_design_output_feedback(args)

    sets = list(args.set) + ([f"simulation.control_period={args.period!r}"] if args.period is not None else [])
    sets.append('simulation.mode="sampled"')
    scenario, doc = load_with_overrides(args.scenario, sets)
    scenario = fl.design_scenario(scenario)
    try:
        # Staged like a run: an interrupted or failed design never leaves a scenario.toml of one
        # design beside the controller.cfg of another.
        with results_folder(args.out, "design") as stage:
            spec, _ = fl.write_design(scenario, doc, stage)
    except fl.FlightDesignError as exc:
        # a short summary here, every candidate's verdict in the folder (its only file)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(
            out / "refusal.txt",
            str(exc).split("; tried: ", 1)[0] + ".\nCandidates tried:\n" + "\n".join(exc.tried) + "\n",
        )
        log.error("flexspace design: refused: %s\n(every candidate: %s)", exc.summary(), out / "refusal.txt")
        return 4
    cfg = Path(args.out) / "controller.cfg"
    f = spec.flight
    print(
        f"design for T = {f.design.period:g} s, n_modes = {scenario.n_model}: bandwidth {f.bandwidth:.4g} rad/s, "
        f"observer gain {f.observer_gain:g}, {f.design.schedule_theta1.size} x {f.design.schedule_theta2.size} "
        f"gain schedule; {f.check.summary()}"
    )
    log.info(
        "wrote %s, %s, %s, %s", cfg, *(Path(args.out) / f for f in ("scenario.toml", "design.json", "stability.png"))
    )
    return 0


def cmd_run(args: argparse.Namespace) -> int:
    scenario, _ = load_with_overrides(args.scenario, args.set)
    scheme = args.scheme or scenario.controller.scheme
    with results_folder(args.out, "run") as out:
        code = _run_into(scenario, scheme, out)
        if code == EXIT_INTERRUPTED:
            mark_incomplete(out, "interrupted")
    where = outputs.last_saved or Path(args.out)
    log.info("wrote %s, .csv, figures and %s", where / f"{scheme}.npz", where / "report.md")
    if where != Path(args.out).absolute():
        log.warning(
            "the run did not complete: its results are in %s; %s keeps the previous complete run", where, args.out
        )
    return code


def _run_into(scenario: Scenario, scheme: str, out: Path) -> int:
    result = run_and_save(scenario, scheme, out)
    _warn_if_unstable(result)
    try:
        figures = plotting.run_figures(result.signals, out, scheme)
    except ValueError as exc:  # too few samples to draw: the report is written regardless
        figures = []
        log.warning("figures not drawn: %s", exc)
    m = result.metrics()
    sections = [
        ("", f"# flexspace run: {scenario.name} ({scheme})\n\n{scenario.description}"),
        ("Result", report.scheme_table({scheme: m}, {scheme: result.status})),
        ("Choices", report.choices_table(result.scenario, scheme, result.design)),
        ("Figures", "\n".join(f"![{p.stem}]({p.name})" for p in figures)),
    ]
    report.write_report(out / "report.md", sections)
    print(
        f"{scheme}: status {result.status}; max |e| after 4 s = {np.round(m['tracking_error_after'], 6).tolist()} rad"
    )
    return 0 if result.ok else EXIT_INTERRUPTED if _interrupted(result) else 3


def cmd_paper(args: argparse.Namespace) -> int:
    with results_folder(args.out, "paper") as out:
        code = _paper_into(args, out)
    log.info("wrote %s and %s", Path(args.out) / "report.md", Path(args.out) / "tables.json")
    return code


def _paper_into(args: argparse.Namespace, out: Path) -> int:
    from . import paper as job

    paper, _ = load_with_overrides(args.scenario, args.set)
    printed, _ = load_with_overrides(args.as_printed, args.set)
    progress = Progress(job.QUICK_RUNS if args.quick else job.full_runs(), "flexspace paper", args.quiet)
    try:
        rep = job.reproduce(
            out,
            paper,
            printed,
            quick=args.quick,
            step=progress.step,
            flight=(args.scenario, "bundled:flight"),
            workers=args.workers,
        )
    finally:
        progress.close()
    job.write(rep, out)
    h = rep.ours["hybrid"].metrics()["tracking_error_after"]
    print(
        f"hybrid + RBF: max |e| after 4 s = {[float(f'{x:.3g}') for x in h]} rad (paper: {list(report.PAPER_TRACKING_ERROR)})"
    )
    # A scheme that loses its trajectory is a finding of the reproduction (its status says so);
    # only a run that could not be completed makes the command fail.
    return 0 if all(r.completed for r in (*rep.ours.values(), *rep.as_printed.values())) else 3


def cmd_fill_docs(args: argparse.Namespace) -> int:
    from . import docblocks

    doc = Path(args.doc)
    tables = docblocks.load_tables(Path(args.source))
    text = read_regular_text(doc, "docs page")
    if args.check:
        problems = docblocks.differences(text, tables)
        for line in problems:
            print(line)
        if problems:
            log.error("%s differs from %s in %d place(s)", doc, args.source, len(problems))
            return 1
        log.info("%s matches %s", doc, args.source)
        return 0
    doc.write_text(docblocks.fill(text, tables))
    log.info("filled %s from %s", doc, args.source)
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from . import sweep as sw

    spec = sw.load_sweep(args.sweep)
    out = Path(args.out)
    log.info("%s: schemes %s", Path(args.sweep).name, sw.schemes_text(spec))
    bar: Progress | None = None

    def progress(done: int, total: int) -> None:
        nonlocal bar
        if bar is None:  # first call: how many chunks were already on disk
            bar = Progress(total, "flexspace sweep", args.quiet, initial=done)
            if done:
                log.info("%d chunks already on disk", done)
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
    if bar is not None:
        bar.close()
    plots = sw.summary_plots(table, spec, out)
    summary = sw.summarize(table, spec)
    text = (
        f"# Sweep: {Path(args.sweep).name}\n\n{len(table['run'])} closed-loop runs "
        f"({len(table['run']) // len(spec.schemes)} drawn points x {len(spec.schemes)} schemes: "
        f"{sw.schemes_text(spec)}), seed {spec.seed}, "
        f"executor {args.executor}, {elapsed:.1f} s this invocation.\n\n{summary}\n\n"
        + "\n".join(f"![{p.stem}]({p.name})" for p in plots)
        + "\n"
    )
    write_text_atomic(out / "summary.md", text)
    print(summary)
    log.info("wrote %s, %s and %d plots", out / "results.csv", out / "summary.md", len(plots))
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from .animation import MAX_FPS, animate, load_animation_input

    if not (0 < args.fps <= MAX_FPS):
        raise ValueError(f"--fps {args.fps} is invalid: must be an integer from 1 to {MAX_FPS}")
    if not np.isfinite(args.exaggerate) or args.exaggerate < 0:
        raise ValueError(f"--exaggerate {args.exaggerate} is invalid: must be finite and >= 0")
    if args.duration is not None and not (np.isfinite(args.duration) and args.duration > 0):
        raise ValueError(f"--duration {args.duration} is invalid: must be positive and finite")
    signals, meta = load_animation_input(args.result)
    out = Path(args.out) if args.out else Path(args.result).with_suffix(".gif")
    animate(signals, meta, out, exaggerate=args.exaggerate, fps=args.fps, duration=args.duration)
    log.info("wrote %s", out)
    return 0


SCENARIO_HELP = "a scenario TOML path, bundled:NAME or a bundled NAME (bundled: {})"
SET_HELP = "override one scenario key before it is validated (repeatable), e.g. plant.n_modes=6"


def build_parser() -> argparse.ArgumentParser:
    fmt = argparse.ArgumentDefaultsHelpFormatter
    parser = argparse.ArgumentParser(
        prog="flexspace",
        description="Free-floating flexible space manipulator: simulate and control.",
        formatter_class=fmt,
    )
    # The Eigen the C++ core was compiled with: the system's, or PyPI's when the build found none.
    version = f"flexspace {__version__} (Eigen {_core.eigen_version}, {_core.eigen_source})"
    parser.add_argument("--version", action="version", version=version)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    scen = SCENARIO_HELP.format(", ".join(bundled_names()))

    def quiet(p: argparse.ArgumentParser) -> None:
        p.add_argument("-q", "--quiet", action="store_true", help="no progress and no messages but warnings and errors")

    def no_cache(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--no-cache",
            action="store_true",
            help="design afresh: neither reuse nor store designs in the design cache ($FLEXSPACE_CACHE_DIR, else "
            "~/.cache/flexspace/designs; docs/performance.md)",
        )

    p = sub.add_parser("run", help="run one scenario", formatter_class=fmt, description="Run one scenario.")
    p.add_argument("scenario", help=scen)
    p.add_argument("--out", required=True, help="output directory (created)")
    p.add_argument("--scheme", choices=SCHEMES, default=None, help="override [controller].scheme of the scenario")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help=SET_HELP)
    no_cache(p)
    quiet(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "design",
        help="design the sampled-data flight controller for a control period, check it, write its files",
        formatter_class=fmt,
    )
    p.add_argument("scenario", help=scen)
    p.add_argument("--period", type=float, default=None, help="control period T [s] (none: the scenario's)")
    p.add_argument("--out", required=True, help="output directory (controller.cfg, scenario.toml, design.json)")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help=SET_HELP)
    p.add_argument(
        "--structure",
        choices=("observer_lqr", "output_feedback"),
        default="observer_lqr",
        help="observer_lqr (the measured-state flight design) or output_feedback (Kalman filter on the sensors, "
        "checked on the plant with all its modes; docs/flight.md)",
    )
    p.add_argument(
        "--model-modes",
        type=int,
        default=None,
        help="output_feedback: modes of the controller's model (at most the plant's, and at most 6 for this "
        "structure; default: the scenario's [model].n_modes, else 2)",
    )
    p.add_argument("--no-runs", action="store_true", help="output_feedback: check the radius only, no nonlinear runs")
    p.add_argument(
        "--workers", type=int, default=0, help="processes checking candidate designs at once (0: one per core)"
    )
    no_cache(p)
    quiet(p)
    p.set_defaults(func=cmd_design)

    p = sub.add_parser(
        "paper",
        help="reproduce the paper's Section 4 (four schemes, figures, report)",
        formatter_class=fmt,
        description="Reproduce the paper's Section 4: report.md, tables.json, figures and every run.",
    )
    p.add_argument("--out", required=True, help="output directory (created)")
    p.add_argument("--scenario", default="bundled:paper", help="scenario with the recommended choices; " + scen)
    p.add_argument("--as-printed", default="bundled:paper_as_printed", help="scenario of the paper as printed")
    p.add_argument("--quick", action="store_true", help="skip the step-halving, sampled-data and n-modes studies")
    p.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE", help=SET_HELP)
    p.add_argument(
        "--workers", type=int, default=0, help="processes for the runs and designs (0: one per core; 1: serial)"
    )
    no_cache(p)
    quiet(p)
    p.set_defaults(func=cmd_paper)

    p = sub.add_parser("sweep", help="Monte-Carlo / parameter sweep over a scenario", formatter_class=fmt)
    p.add_argument("sweep", help="sweep TOML file")
    p.add_argument("--out", required=True, help="output directory (chunks, results.csv, summary.md, plots)")
    p.add_argument("--executor", choices=("local", "dask"), default="local", help="where the chunks run")
    p.add_argument(
        "--scheduler",
        default=None,
        help="address of an existing Dask scheduler (tcp://host:port); none: a LocalCluster",
    )
    p.add_argument("--resume", action="store_true", help="keep chunks already on disk and run only the rest")
    p.add_argument("--threads", type=int, default=0, help="C++ threads per chunk for the local executor (0: all cores)")
    no_cache(p)
    quiet(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("animate", help="animate a saved run (GIF)", formatter_class=fmt)
    p.add_argument("result", help="a .npz written by run or paper")
    p.add_argument("--out", default=None, help="output .gif (none: beside the .npz)")
    p.add_argument("--exaggerate", type=float, default=20.0, help="deflection magnification")
    p.add_argument("--fps", type=int, default=20, help="frames per second of the GIF")
    p.add_argument("--duration", type=float, default=None, help="seconds of simulation to show (none: all)")
    quiet(p)
    p.set_defaults(func=cmd_animate)

    p = sub.add_parser(
        "fill-docs",
        help="fill (or --check) the generated blocks of a docs page from a paper run",
        formatter_class=fmt,
        description="Replace each '<!-- begin generated: NAME -->' ... '<!-- end generated -->' block of DOC "
        "by table NAME of DIR/tables.json (written by flexspace paper).",
    )
    p.add_argument("doc", help="markdown page with generated blocks, e.g. docs/reproduction.md")
    p.add_argument("--from", dest="source", required=True, help="output directory of flexspace paper")
    p.add_argument("--check", action="store_true", help="change nothing; exit 1 if a block differs")
    quiet(p)
    p.set_defaults(func=cmd_fill_docs)
    return parser


def _terminate(signum, frame) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    import signal
    import threading

    args = build_parser().parse_args(argv)
    _setup_logging(args.quiet)
    from . import design_cache, parallel

    # The commands that design switch the cache on unless told not to, and let a flight design
    # check its candidates on every core; both are put back on return (the library's default is
    # off and one worker).
    kept = design_cache.settings(), parallel.default_workers()
    design_cache.enable(hasattr(args, "no_cache") and not args.no_cache)
    parallel.set_default_workers(getattr(args, "workers", 0))
    parallel.single_threaded_blas()  # the designs' matrices are small: BLAS threads only cost
    outputs.last_saved = None
    previous = None
    if threading.current_thread() is threading.main_thread():
        # SIGTERM ends a command as Ctrl-C does (staged folders are put away, the previous complete
        # one kept), instead of killing it between two writes.
        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return args.func(args)
    except (ConfigError, ValueError) as exc:
        sys.stderr.write(f"flexspace: error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        saved = outputs.last_saved
        sys.stderr.write(
            f"\nflexspace: interrupted; what was computed is saved in {saved}\n"
            if saved is not None
            else "\nflexspace: interrupted; nothing was saved (a previous complete folder is kept as it was)\n"
        )
        return EXIT_INTERRUPTED
    except OSError as exc:  # one line naming the path: read-only or full folder, --out a file, ...
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"flexspace: error: {where}{exc.strerror or exc}\n")
        return 2
    finally:
        design_cache.enable(*kept[0])
        parallel.set_default_workers(kept[1])
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    raise SystemExit(main())

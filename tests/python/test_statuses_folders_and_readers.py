"""Statuses that say ok only when something was verified, results folders that a rerun cannot
destroy, readers that never hang on a FIFO or grow on /dev/zero, and Python API calls that
refuse what would be silent garbage."""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import re
import signal
import socket
import stat
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from flexspace import _core, cli, outputs
from flexspace import sweep as sw
from flexspace.config import ConfigError, load_scenario, scenario_from_mapping
from flexspace.status import ControlLimits, control_status

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "python" / "flexspace" / "scenarios" / "paper.toml"


@contextlib.contextmanager
def no_hang(seconds: int = 20):
    """A call that blocks (a FIFO opened for reading) fails the test instead of hanging it."""

    def alarm(signum, frame):
        raise TimeoutError(f"blocked for {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _short(tmp_path: Path, duration: float = 0.05, name: str = "short.toml") -> Path:
    path = tmp_path / name
    path.write_text(PAPER.read_text().replace("duration = 8.0", f"duration = {duration}"))
    return path


# --------------------------------------------------------------------------------------------
# Statuses


def test_a_run_that_never_reaches_t_settle_is_unverified_not_ok():
    limits = ControlLimits(t_settle=4.0)
    short = {
        "tracking_error_after": np.full(3, np.nan),
        "peak_torque": np.ones(3),
        "tip_deflection_max": 0.01,
        "t_end": 3.0,
    }
    status = control_status("", short, limits)
    assert status.startswith("unverified:") and "t_settle = 4 s" in status and "t = 3 s" in status
    # torque and deflection are still judged first: they were measured
    assert control_status("", dict(short, peak_torque=np.full(3, 1e7)), limits).startswith("torque_absurd")


@pytest.mark.parametrize("override", ["simulation.duration=0.05", "status.t_settle=9"])
def test_flexspace_run_too_short_to_verify_exits_non_zero(tmp_path, capsys, override):
    code = cli.main(["run", str(PAPER), "--out", str(tmp_path / "o"), "--scheme", "computed_torque", "--set", override])
    assert code == 3
    assert "status unverified: no sample at or after t_settle" in capsys.readouterr().out


def test_design_refuses_a_scheme_it_does_not_design(tmp_path, capsys):
    out = tmp_path / "d"
    assert cli.main(["design", "bundled:flight", "--out", str(out), "--set", 'controller.scheme="rbf"']) == 2
    assert "[controller].scheme = 'rbf': flexspace design designs the sampled-data flight structures only" in (
        capsys.readouterr().err
    )
    assert not out.exists()


@pytest.mark.parametrize(
    ("simulation", "needle"),
    [
        ({"mode": "sampled", "dt": "auto", "control_period": 1e-320}, "control_period = 1e-320 s is below 1e-06 s"),
        ({"mode": "sampled", "dt": 1e-3, "control_period": 1e-320}, "control_period = 1e-320 s is below 1e-06 s"),
        ({"dt": 1e-320}, "dt = 1e-320 s is below 1e-09 s"),
    ],
)
def test_periods_and_steps_too_small_to_mean_anything_are_refused_as_such(simulation, needle):
    with pytest.raises(ConfigError, match=re.escape(needle)):
        scenario_from_mapping({"simulation": simulation})


def test_the_stability_check_says_when_it_cannot_resolve_the_radius():
    from flexspace.flight import StabilityCheck

    times, period = np.array([0.1, 0.2]), 1e-5
    resolved = StabilityCheck(times, np.array([0.99, 0.9999997]), period, resolution=np.array([0.0, 1e-9]))
    assert resolved.stable and resolved.unresolved_at is None
    noisy = StabilityCheck(times, np.array([0.99, 0.9999997]), period, resolution=np.array([0.0, 4e-7]))
    assert not noisy.stable and noisy.unresolved_at == pytest.approx(0.2)
    assert "cannot resolve the radius from 1 at t = 0.2 s" in noisy.summary()


def test_the_stability_check_estimates_its_noise_where_the_radius_is_near_1(monkeypatch):
    """At a short period the radius sits within 1e-4 of 1: the check computes a second Jacobian
    there (its noise estimate) and a verdict inside that noise is unresolved."""
    from flexspace import flight

    s = load_scenario("bundled:flight").replace("simulation", control_period=1e-5, duration=0.002, dt=1e-5)
    s = s.replace("flight", bandwidth=100.0, observer_gain=1.0, schedule_nodes=1, check_points=2)
    from flexspace.specs import controller_spec, core_controller_config, initial_state

    spec = controller_spec(s, check=False)
    cfg = core_controller_config(spec)
    calls = []
    real = flight.SampledLoop.jacobian_radius

    def spy(self, *args, step_scale=1.0, **kw):
        calls.append(step_scale)
        r = real(self, *args, step_scale=step_scale, **kw)
        return r if step_scale == 1.0 else r + 1e-3  # as if the two steps disagreed by 1e-3

    monkeypatch.setattr(flight.SampledLoop, "jacobian_radius", spy)
    chk = flight.stability_check(s.nominal_params, cfg, *initial_state(s), 1e-5, 1e-5, 0.002, points=2)
    assert 10.0 in calls  # the radius was near 1: the noise was estimated
    assert abs(1.0 - chk.max_radius) < 1e-4 and not chk.stable and "cannot resolve" in chk.summary()


def test_the_stability_check_has_no_late_error_when_it_never_reaches_t_settle():
    """A check shorter than t_settle measured no late error: NaN, never a perfect 0 that a design
    would be chosen by."""
    from flexspace import flight
    from flexspace.specs import controller_spec, core_controller_config, core_trajectory, initial_state

    s = load_scenario("bundled:flight").replace("simulation", duration=0.05, dt=2.5e-4)
    s = s.replace("flight", bandwidth=100.0, observer_gain=1.0, schedule_nodes=1, check_points=2)
    cfg = core_controller_config(controller_spec(s, check=False))
    args = (s.nominal_params, cfg, *initial_state(s), 1e-3, 2.5e-4, 0.05)
    desired = core_trajectory(s.trajectory)
    short = flight.stability_check(*args, points=2, desired=desired, t_settle=4.0)
    assert math.isnan(short.late_error)
    measured = flight.stability_check(*args, points=2, desired=desired, t_settle=0.02)
    assert math.isfinite(measured.late_error) and measured.late_error > 0


def test_the_sweep_lock_tells_a_stranger_apart_from_a_live_sweep(tmp_path, capsys):
    s = _tiny_sweep(tmp_path)
    out = tmp_path / "o"
    out.mkdir()
    (out / ".lock").write_text("1\n")  # pid 1 lives, but this is no sweep's lock
    sw.execute(s, out, threads=1)
    assert not (out / ".lock").exists()
    # a pid reused by another process: the recorded process start time differs
    me = {"pid": os.getpid(), "host": socket.gethostname(), "started": "x", "process_start": -5, "token": "ab"}
    (out / ".lock").write_text(json.dumps(me))
    sw.execute(s, out, threads=1)
    # a live sweep (a lock taken by this very process) is refused, naming pid, host and start
    with sw.SweepLock(out):
        with pytest.raises(
            ConfigError, match=rf"another sweep \(pid {os.getpid()} on {re.escape(socket.gethostname())}"
        ):
            sw.execute(s, out, threads=1)
    assert not (out / ".lock").exists()
    # a lock from another host cannot be checked: refused
    (out / ".lock").write_text(json.dumps(dict(me, host="elsewhere.example", process_start=None)))
    with pytest.raises(ConfigError, match=r"on elsewhere\.example"):
        sw.execute(s, out, threads=1)
    assert (out / ".lock").exists()  # and not removed by the refused sweep


# --------------------------------------------------------------------------------------------
# Sweeps: chunks of another sweep, interrupted resumes, leftovers

SWEEP = """
schemes = ["computed_torque"]
runs = {runs}
seed = {seed}
chunk_size = 1
t_settle = 0.02
t_late = 0.03
[scenario.simulation]
duration = 0.05
[parameters.payload]
target = "plant.m1"
distribution = "uniform"
low = 0.9
high = 1.1
relative = true
"""


def _tiny_sweep(tmp_path: Path, seed: int = 1, runs: int = 2) -> sw.Sweep:
    path = tmp_path / f"sweep{seed}.toml"
    path.write_text(SWEEP.format(seed=seed, runs=runs))
    return sw.load_sweep(path)


def test_resume_refuses_a_whole_chunk_copied_from_another_sweep(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    sw.execute(_tiny_sweep(tmp_path, seed=1), a, threads=1)
    sw.execute(_tiny_sweep(tmp_path, seed=2), b, threads=1)
    expected = (a / "results.csv").read_text()
    (a / "chunks" / "chunk_00001.csv").write_bytes((b / "chunks" / "chunk_00001.csv").read_bytes())
    (a / "results.csv").unlink()
    sw.execute(_tiny_sweep(tmp_path, seed=1), a, threads=1, resume=True)
    err = capsys.readouterr().err
    assert "chunk_00001.csv is damaged (param_payload of run 1 is" in err and "this sweep drew" in err
    assert (a / "results.csv").read_text() == expected


def test_a_chunk_of_other_schemes_is_refused_too():
    s = sw.Sweep(scenario=load_scenario("bundled:paper"), parameters=(), schemes=("hybrid",), runs=1, chunk_size=1)
    table = {"scheme": np.array(["rbf"], dtype=object), "run": np.array([0])}
    assert sw._drawn_values_problem(table, s, np.zeros((1, 0)), 0, 1) == "its schemes are not this sweep's"


def test_an_interrupted_resume_leaves_no_results_csv_and_no_temporary_files(tmp_path):
    s = _tiny_sweep(tmp_path, runs=3)
    out = tmp_path / "o"
    sw.execute(s, out, threads=1)
    (out / "chunks" / "chunk_00002.csv").unlink()
    (out / ".results.csv.tmp99999999").write_text("left by a killed writer")
    sw.execute(s, out, threads=1, resume=True, stop_after=0)  # as if interrupted before the first chunk
    assert not (out / "results.csv").exists()
    assert not list(out.glob(".*.tmp*"))


def test_a_stage_left_by_a_dead_process_is_removed(tmp_path):
    out = tmp_path / "o"
    stale = tmp_path / ".o.new-99999999-abcd"  # no such pid
    stale.mkdir()
    (stale / "x.npz").write_bytes(b"partial")
    with outputs.results_folder(out, "test") as stage:
        (stage / "a.txt").write_text("a")
    assert not stale.exists() and (out / "a.txt").exists()


# --------------------------------------------------------------------------------------------
# Results folders: a rerun that does not complete never destroys a complete one


def _complete_folder(out: Path) -> None:
    with outputs.results_folder(out, "run") as stage:
        (stage / "report.md").write_text("the complete run\n")


@pytest.mark.parametrize(
    "failure", [KeyboardInterrupt(), OSError(errno.ENOSPC, "No space left on device"), RuntimeError("bug")]
)
def test_a_rerun_that_does_not_complete_keeps_the_previous_complete_folder(tmp_path, failure):
    out = tmp_path / "out"
    _complete_folder(out)
    with pytest.raises(type(failure)):
        with outputs.results_folder(out, "run") as stage:
            (stage / "partial.npz").write_bytes(b"half")
            raise failure
    assert sorted(p.name for p in out.iterdir()) == [outputs.MARKER, "report.md"]
    assert (out / "report.md").read_text() == "the complete run\n"
    beside = tmp_path / "out.incomplete"
    assert (beside / "partial.npz").exists() and outputs.last_saved == beside
    assert json.loads((beside / outputs.MARKER).read_text())["complete"] is False
    assert not list(tmp_path.glob(".out.*"))  # no staging folder left behind


def test_an_interrupted_cli_run_over_a_complete_folder_says_where_it_saved(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    _complete_folder(out)

    def interrupted(scenario, scheme, stage):
        (stage / "hybrid.npz").write_bytes(b"rows so far")
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_run_into", interrupted)
    assert cli.main(["run", str(_short(tmp_path)), "--out", str(out)]) == cli.EXIT_INTERRUPTED
    err = capsys.readouterr().err
    assert f"what was computed is saved in {tmp_path / 'out.incomplete'}" in err
    assert (out / "report.md").read_text() == "the complete run\n"

    def nothing(scenario, scheme, stage):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_run_into", nothing)
    assert cli.main(["run", str(_short(tmp_path)), "--out", str(out)]) == cli.EXIT_INTERRUPTED
    assert "nothing was saved" in capsys.readouterr().err


def test_a_run_interrupted_in_the_loop_or_by_sigterm_keeps_the_previous_complete_folder(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    _complete_folder(out)

    def loop_interrupted(scenario, scheme, stage):  # the C++ loop stopped: rows and report kept, exit 130
        (stage / "report.md").write_text("interrupted at t = 1 s\n")
        return cli.EXIT_INTERRUPTED

    monkeypatch.setattr(cli, "_run_into", loop_interrupted)
    assert cli.main(["run", str(_short(tmp_path)), "--out", str(out)]) == cli.EXIT_INTERRUPTED
    assert (out / "report.md").read_text() == "the complete run\n"
    assert (tmp_path / "out.incomplete" / "report.md").read_text() == "interrupted at t = 1 s\n"

    def terminated(scenario, scheme, stage):
        (stage / "hybrid.npz").write_bytes(b"rows so far")
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler interrupts this
        raise AssertionError("SIGTERM did not end the command")

    monkeypatch.setattr(cli, "_run_into", terminated)
    before = signal.getsignal(signal.SIGTERM)
    assert cli.main(["run", str(_short(tmp_path)), "--out", str(out)]) == cli.EXIT_INTERRUPTED
    assert signal.getsignal(signal.SIGTERM) is before  # main restores the handler it found
    assert (out / "report.md").read_text() == "the complete run\n"
    assert (tmp_path / "out.incomplete" / "hybrid.npz").exists()
    assert "what was computed is saved in" in capsys.readouterr().err


def test_a_full_disk_names_the_file_and_keeps_the_previous_folder(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    _complete_folder(out)
    from flexspace import simulation

    def full(self, path):
        with outputs.atomic_path(Path(path).with_suffix(".npz")):
            raise OSError(errno.ENOSPC, "No space left on device")  # as write() raises it: no file named

    monkeypatch.setattr(simulation.Result, "save", full)
    assert cli.main(["run", str(_short(tmp_path)), "--out", str(out), "--scheme", "computed_torque"]) == 2
    err = capsys.readouterr().err
    assert re.search(r"flexspace: error: \S+computed_torque\.npz: No space left on device", err), err
    assert (out / "report.md").read_text() == "the complete run\n"


def test_figures_are_written_atomically(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    path = tmp_path / "f.png"
    path.write_bytes(b"the previous figure")
    fig = plt.figure()

    def torn(self, fname, **kw):
        Path(fname).write_bytes(b"\x89PNG half")
        raise KeyboardInterrupt

    monkeypatch.setattr(Figure, "savefig", torn)
    with pytest.raises(KeyboardInterrupt):
        outputs.save_figure(fig, path, dpi=50)
    plt.close(fig)
    assert path.read_bytes() == b"the previous figure" and not list(tmp_path.glob(".f.png*"))


def test_results_folders_follow_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        _complete_folder(tmp_path / "out")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == 0o755


def test_design_refuses_an_out_of_foreign_files_and_is_staged(tmp_path, capsys, monkeypatch):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("not flexspace's")
    assert cli.main(["design", "bundled:flight", "--out", str(foreign)]) == 2
    assert "holds files that flexspace did not write" in capsys.readouterr().err
    assert (foreign / "notes.txt").exists()
    # An interrupted design over a complete one: the complete one stays whole.
    out = tmp_path / "design"
    with outputs.results_folder(out, "design") as stage:
        for name in ("scenario.toml", "controller.cfg", "design.json"):
            (stage / name).write_text("design at 1 ms\n")
    from flexspace import flight

    def interrupted(scenario, document, stage, check_plant=True):
        (Path(stage) / "scenario.toml").write_text("design at 2 ms\n")
        raise KeyboardInterrupt

    monkeypatch.setattr(flight, "write_design", interrupted)
    assert cli.main(["design", "bundled:flight", "--out", str(out), "--period", "0.002"]) == cli.EXIT_INTERRUPTED
    assert all((out / n).read_text() == "design at 1 ms\n" for n in ("scenario.toml", "controller.cfg", "design.json"))


# --------------------------------------------------------------------------------------------
# Readers: regular files only, bounded


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe"
    os.mkfifo(path)
    return path


def test_no_reader_hangs_on_a_fifo(tmp_path, fifo, capsys):
    from flexspace.flight_config import main as seal_main
    from flexspace.simulation import load_result

    with no_hang():
        with pytest.raises(ConfigError, match=r"is a FIFO \(named pipe\), not a regular file"):
            load_scenario(fifo)
        with pytest.raises(ConfigError, match=r"is a FIFO"):
            sw.load_sweep(fifo)
        assert "unreadable" in sw.chunk_problem(fifo, 0, 1, 1)
        assert seal_main(["seal", str(fifo)]) == 1
        with pytest.raises(ValueError, match=r"is a FIFO"):
            load_result(fifo)
        assert cli.main(["animate", str(fifo)]) == 2
        assert "is a FIFO" in capsys.readouterr().err
        # a resume whose fingerprint is a FIFO is refused (and the lock released)
        s = _tiny_sweep(tmp_path)
        out = tmp_path / "o"
        sw.execute(s, out, threads=1)
        (out / "fingerprint.json").unlink()
        os.mkfifo(out / "fingerprint.json")
        with pytest.raises(ConfigError, match=r"fingerprint\.json: unreadable"):
            sw.execute(s, out, threads=1, resume=True)
        assert not (out / ".lock").exists()


def test_no_reader_reads_dev_zero_or_an_oversized_file(tmp_path):
    from flexspace.guards import TEXT_LIMIT, read_regular_bytes

    with no_hang():
        with pytest.raises(ConfigError, match=r"/dev/zero: is a character device"):
            load_scenario("/dev/zero")
        with pytest.raises(ConfigError, match=r"/dev/zero: is a character device"):
            sw.load_sweep("/dev/zero")
        assert "character device" in sw.chunk_problem(Path("/dev/zero"), 0, 1, 1)
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(TEXT_LIMIT + 1)  # sparse: nothing written, nothing read
    with pytest.raises(ConfigError, match=r"more than a scenario file can be"):
        load_scenario(big)
    with pytest.raises(ValueError, match="more than"):
        read_regular_bytes(big, "test file")


# --------------------------------------------------------------------------------------------
# Design keys and CLI options out of range


@pytest.mark.parametrize("command", ["design", "run"])
def test_design_keys_out_of_range_are_refused_naming_the_key(tmp_path, capsys, command):
    args = [command, "bundled:flight", "--out", str(tmp_path / "o"), "--set", "flight.bandwidth=1e308"]
    assert cli.main(args) == 2
    assert "[flight].bandwidth = 1e+308 rad/s is not below the Nyquist rate" in capsys.readouterr().err


def test_lqr_weights_that_overflow_are_refused_naming_the_keys():
    from flexspace.flight import weights_for

    settings = load_scenario("bundled:flight").flight
    with pytest.raises(ConfigError, match=r"\[flight\] bandwidth = 1e\+60 rad/s .* overflow"):
        weights_for(1e60, settings)


def test_animate_refuses_torn_files_nan_states_and_absurd_frame_rates(tmp_path, capsys):
    good = {"t": np.linspace(0, 1, 11), "q": np.zeros((11, 5))}
    np.savez(tmp_path / "r.npz", **good)
    torn = tmp_path / "torn.npz"
    torn.write_bytes((tmp_path / "r.npz").read_bytes()[:-40])
    assert cli.main(["animate", str(torn)]) == 2
    assert "or a torn one" in capsys.readouterr().err
    q = good["q"].copy()
    q[4, 1] = np.nan
    np.savez(tmp_path / "nan.npz", t=good["t"], q=q)
    assert cli.main(["animate", str(tmp_path / "nan.npz")]) == 2
    assert "not finite from sample 4" in capsys.readouterr().err
    assert cli.main(["animate", str(tmp_path / "r.npz"), "--fps", "1000000"]) == 2
    assert "--fps 1000000 is invalid: must be an integer from 1 to 100" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# Python API: refused instead of silent garbage, tracebacks or unbounded memory


def test_plant_api_refuses_strings_and_unbounded_sizes():
    from flexspace.plant import Plant

    p = Plant()
    q = np.array([0.1, 1.5, -0.5, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"dt = '1e-3' is invalid: must be a number"):
        p.rollout(q, np.zeros(5), np.zeros(3), steps=3, dt="1e-3")
    with pytest.raises(ValueError, match=r"points = 1000000000 is invalid: must be from 2 to 100000"):
        p.link_shape(q, points=10**9)


def test_plant_step_refuses_aliased_states():
    from flexspace.plant import Plant

    p = Plant()
    q = np.array([0.1, 1.5, -0.5, 0.0, 0.0])
    with pytest.raises(ValueError, match="share memory"):
        p.step(q, q, np.zeros(3), 1e-3)
    s = np.zeros(10)
    with pytest.raises(ValueError, match="share memory"):
        p.step(s[0:5], s[4:9], np.zeros(3), 1e-3)  # overlapping views
    tau = np.zeros(5)
    with pytest.raises(ValueError, match="share memory"):
        p.step(tau, np.zeros(5), tau[:3], 1e-3)
    a, b = q.copy(), np.zeros(5)
    p.step(a, b, np.ones(3), 1e-3)  # arrays of their own still step
    assert np.all(np.isfinite(a)) and not np.array_equal(b, np.zeros(5))


def test_controller_step_into_refuses_a_list_and_keeps_its_state():
    ctl = _core.Controller(_core.ControllerConfig(), 2)
    before = ctl.packed_state.copy()
    q = np.array([0.1, 1.5, -0.5, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"tau_out must be a writable float64 numpy array .* got list"):
        ctl.step_into([0.0, 0.0, 0.0], 0.0, q, np.zeros(5), np.zeros(3), 1e-3)
    np.testing.assert_array_equal(ctl.packed_state, before)


def test_packed_sample_counter_must_be_a_whole_number():
    ctl = _core.Controller(_core.ControllerConfig(), 2)
    v = ctl.packed_state.copy()
    at = 27  # after e_h, e_h', xi, d_hat, rate_prev, acc_prev, tau_prev, blend_e0, blend_ed0 (no RBF)
    for bad in (1e300, -1.0, 2.5):
        v[at] = bad
        with pytest.raises(ValueError, match=r"the sample counter\) must be a whole number"):
            ctl.packed_state = v
    v[at] = 7.0
    ctl.packed_state = v
    assert ctl.packed_state[at] == 7.0


def test_one_closed_loop_is_refused_to_a_second_thread():
    sim = _core.SimulationConfig()
    sim.duration = 1000.0  # a second or more of C++ stepping
    sim.record_every = 1000
    loop = _core.ClosedLoop(_core.PlantParamsCpp(), _core.ControllerConfig(), sim)
    q0, qd0 = np.array([0.1, 1.5, -0.5, 0.0, 0.0]), np.zeros(5)
    result = {}
    worker = threading.Thread(target=lambda: result.setdefault("out", loop.run(q0, qd0)))
    worker.start()
    running = None
    deadline = time.monotonic() + 60
    while running is None and worker.is_alive() and time.monotonic() < deadline:
        try:
            loop.record()  # refused only while the other thread's run holds the loop
        except RuntimeError as exc:
            running = str(exc)
        time.sleep(0.001)
    assert running is not None and "ClosedLoop.record: this object is running a call in another thread" in running
    with pytest.raises(RuntimeError, match=r"ClosedLoop\.run: this object is running a call in another thread"):
        loop.run(q0, qd0)
    worker.join()
    out = result["out"]
    assert out["status"] == "" and out["t"].size == loop.total_steps // 1000 + 1  # the first run is whole


def test_one_plant_is_refused_to_a_second_thread_while_it_rolls_out():
    from flexspace.plant import Plant

    p = Plant()
    q0 = np.array([0.1, 1.5, -0.5, 0.0, 0.0])
    result = {}
    worker = threading.Thread(
        target=lambda: result.setdefault("r", p.rollout(q0, np.zeros(5), np.ones(3), steps=200_000, dt=1e-5))
    )
    worker.start()
    refused = None
    deadline = time.monotonic() + 60
    while refused is None and worker.is_alive() and time.monotonic() < deadline:
        try:
            p.step(q0.copy(), np.zeros(5), np.zeros(3), 1e-3)  # shares the rollout's workspace
        except RuntimeError as exc:
            refused = str(exc)
        time.sleep(0.001)
    worker.join()
    assert refused is not None and "Plant.step: this object is running a call in another thread" in refused
    assert result["r"].ok and result["r"].q.shape == (200_001, 5)


def test_closed_loop_refuses_a_record_no_machine_holds():
    sim = _core.SimulationConfig()
    sim.duration = 1e6  # 1e9 steps at 1 ms, every one recorded
    with pytest.raises(ValueError, match=r"record_every = 1: recording .* GiB \(at most 8 GiB\)"):
        _core.ClosedLoop(_core.PlantParamsCpp(), _core.ControllerConfig(), sim)


def test_sensor_settings_that_measure_nothing_are_refused():
    with pytest.raises(ConfigError, match=r"quantization_angle = 1e\+300 rad must be below pi"):
        scenario_from_mapping({"simulation": {"quantization_angle": 1e300}})
    with pytest.raises(ConfigError, match=r"noise_rate_std = 1e\+300 must be below max_abs_state"):
        scenario_from_mapping({"simulation": {"noise_rate_std": 1e300}})
    sim = _core.SimulationConfig()
    sim.quantization_angle = 1e300
    with pytest.raises(ValueError, match=r"quantization_angle = 1e\+300 must be below pi"):
        _core.ClosedLoop(_core.PlantParamsCpp(), _core.ControllerConfig(), sim)


@pytest.mark.parametrize("window", [{"t_settle": math.nan}, {"t_late": -1.0}, {"t_settle": math.inf}])
def test_run_batch_refuses_metric_windows_that_are_not_times(window):
    with pytest.raises(ValueError, match=r"must be a finite time >= 0"):
        _core.run_batch([], **window)


def test_an_animation_that_fails_while_saving_keeps_the_previous_gif(tmp_path, monkeypatch):
    import matplotlib.animation
    from flexspace.animation import animate

    signals = {"t": np.linspace(0, 0.2, 5), "q": np.zeros((5, 5))}
    out = tmp_path / "arm.gif"
    animate(signals, {}, out, fps=10)
    before = out.read_bytes()
    assert before[:6] in (b"GIF87a", b"GIF89a")

    def broken_finish(self):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(matplotlib.animation.PillowWriter, "finish", broken_finish)
    with pytest.raises(OSError):
        animate(signals, {}, out, fps=10)
    assert out.read_bytes() == before  # the old GIF, whole
    assert [p.name for p in tmp_path.iterdir()] == ["arm.gif"]  # no temporary left behind

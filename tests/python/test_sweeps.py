"""Sweeps: deterministic tables whichever executor and chunking, resumable after a kill, failed
runs recorded rather than fatal, and sweep files validated by key."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from flexspace import sweep as sw
from flexspace.config import ConfigError

SWEEP = """
schemes = ["computed_torque", "hybrid"]
runs = {runs}
seed = 11
chunk_size = {chunk}
t_settle = 0.2
t_late = 0.3
[scenario.simulation]
duration = {duration}
[scenario.rbf]
inputs = ["theta", "theta_rate", "eta", "eta_rate"]
scale = {{ eta = 0.03, eta_rate = 3.0 }}
width = 4.0
gamma = 300.0
[parameters.link1_mass]
target = "plant.m1"
distribution = "uniform"
low = 0.9
high = 1.1
relative = true
[parameters.stiffness]
target = "plant.EI"
distribution = "loguniform"
low = 36.0
high = 44.0
"""


def _sweep(tmp_path, runs=6, chunk=2, duration=0.4, name="s.toml"):
    path = tmp_path / name
    path.write_text(SWEEP.format(runs=runs, chunk=chunk, duration=duration))
    return sw.load_sweep(path)


def _same(a, b):
    assert a.keys() == b.keys()
    assert np.all(a["wall_time_s"][~a["diverged"]] > 0.0)
    for k in a:
        if k == "wall_time_s":  # a measurement of the C++ loop, not a result
            continue
        if a[k].dtype == object:
            assert list(a[k]) == list(b[k]), k
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_draws_are_seeded_and_independent_of_chunking(tmp_path):
    a = sw.draw(_sweep(tmp_path, chunk=2))
    b = sw.draw(_sweep(tmp_path, chunk=5))
    assert a[0] == ["link1_mass", "stiffness"]
    np.testing.assert_array_equal(a[1], b[1])
    assert np.all((a[1][:, 0] >= 1.8) & (a[1][:, 0] <= 2.2))  # relative to m1 = 2
    assert np.all((a[1][:, 1] >= 36.0) & (a[1][:, 1] <= 44.0))


def test_table_is_the_same_for_threads_chunking_and_dask(tmp_path):
    pytest.importorskip("dask.distributed")
    s2 = _sweep(tmp_path, chunk=2)
    one = sw.execute(s2, tmp_path / "a", threads=1)
    two = sw.execute(s2, tmp_path / "b", threads=2)
    chunked = sw.execute(_sweep(tmp_path, chunk=3, name="c.toml"), tmp_path / "c", threads=2)
    dask = sw.execute(s2, tmp_path / "d", executor="dask")
    for other in (two, chunked, dask):
        _same(one, other)
    assert len(one["run"]) == 12 and set(one["scheme"]) == {"computed_torque", "hybrid"}
    assert (tmp_path / "a" / "results.csv").exists() and (tmp_path / "a" / "sweep.toml").exists()
    assert np.all(one["t_stop"] == pytest.approx(0.4))


def test_resume_after_interruption_gives_the_uninterrupted_table(tmp_path):
    s = _sweep(tmp_path, chunk=2)
    full = sw.execute(s, tmp_path / "full", threads=2)
    part = sw.execute(s, tmp_path / "part", threads=2, stop_after=1)
    assert len(part["run"]) == 4 and not (tmp_path / "part" / "results.csv").exists()
    resumed = sw.execute(s, tmp_path / "part", threads=2, resume=True)
    _same(full, resumed)


def test_killed_cli_sweep_resumes_to_the_same_table(tmp_path):
    path = tmp_path / "k.toml"
    path.write_text(SWEEP.format(runs=12, chunk=1, duration=1.0))
    cmd = [sys.executable, "-m", "flexspace.cli", "sweep", str(path), "--threads", "1"]
    subprocess.run([*cmd, "--out", str(tmp_path / "ref")], check=True, capture_output=True)
    proc = subprocess.Popen(
        [*cmd, "--out", str(tmp_path / "killed")], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    chunks = tmp_path / "killed" / "chunks"
    deadline = time.time() + 120
    while time.time() < deadline and len(list(chunks.glob("chunk_*.csv"))) < 2:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    written = len(list(chunks.glob("chunk_*.csv")))
    assert 2 <= written < 12, "the kill should land half way"
    subprocess.run([*cmd, "--out", str(tmp_path / "killed"), "--resume"], check=True, capture_output=True)
    assert not list(chunks.glob("*.tmp*")), "a torn temporary file from the kill must be swept away"
    assert (tmp_path / "killed" / "results.csv").read_text() == (tmp_path / "ref" / "results.csv").read_text()


def test_failed_and_invalid_runs_are_recorded_and_the_sweep_goes_on(tmp_path):
    path = tmp_path / "f.toml"
    path.write_text(
        SWEEP.format(runs=1, chunk=4, duration=0.3).split("[parameters.link1_mass]")[0]
        + """
[parameters.torque_limit]
target = "simulation.max_abs_torque"
distribution = "grid"
values = [1e9, 1e-3]
[parameters.stiffness]
target = "plant.EI"
distribution = "grid"
values = [40.0, -1.0]
"""
    )
    table = sw.execute(sw.load_sweep(path), tmp_path / "o", threads=2)
    assert len(table["run"]) == 8
    status = list(table["status"])
    assert sum(s == "" for s in status) == 2  # (1e9, 40) for both schemes
    assert sum(s.startswith("diverged") for s in status) == 2  # torque limit 1e-3 N m
    assert sum(s.startswith("invalid") and "EI" in s for s in status) == 4  # EI = -1 named
    assert np.all(table["diverged"] == np.array([s != "" for s in status]))


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ("runs = 2", "runs = 0", "runs"),
        ("seed = 11", "seed = 11\nbogus = 1", "bogus"),
        ('schemes = ["computed_torque", "hybrid"]', 'schemes = ["pid"]', "schemes"),
        ("seed = 11", "seed = -4", "seed"),
    ],
)
def test_bad_sweep_files_name_the_key(tmp_path, old, new, needle):
    path = tmp_path / "bad.toml"
    path.write_text(SWEEP.format(runs=2, chunk=1, duration=0.2).replace(old, new))
    with pytest.raises(ConfigError, match=needle):
        sw.load_sweep(path)


@pytest.mark.parametrize(
    ("table", "needle"),
    [
        ({"target": "plant.mass", "distribution": "uniform", "low": 0, "high": 1}, "mass"),
        ({"target": "plant.m1", "distribution": "beta", "low": 0, "high": 1}, "distribution"),
        ({"target": "plant.m1", "distribution": "uniform", "low": 2, "high": 1}, "low"),
        ({"target": "plant.m1", "distribution": "normal", "mean": 2}, "std"),
        ({"target": "initial.theta", "distribution": "uniform", "low": 0, "high": 1}, "index"),
        ({"target": "plant.m1", "distribution": "grid"}, "values"),
        ({"target": "plant.m1", "distribution": "uniform", "low": 0, "high": 1, "lo": 3}, "lo"),
    ],
)
def test_bad_parameters_name_the_problem(table, needle):
    with pytest.raises(ConfigError, match=needle):
        sw.sweep_from_mapping({"scenario": {}, "parameters": {"p": table}})


# --------------------------------------------------------------------------------------------
# One output folder belongs to one sweep


def test_resume_with_another_sweep_is_refused_naming_what_differs(tmp_path):
    out = tmp_path / "o"
    sw.execute(_sweep(tmp_path, runs=2, chunk=1, duration=0.4), out, threads=1, stop_after=1)
    with pytest.raises(ConfigError, match=r"--resume refused: .*differs in: runs"):
        sw.execute(_sweep(tmp_path, runs=3, chunk=1, duration=0.4), out, threads=1, resume=True)
    other_seed = tmp_path / "seed.toml"
    other_seed.write_text(SWEEP.format(runs=2, chunk=1, duration=0.4).replace("seed = 11", "seed = 12"))
    with pytest.raises(ConfigError, match=r"differs in: seed"):
        sw.execute(sw.load_sweep(other_seed), out, threads=1, resume=True)
    with pytest.raises(ConfigError, match=r"differs in: scenario"):
        sw.execute(_sweep(tmp_path, runs=2, chunk=1, duration=0.5), out, threads=1, resume=True)
    # The same sweep resumes, and the folder's sweep.toml was not overwritten by the refused ones.
    sw.execute(_sweep(tmp_path, runs=2, chunk=1, duration=0.4), out, threads=1, resume=True)
    assert "runs = 2" in (out / "sweep.toml").read_text()


def test_a_second_sweep_into_a_locked_folder_is_refused(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    with sw.SweepLock(out):  # a live sweep holds it (the lock records pid, host, start and a token)
        with pytest.raises(ConfigError, match=r"another sweep \(pid \d+ on .*\) is writing into this folder"):
            sw.execute(_sweep(tmp_path, runs=1, chunk=1, duration=0.4), out, threads=1)
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    with sw.SweepLock(out):  # the same record, but for a process that is gone: a stale lock is taken over
        record = (out / ".lock").read_text()
    (out / ".lock").write_text(record.replace(f'"pid": {os.getpid()}', f'"pid": {dead.pid}'))
    sw.execute(_sweep(tmp_path, runs=1, chunk=1, duration=0.4), out, threads=1)
    assert not (out / ".lock").exists()


def _damage(kind: str, text: str) -> str:
    lines = text.splitlines(keepends=True)
    return {
        "row_cut": "".join(lines[:-2] + lines[-1:]),  # a whole row gone, trailer kept
        "row_duplicated": "".join(lines[:2] + lines[1:]),
        "empty": "",
        "header_only": lines[0],
        "torn": text[: len(text) // 2],
        "no_trailer": "".join(lines[:-1]),
        "value_changed": text.replace(",0.", ",1.", 1),
    }[kind]


@pytest.mark.parametrize(
    "kind", ["row_cut", "row_duplicated", "empty", "header_only", "torn", "no_trailer", "value_changed"]
)
def test_damaged_chunks_are_named_and_rerun(tmp_path, capsys, kind):
    s = _sweep(tmp_path, runs=4, chunk=2, duration=0.4)
    full = sw.execute(s, tmp_path / "full", threads=1)
    out = tmp_path / "o"
    sw.execute(s, out, threads=1)
    chunk = out / "chunks" / "chunk_00001.csv"
    chunk.write_text(_damage(kind, chunk.read_text()))
    (out / "results.csv").unlink()
    resumed = sw.execute(s, out, threads=1, resume=True)
    assert f"{chunk} is damaged" in capsys.readouterr().err
    _same(full, resumed)
    assert (out / "results.csv").read_text() == (tmp_path / "full" / "results.csv").read_text()


def test_results_csv_is_written_from_whole_chunks_only(tmp_path):
    s = _sweep(tmp_path, runs=4, chunk=2, duration=0.4)
    out = tmp_path / "o"
    sw.execute(s, out, threads=1, stop_after=1)
    assert not (out / "results.csv").exists()


@pytest.mark.parametrize(
    ("old", "new", "needle"),
    [
        ("[parameters.link1_mass]", '[parameters."pay,load"]', r"parameter name 'pay,load' is invalid"),
        ("[parameters.link1_mass]", '[parameters."pay\\nload"]', r"parameter name .* is invalid"),
        ("relative = true", 'relative = "false"', r"relative = 'false' must be true or false"),
        ("t_settle = 0.2", 't_settle = "abc"', r"t_settle = 'abc' must be a finite number"),
        ("t_settle = 0.2", "t_settle = nan", r"t_settle = nan must be a finite number"),
        ("t_settle = 0.2", "t_settle = 5.0", r"t_settle = 5.0 s must lie in \[0, duration"),
        ("runs = 2", "runs = 1e9", r"runs = 1000000000.0 must be a positive integer"),
        ("runs = 2", "runs = 1000000000", r"runs = 1000000000 is too large"),
        ("low = 36.0\nhigh = 44.0", 'distribution = "grid"\nvalues = [[1.0, 2.0]]', r"values\[0\] = \[1.0, 2.0\]"),
        ("seed = 11", "seed = 11\nsuccess_error = -1", "success_error"),
    ],
)
def test_sweep_files_are_validated_up_front(tmp_path, old, new, needle):
    text = SWEEP.format(runs=2, chunk=1, duration=0.4)
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new).replace('distribution = "loguniform"\ndistribution', "distribution"))
    with pytest.raises(ConfigError, match=needle):
        sw.load_sweep(path)


def test_figures_show_runs_that_did_not_complete_and_share_bins(tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.axes import Axes

    s = _sweep(tmp_path, runs=3, chunk=3, duration=0.4)
    table = sw.execute(s, tmp_path / "o", threads=1)
    table["diverged"][0] = True  # as if run 0 (computed torque) had diverged
    table["status"][0] = "diverged: test"
    hists, lines, labels = [], [], []
    real_hist, real_semilogy, real_xlabel = Axes.hist, Axes.semilogy, Axes.set_xlabel
    monkeypatch.setattr(Axes, "hist", lambda ax, x, **kw: hists.append(kw) or real_hist(ax, x, **kw))
    monkeypatch.setattr(Axes, "semilogy", lambda ax, *a, **kw: lines.append((a, kw)) or real_semilogy(ax, *a, **kw))
    monkeypatch.setattr(Axes, "set_xlabel", lambda ax, t, **kw: labels.append(t) or real_xlabel(ax, t, **kw))
    paths = sw.summary_plots(table, s, tmp_path / "o")
    assert all(p.exists() for p in paths)
    # Each histogram panel: one call per scheme, the same bin edges for both.
    per_panel = [hists[i : i + 2] for i in range(0, len(hists), 2)]
    assert len(per_panel) == 6
    for a, b in per_panel:
        np.testing.assert_array_equal(a["bins"], b["bins"])
    assert any("1 not shown" in h["label"] for h in hists)
    # The scatter marks the run that did not complete.
    assert any(kw.get("label", "").startswith("did not complete (1)") for _, kw in lines)
    assert "log10 tracking_error_after0 [rad]" in labels and "log10 peak_torque0 [N m]" in labels
    assert "link1_mass (plant.m1) [kg]" in labels


def test_ctrl_c_during_a_sweep_writes_no_partial_chunk(tmp_path):
    import threading

    s = _sweep(tmp_path, runs=4, chunk=2, duration=2000.0)  # far longer than the 1.5 s before Ctrl-C
    out = tmp_path / "o"
    timer = threading.Timer(1.5, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sw.execute(s, out, threads=2)
    finally:
        timer.cancel()
    bounds = sw.chunk_bounds(s, 4)
    for chunk in (out / "chunks").glob("chunk_*.csv"):  # a chunk on disk is a whole one
        a, b = bounds[int(chunk.stem.split("_")[1])]
        assert sw.chunk_problem(chunk, a, b, 2) == ""
        assert "interrupted" not in chunk.read_text()
    assert not (out / ".lock").exists()
    assert not (out / "results.csv").exists()


@pytest.mark.parametrize(
    ("status_table", "kind"),
    [("torque = 1e-3", "torque_absurd:"), ("tip_deflection = 1e-9", "deflection_absurd:")],
)
def test_success_is_the_control_status(tmp_path, status_table, kind):
    """A completed run whose torque or deflection no real arm survives is not a success."""
    path = tmp_path / "st.toml"
    path.write_text(
        SWEEP.format(runs=2, chunk=2, duration=0.4).replace(
            "[scenario.rbf]", f"[scenario.status]\n{status_table}\n[scenario.rbf]"
        )
    )
    s = sw.load_sweep(path)
    table = sw.execute(s, tmp_path / "o", threads=1)
    assert not table["diverged"].any()
    assert all(str(c).startswith(kind) for c in table["control_status"])
    assert not table["success"].any()
    assert (tmp_path / "o" / "results.csv").read_text().count(kind) == 4
    assert kind.rstrip(":") + " 2" in sw.summarize(table, s)
    # With the scenario's default limits the same runs are judged on their tracking error only.
    ok = sw.execute(_sweep(tmp_path, runs=2, chunk=2, duration=0.4), tmp_path / "ok", threads=1)
    assert np.array_equal(ok["success"], np.array([c == "ok" for c in ok["control_status"]]))
    np.testing.assert_array_less(ok["tip_deflection_max"], 0.5)


def test_auto_step_is_chosen_per_plant_and_timings_are_written(tmp_path):
    # A stiffness sweep on RK4 with dt = "auto": the stiffer plant gets the smaller step
    # (omega_max dt <= 0.5), and timings.csv records integrator, dt and the C++ loop time.
    path = tmp_path / "auto.toml"
    path.write_text(
        SWEEP.format(runs=1, chunk=4, duration=0.4)
        .replace("duration = 0.4", 'duration = 0.4\ndt = "auto"')
        .split("[parameters.link1_mass]")[0]
        + '[parameters.stiffness]\ntarget = "plant.EI"\ndistribution = "grid"\nvalues = [40.0, 400.0]\n'
    )
    table = sw.execute(sw.load_sweep(path), tmp_path / "out", threads=1)
    assert not table["diverged"].any(), table["status"]
    dt = {ei: table["dt"][table["param_stiffness"] == ei][0] for ei in (40.0, 400.0)}
    assert dt[40.0] == pytest.approx(1e-3)  # omega_max = 478 rad/s
    assert dt[400.0] == pytest.approx(1e-3 / 4)  # sqrt(10) x stiffer modes: 1513 rad/s
    timings = sw.read_table(tmp_path / "out" / "timings.csv")
    assert list(timings["integrator"]) == ["rk4"] * len(timings["run"])
    assert np.all(timings["wall_time_s"] > 0.0)
    assert "wall_time_s" not in (tmp_path / "out" / "results.csv").read_text().splitlines()[0]


def test_runs_that_differ_only_in_the_plant_share_the_design_they_would_each_get(tmp_path):
    """The sweep designs each scheme once per nominal model: the C++ configuration every run gets
    is, byte for byte, the one a design of that run alone gives (the plant is not the controller's)."""
    from flexspace import _core
    from flexspace.specs import controller_spec, core_controller_config

    s = _sweep(tmp_path, runs=3)
    _, values = sw.draw(s)
    rows = range(len(s.schemes) * 3)
    items, errors = sw._items(s, values, rows)
    assert errors == [""] * len(items)
    plants = {(it[0].m1, it[0].EI) for it in items}
    assert len(plants) == 3  # three drawn plants, each run under both schemes
    for k, item in zip(rows, items):
        sc = sw.apply_parameters(s.scenario, {p.target: v for p, v in zip(s.parameters, values[k // 2])})
        alone = core_controller_config(controller_spec(sc.with_scheme(s.schemes[k % 2])))
        _core.save_controller_config(item[1], str(tmp_path / "shared.cfg"))
        _core.save_controller_config(alone, str(tmp_path / "alone.cfg"))
        assert (tmp_path / "shared.cfg").read_bytes() == (tmp_path / "alone.cfg").read_bytes()
    # One design per scheme: the items of a scheme hold the same configuration object.
    assert items[0][1] is items[2][1] is items[4][1]
    assert items[1][1] is items[3][1] is items[5][1]


def test_a_sweep_without_schemes_runs_the_scenarios_own_scheme(tmp_path):
    # A sweep of the flight scenario runs the flight design, not the paper's hybrid scheme.
    path = tmp_path / "flight.toml"
    path.write_text(
        'scenario = "bundled:flight"\nruns = 2\n[parameters.payload]\ntarget = "plant.m1"\n'
        'distribution = "uniform"\nlow = 0.9\nhigh = 1.1\nrelative = true\n'
    )
    spec = sw.load_sweep(path)
    assert spec.schemes == ("observer_lqr",)
    assert sw.schemes_text(spec) == "observer_lqr (the scenario's [controller].scheme)"
    given = _sweep(tmp_path)
    assert given.schemes == ("computed_torque", "hybrid")
    assert sw.schemes_text(given) == "computed_torque, hybrid (the sweep file's schemes)"


def test_summary_of_runs_that_never_reached_t_settle_gives_no_numpy_warning():
    # pytest turns warnings into errors: an all-NaN column must not warn.
    nan = np.full(2, np.nan)
    table = {
        "scheme": np.array(["hybrid", "hybrid"], dtype=object),
        "diverged": np.array([True, True]),
        "success": np.array([False, False]),
        "control_status": np.array(["diverged: x", "diverged: x"], dtype=object),
        **{f"tracking_error_after{i}": nan for i in range(3)},
    }
    text = sw.summarize(table, sw.Sweep(scenario=sw.load_scenario("bundled:paper"), parameters=()))
    assert "| hybrid | 2 | 0 | 0 (0.0 %) | diverged 2 | nan, nan, nan |" in text


def test_the_table_has_the_saturation_and_the_commanded_peak(tmp_path):
    """Per run: the commanded torque peak (before the limit) and the fraction of plant steps at a
    limit; a run saturated over more than 1 % of its steps says so in its control status."""
    path = tmp_path / "sat.toml"
    text = SWEEP.format(runs=2, chunk=2, duration=0.4).replace(
        "[scenario.simulation]\n", "[scenario.simulation]\ntorque_saturation = 2.0\n"
    )
    path.write_text(text)
    table = sw.execute(sw.load_sweep(path), tmp_path / "o", threads=1)
    command = np.column_stack([table[f"peak_torque_command{i}"] for i in range(3)])
    applied = np.column_stack([table[f"peak_torque{i}"] for i in range(3)])
    assert command.shape == (4, 3) and table["saturated_fraction"].shape == (4,)
    assert np.all(applied <= 2.0)
    assert np.all(command.max(axis=1) > 2.0)
    assert np.all((table["saturated_fraction"] > 0.01) & (table["saturated_fraction"] <= 1.0))
    assert all(f"saturated {100 * f:.1f} %" in s for f, s in zip(table["saturated_fraction"], table["control_status"]))
    back = sw.read_table(tmp_path / "o" / "results.csv")
    np.testing.assert_array_equal(back["saturated_fraction"], table["saturated_fraction"])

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
[parameters.payload]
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
    assert a[0] == ["payload", "stiffness"]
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
        SWEEP.format(runs=1, chunk=4, duration=0.3).split("[parameters.payload]")[0]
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


def test_auto_step_is_chosen_per_plant_and_timings_are_written(tmp_path):
    # A stiffness sweep on RK4 with dt = "auto": the stiffer plant gets the smaller step
    # (omega_max dt <= 0.5), and timings.csv records integrator, dt and the C++ loop time.
    path = tmp_path / "auto.toml"
    path.write_text(
        SWEEP.format(runs=1, chunk=4, duration=0.1)
        .replace("duration = 0.1", 'duration = 0.1\ndt = "auto"')
        .split("[parameters.payload]")[0]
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

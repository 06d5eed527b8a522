"""Runs and results that never lose, mix or misread data: metrics of any run length, a results
folder replaced as a whole, atomic writes, one-line OSErrors, plant inputs and outputs that are
refused instead of cast or returned as garbage, and clear `flexspace animate` errors."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest
from flexspace import cli
from flexspace.params import PlantParams
from flexspace.plant import Plant
from flexspace.simulation import compute_metrics
from hypothesis import given, settings
from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
PAPER = ROOT / "python" / "flexspace" / "scenarios" / "paper.toml"


def _signals(n_samples: int, dt: float, n_modes: int = 2) -> dict[str, np.ndarray]:
    t = dt * np.arange(n_samples)
    rng = np.random.default_rng(n_samples)
    nd = 3 + n_modes
    return {
        "t": t,
        "q": rng.normal(size=(n_samples, nd)),
        "qd": rng.normal(size=(n_samples, nd)),
        "e": rng.normal(size=(n_samples, 3)),
        "tau": rng.normal(size=(n_samples, 3)),
    }


@settings(max_examples=60, deadline=None)
@given(n=st.integers(0, 300), dt=st.sampled_from([1e-3, 0.01, 0.05, 0.5]))
def test_metrics_work_for_any_run_length(n, dt):
    s = _signals(n, dt)
    m = compute_metrics(s)
    t = s["t"]
    # Vibration counts only samples whose whole 0.1 s averaging window lies inside the run.
    inside = (t >= t[0] + 0.05) & (t <= t[-1] - 0.05) if n else t >= 0
    for key, mask, width in (
        ("tracking_error_after", t >= 4.0, 3),
        ("deflection_late", t >= 7.0, 2),
        ("vibration_late", (t >= 7.0) & inside, 2),
        ("vibration_early", (t <= 1.0) & inside, 2),
        ("peak_torque", t >= 0.0, 3),
        ("tracking_error_rms_after", t >= 4.0, 3),
    ):
        v = m[key]
        assert isinstance(v, np.ndarray) and v.shape == (width,), key
        # NaN exactly when the window is empty, finite otherwise.
        assert np.all(np.isnan(v)) if not mask.any() else np.all(np.isfinite(v)), (key, n, dt)
    if n:
        np.testing.assert_array_equal(m["peak_torque"], np.abs(s["tau"]).max(axis=0))
    assert np.isnan(m["energy_used"]) == (n < 2)
    assert np.isnan(m["t_end"]) == (n == 0)


def _short_scenario(tmp_path: Path, duration: float) -> Path:
    text = PAPER.read_text().replace("duration = 8.0", f"duration = {duration}")
    path = tmp_path / "short.toml"
    path.write_text(text)
    return path


def test_short_run_writes_its_report_and_replaces_the_previous_folder(tmp_path):
    out = tmp_path / "out"
    # 0.05 s never reaches t_settle: complete but unverified (exit 3), and still a whole folder
    assert cli.main(["run", str(_short_scenario(tmp_path, 0.05)), "--out", str(out), "--scheme", "hybrid"]) == 3
    report = (out / "report.md").read_text()
    assert "n/a" in report  # the empty windows (t >= 4 s) are said to be empty
    (out / "hybrid_stale.png").write_bytes(b"")  # as if an earlier run had left it (it is flexspace's folder)
    assert cli.main(["run", str(_short_scenario(tmp_path, 0.05)), "--out", str(out), "--scheme", "rbf"]) == 3
    names = {p.name for p in out.iterdir()}
    assert "rbf.npz" in names and "report.md" in names
    assert not any(n.startswith("hybrid") for n in names), names  # nothing of the previous run
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]  # no staging left behind


def test_out_folder_of_foreign_files_or_a_file_is_refused_in_one_line(tmp_path, capsys):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("precious")
    assert cli.main(["run", str(_short_scenario(tmp_path, 0.05)), "--out", str(foreign)]) == 2
    assert "files that flexspace did not write" in capsys.readouterr().err
    assert (foreign / "thesis.tex").read_text() == "precious"
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    assert cli.main(["run", str(_short_scenario(tmp_path, 0.05)), "--out", str(a_file)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(a_file) in err and "Traceback" not in err


def test_unwritable_place_gives_one_line_naming_the_path(tmp_path, capsys):
    if os.geteuid() == 0:  # root writes into read-only folders; /proc refuses everyone
        target = Path("/proc/flexspace-out")
    else:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o500)
        target = ro / "out"
    try:
        assert cli.main(["run", str(_short_scenario(tmp_path, 0.05)), "--out", str(target)]) == 2
    finally:
        if os.geteuid() != 0:
            (tmp_path / "ro").chmod(0o700)
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(target.parent) in err and "Traceback" not in err


def test_save_is_atomic(tmp_path, monkeypatch):
    from flexspace import config
    from flexspace.simulation import run

    result = run(config.load_scenario(_short_scenario(tmp_path, 0.02)), "computed_torque")
    path = result.save(tmp_path / "r.npz")
    before = path.read_bytes()

    def disk_full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savez_compressed", disk_full)
    with pytest.raises(OSError):
        result.save(tmp_path / "r.npz")
    assert path.read_bytes() == before  # the previous file is whole
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


# --------------------------------------------------------------------------------------------
# Plant: inputs refused rather than cast, outputs refused rather than returned as garbage

Q = np.array([0.1, 1.5, -0.5, 0.0, 0.0])


@pytest.mark.parametrize(
    "method,args",
    [
        ("mass_matrix", (Q,)),
        ("bias_forces", (Q, Q)),
        ("forward_dynamics", (Q, Q, np.zeros(3))),
        ("body_positions", (Q,)),
        ("energy", (Q, Q)),
        ("natural_frequencies", (Q,)),
    ],
)
@pytest.mark.parametrize("bad", ["complex", "string", "bool"])
def test_non_real_arrays_are_refused_naming_the_argument(method, args, bad):
    plant = Plant()
    args = list(args)
    args[0] = {"complex": Q + 0j, "string": Q.astype(str), "bool": Q > 0}[bad]
    with pytest.raises(ValueError, match=r"^q has dtype"):
        getattr(plant, method)(*args)


# Every array-in method of the bound C++ class, with its array arguments: the checks live in the
# binding itself, so calling the base class directly (no Python in between) refuses the same.
CORE_METHODS = [
    ("mass_matrix", ("q",)),
    ("bias_forces", ("q", "qd")),
    ("inverse_dynamics", ("q", "qd", "qdd")),
    ("forward_dynamics", ("q", "qd", "tau")),
    ("reduced_dynamics", ("q", "qd")),
    ("kinetic_energy", ("q", "qd")),
    ("potential_energy", ("q",)),
    ("energy", ("q", "qd")),
    ("angular_momentum", ("q", "qd")),
    ("center_of_mass_offset", ("q",)),
    ("body_positions", ("q",)),
    ("flexible_link_points", ("q", "x")),
    ("modal_analysis", ("q",)),
    ("step", ("q", "qd", "tau")),
]


def _core_args(names):
    good = {"q": Q.copy(), "qd": np.full(5, 0.01), "qdd": np.zeros(5), "tau": np.zeros(3), "x": np.array([0.5])}
    args = [good[n] for n in names]
    return args + ([1e-3] if names == ("q", "qd", "tau") and len(names) == 3 else [])


@pytest.mark.parametrize("method,names", CORE_METHODS)
@pytest.mark.parametrize("bad", ["complex", "string array", "bool", "str", "object"])
def test_bound_methods_refuse_non_real_arrays_naming_the_argument(method, names, bad):
    from flexspace import _core

    core = _core.PlantCore(PlantParams.paper().to_cpp())
    for i, name in enumerate(names):
        args = _core_args(names)[: len(names)] + ([1e-3] if method == "step" else [])
        good = args[i]
        args[i] = {
            "complex": good + 0j,
            "string array": good.astype(str),
            "bool": good > 0,
            "str": "0.1",
            "object": np.array(list(good), dtype=object),
        }[bad]
        pattern = rf"^{name} = '0.1' is invalid: must be a float array" if bad == "str" else rf"^{name} has dtype"
        with pytest.raises(ValueError, match=pattern):
            getattr(_core.PlantCore, method)(core, *args)


@pytest.mark.parametrize(
    "convert",
    [
        lambda a: a.tolist(),  # a list
        lambda a: a.astype(np.float32).astype(np.float64)[::1],  # float64 again (exact for these values)
        lambda a: np.repeat(a, 2)[::2],  # a strided view: not contiguous
        lambda a: a.astype(">f8"),  # big-endian
    ],
    ids=["list", "float64", "strided", "big-endian"],
)
def test_converted_arguments_give_the_same_result_as_float64_vectors(convert):
    plant = Plant()
    q = np.array([0.125, 1.5, -0.5, 0.0078125, -0.00390625])
    qd = np.array([0.25, -0.5, 0.125, 0.0625, -0.03125])
    tau = np.array([0.0, 0.5, -0.25])
    expect = plant.forward_dynamics(q, qd, tau)
    got = plant.forward_dynamics(convert(q), convert(qd), convert(tau))
    assert np.array_equal(got, expect)
    assert np.array_equal(plant.mass_matrix(convert(q)), plant.mass_matrix(q))


def test_integer_arguments_are_converted_not_refused():
    plant = Plant()
    q, tau = np.array([0, 1, -1, 0, 0]), np.array([0, 1, 0])
    assert np.array_equal(plant.forward_dynamics(q, q, tau), plant.forward_dynamics(q * 1.0, q * 1.0, tau * 1.0))


def test_in_place_step_refuses_what_it_could_not_update():
    plant = Plant()
    q, qd, tau = Q.copy(), np.zeros(5), np.zeros(3)
    frozen = Q.copy()
    frozen.flags.writeable = False
    with pytest.raises(ValueError, match=r"^q must be a writable, contiguous float64 array of shape \(5,\)"):
        plant.step(frozen, qd, tau, 1e-3)
    with pytest.raises(
        ValueError, match=r"^qd must be a numpy float64 array of shape \(5,\) \(it is updated in place\)"
    ):
        plant.step(q, [0.0] * 5, tau, 1e-3)
    with pytest.raises(ValueError, match=r"^q has dtype complex128 \(complex\)"):
        plant.step(Q + 0j, qd, tau, 1e-3)
    with pytest.raises(ValueError, match=r"^tau\[1\] = nan is not finite"):
        plant.step(q, qd, np.array([0.0, np.nan, 0.0]), 1e-3)
    with pytest.raises(ValueError, match="share memory"):
        plant.step(q, q, tau, 1e-3)
    assert np.array_equal(q, Q) and np.array_equal(qd, np.zeros(5))  # nothing refused was half-done
    plant.step(q, qd, [0.0, 1.0, 0.0], 1e-3)  # tau is read only: a list will do
    assert qd[1] > 0.0


@pytest.mark.parametrize("method,names", [m for m in CORE_METHODS if m[0] != "step"])
def test_bound_methods_refuse_overflowing_results(method, names):
    from flexspace import _core

    core = _core.PlantCore(PlantParams.paper().to_cpp())
    args = _core_args(names)[: len(names)]
    args[0] = np.full(5, 1e300)
    try:
        out = getattr(_core.PlantCore, method)(core, *args)
    except ValueError as exc:
        assert re.match(rf"Plant\.{method} gives (non-finite values|inf|nan|-inf):", str(exc)), str(exc)
    except RuntimeError as exc:  # the dynamics' own status (a singular or non-finite solve)
        assert f"{method} failed: " in str(exc)
    else:
        values = out.values() if isinstance(out, dict) else out if isinstance(out, tuple) else (out,)
        assert all(np.all(np.isfinite(v)) for v in values)


@settings(max_examples=25, deadline=None)
@given(scale=st.floats(1e150, 1e308))
def test_out_of_range_states_give_errors_not_garbage(scale):
    plant = Plant()
    q = np.full(5, scale)
    for call in (
        lambda: plant.natural_frequencies(q),
        lambda: plant.body_positions(q),
        lambda: plant.link_shape(q),
    ):
        try:
            out = call()
        except ValueError as exc:
            assert "non-finite" in str(exc)
        else:
            values = out.values() if isinstance(out, dict) else [out]
            assert all(np.all(np.isfinite(v)) for v in values)


def test_huge_plant_parameters_are_value_errors():
    with pytest.raises(ValueError, match=r"PlantParams.m0 = .* too large"):
        PlantParams(m0=10**400)
    with pytest.raises(ValueError, match=r"damping_ratio\[1\]"):
        PlantParams(damping_ratio=(0.0, 10**400))
    with pytest.raises(ValueError, match="non-finite"):
        Plant(PlantParams(l2=1e300)).natural_frequencies(Q)


def test_rollout_size_is_checked_before_allocating():
    plant = Plant()
    with pytest.raises(ValueError, match="steps = 2147483647 is invalid"):
        plant.rollout(Q, np.zeros(5), np.zeros(3), 2**31 - 1, 1e-3)
    with pytest.raises(ValueError, match="GiB"):
        plant.rollout(Q, np.zeros(5), np.zeros(3), 2**30, 1e-3)


# --------------------------------------------------------------------------------------------
# flexspace animate


@pytest.mark.parametrize(
    "extra,message",
    [
        (["--fps", "0"], "--fps 0 is invalid"),
        (["--duration", "-1"], "--duration -1.0 is invalid"),
        (["--exaggerate", "nan"], "--exaggerate nan is invalid"),
    ],
)
def test_animate_refuses_bad_options(tmp_path, capsys, extra, message):
    np.savez(tmp_path / "r.npz", t=np.zeros(2), q=np.zeros((2, 5)))
    assert cli.main(["animate", str(tmp_path / "r.npz"), *extra]) == 2
    assert message in capsys.readouterr().err


def test_animate_refuses_files_that_are_not_results(tmp_path, capsys):
    assert cli.main(["animate", str(PAPER)]) == 2
    err = capsys.readouterr().err
    assert "not a result file" in err and "allow_pickle" not in err
    np.savez(tmp_path / "noq.npz", t=np.zeros(2))
    assert cli.main(["animate", str(tmp_path / "noq.npz")]) == 2
    assert "has no q signal" in capsys.readouterr().err


# --------------------------------------------------------------------------------------------
# Scenario files


@pytest.mark.parametrize(
    "text,needle",
    [
        ("", "is empty (or only comments)"),
        ("# only a comment\n\n", "is empty (or only comments)"),
        ('name = "x"\n', "lacks a [plant] table"),
        ("[plant]\nm0 = 40.0\n", "lacks name = ..."),
    ],
)
def test_a_scenario_file_must_name_itself_and_its_plant(tmp_path, text, needle):
    from flexspace.config import ConfigError, load_scenario

    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf"s\.toml: {re.escape(needle)}"):
        load_scenario(path)


def test_deep_nesting_and_non_utf8_name_the_file(tmp_path):
    from flexspace.config import ConfigError, load_scenario

    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    with pytest.raises(ConfigError, match=r"deep\.toml: .*nested too deeply"):
        load_scenario(deep)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b'name = "x"\n\xff\xfe\x00garbage')
    with pytest.raises(ConfigError, match=r"bin\.toml: not a UTF-8 text file \(byte 0xff at offset 11\)"):
        load_scenario(binary)


@pytest.mark.parametrize(
    "sim,needle",
    [
        ({"duration": 0.01, "dt": 0.02}, "dt = 0.02 s is longer than duration = 0.01 s"),
        ({"duration": 0.01, "dt": 1e-3, "control_period": 0.02}, "control_period = 0.02 s is longer than duration"),
        ({"duration": 8.0, "dt": 1e-3, "record_every": 1000000000}, "record_every = 1000000000 records every"),
    ],
)
def test_simulation_settings_that_cannot_give_a_signal_are_refused(sim, needle):
    from flexspace.config import ConfigError, scenario_from_mapping

    with pytest.raises(ConfigError, match=re.escape(needle)):
        scenario_from_mapping({"simulation": sim})


def test_a_record_interval_too_long_for_the_automatic_step_is_refused_when_the_step_is_chosen():
    from flexspace.config import ConfigError, scenario_from_mapping
    from flexspace.simulation import run

    sc = scenario_from_mapping({"simulation": {"duration": 8.0, "record_every": 1000000000}})  # dt = "auto"
    with pytest.raises(ConfigError, match=re.escape("record_every = 1000000000 records every")):
        run(sc, "computed_torque")


def test_huge_durations_are_refused_up_front_suggesting_record_every():
    from flexspace.config import scenario_from_mapping
    from flexspace.simulation import run

    with pytest.raises(ValueError, match=r"would record .* GiB .*set record_every >= \d+"):
        run(scenario_from_mapping({"simulation": {"duration": 900000.0}}))


@pytest.mark.parametrize("kp", [1.0, 1e3, 1e6, 1e9, 1e12])
def test_large_gains_get_a_true_lyapunov_solution(kp):
    from flexspace.design import lyapunov_matrix, tracking_error_matrix

    P = lyapunov_matrix([kp] * 3, [3.0] * 3, 50.0)
    A = tracking_error_matrix([kp] * 3, [3.0] * 3)
    assert np.linalg.eigvalsh(P)[0] > 0
    residual = P @ A + A.T @ P + 50.0 * np.eye(6)
    assert np.abs(residual).max() <= 1e-9 * np.abs(P @ A).max()


# --------------------------------------------------------------------------------------------
# Ctrl-C


def test_ctrl_c_stops_the_cpp_loop_keeps_the_rows_and_exits_non_zero(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    text = PAPER.read_text().replace("duration = 8.0", "duration = 20000.0\nrecord_every = 1000")
    scenario = tmp_path / "long.toml"
    scenario.write_text(text)
    out = tmp_path / "out"
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "flexspace.cli", "run", str(scenario), "--out", str(out), "--scheme", "computed_torque"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    # The staging folder appears just before the run starts; then the C++ loop holds the process.
    while not list(tmp_path.glob(".out.new-*")) and proc.poll() is None and time.monotonic() - t0 < 60:
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == cli.EXIT_INTERRUPTED, (stdout, stderr)
    from flexspace.simulation import load_result

    signals, meta = load_result(out / "computed_torque.npz")
    assert meta["status"].startswith("interrupted")
    assert 0 < meta["t_stop"] < 20000.0 and signals["t"][-1] == pytest.approx(meta["t_stop"])
    assert (out / "report.md").exists() and "interrupted" in (out / "report.md").read_text()


def test_out_must_be_a_folder_of_its_own(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["run", str(_short_scenario(tmp_path, 0.05)), "--out", "."]) == 2
    assert "is the current folder" in capsys.readouterr().err

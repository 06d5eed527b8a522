"""The controller configuration file written in Python (flexspace.flight_config) and read by the
C++ library (flexspace::load_controller_config), through the small C++ tool
``flexspace_config_check`` (tests/cpp): it loads the file, builds the Controller, takes one step
at the paper's initial state and prints ``ok <summary> tau0=(...)`` with 17 significant digits.

The tool ships in the package (flexspace/_bin/, beside the compiled module), so a plain
`pip install ".[test]"` runs these tests. FLEXSPACE_CONFIG_CHECK names another build of it (CI
points it at the C++ test build); without any, the cross-language tests are skipped.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from flexspace import _core

pytestmark = pytest.mark.skipif(not hasattr(_core, "ControllerConfig"), reason="the extension has no controller layer")

ROOT = Path(__file__).resolve().parents[2]


def _find_tool() -> Path | None:
    env = os.environ.get("FLEXSPACE_CONFIG_CHECK")
    if env:
        p = Path(env)
        return p if p.is_file() and os.access(p, os.X_OK) else None
    from flexspace import _core

    shipped = Path(_core.__file__).parent / "_bin" / "flexspace_config_check"
    candidates = [shipped] if shipped.is_file() else []
    candidates += sorted(
        (ROOT / "build").glob("*/tests/cpp/flexspace_config_check"), key=lambda p: p.stat().st_mtime, reverse=True
    )
    return next((p for p in candidates if os.access(p, os.X_OK)), None)


TOOL = _find_tool()
needs_tool = pytest.mark.skipif(
    TOOL is None, reason="flexspace_config_check is not installed (flexspace/_bin) nor named by FLEXSPACE_CONFIG_CHECK"
)


def _check(path: Path, resave: Path | None = None) -> subprocess.CompletedProcess[str]:
    assert TOOL is not None
    args = [str(TOOL), str(path)] + ([str(resave)] if resave is not None else [])
    return subprocess.run(args, capture_output=True, text=True, timeout=60, check=False)


def _paper_config(scheme: str = "hybrid"):
    from flexspace import config, specs

    scenario = config.Scenario().with_scheme(scheme)
    spec = specs.controller_spec(scenario)
    return specs.core_controller_config(spec), spec


def _tau_at_initial_state(cfg) -> np.ndarray:
    n = cfg.nominal.params.n_modes
    controller = _core.Controller(cfg, n)
    q = np.zeros(3 + n)
    q[:3] = (0.1, 1.5, -0.5)
    return np.asarray(controller.step(0.0, q, np.zeros(3 + n), np.zeros(3), 1e-3))


def _parse_tau(stdout: str) -> np.ndarray:
    m = re.search(r"tau0=\(([^)]*)\)", stdout)
    assert m, stdout
    return np.array([float(x) for x in m.group(1).split(",")])


# --------------------------------------------------------------------------------------------
# Pure Python


def test_text_has_every_key_and_round_trips_floats():
    from flexspace.flight_config import FORMAT, controller_config_text

    cfg, _ = _paper_config()
    text = controller_config_text(cfg)
    assert f"format = {FORMAT}" in text
    keys = {line.split("=", 1)[0].strip() for line in text.splitlines() if "=" in line and not line.startswith("#")}
    for key in ("kp", "kv", "use_rbf", "rbf.centres", "rbf.widths", "rbf.P", "hybrid.K_F", "nominal.m0", "trajectory"):
        assert key in keys
    # K_F: 3 rows of 2n + 6 numbers that read back exactly.
    joined = text.replace("\\\n", " ")
    kf_line = next(line for line in joined.splitlines() if line.startswith("hybrid.K_F"))
    values = np.array([float(v) for v in kf_line.split("=", 1)[1].split()])
    np.testing.assert_array_equal(values, np.asarray(cfg.hybrid.K_F).ravel())


def test_any_trajectory_kind_is_written_from_the_core_object(tmp_path):
    # The binding exposes every kind's specification, so the writer needs no extra argument.
    from flexspace.flight_config import write_controller_config

    cfg, _ = _paper_config()
    cfg.trajectory = _core.DesiredTrajectory.quintic(np.zeros(3), np.ones(3), 0.5, 2.0)
    write_controller_config(cfg, tmp_path / "x.cfg")
    text = (tmp_path / "x.cfg").read_text()
    assert "quintic" in text


def test_file_is_framed_by_header_and_checksummed_end_marker():
    from flexspace.flight_config import END_PREFIX, FORMAT, fnv1a64, seal

    assert fnv1a64(b"") == 0xCBF29CE484222325  # FNV-1a 64 published test vectors
    assert fnv1a64(b"a") == 0xAF63DC4C8601EC8C
    assert fnv1a64(b"foobar") == 0x85944171F73967E8
    cfg, _ = _paper_config()
    from flexspace.flight_config import controller_config_text

    text = controller_config_text(cfg)
    lines = text.splitlines(keepends=True)
    assert lines[0] == f"format = {FORMAT}\n"
    assert lines[-1].startswith(END_PREFIX)
    content = "".join(lines[:-1])
    assert lines[-1] == f"{END_PREFIX}{fnv1a64(content.encode()):016x}\n"
    assert seal(text) == text  # resealing an intact file changes nothing


def test_a_mismatched_trajectory_spec_is_refused():
    from flexspace import config
    from flexspace.flight_config import controller_config_text

    cfg, _ = _paper_config("computed_torque")
    cfg.trajectory = _core.DesiredTrajectory.quintic(np.zeros(3), np.ones(3), 0.5, 2.0)
    with pytest.raises(ValueError, match="differs from config.trajectory"):
        controller_config_text(cfg, trajectory=config.TrajectoryConfig(kind="paper"))
    # Without a spec the quintic itself is written.
    assert "trajectory = quintic\n" in controller_config_text(cfg)


# --------------------------------------------------------------------------------------------
# Python writes, C++ reads


@needs_tool
@pytest.mark.parametrize("scheme", ["hybrid", "rbf", "computed_torque"])
def test_cpp_loads_python_file_and_computes_the_same_torque(tmp_path, scheme):
    from flexspace.flight_config import write_controller_config

    cfg, _ = _paper_config(scheme)
    path = write_controller_config(cfg, tmp_path / f"{scheme}.cfg")
    result = _check(path)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith("ok "), result.stdout
    assert "n_modes=2" in result.stdout
    assert ("rbf=on(7 nodes x 13 inputs" in result.stdout) == bool(cfg.use_rbf)
    assert ("hybrid=on" in result.stdout) == bool(cfg.hybrid.enabled)
    # The same numbers on both sides: C++ from the file, Python from the object. (The file's
    # numbers are exact; the tolerance only absorbs a different compilation of the extension.)
    np.testing.assert_allclose(_parse_tau(result.stdout), _tau_at_initial_state(cfg), rtol=1e-12, atol=1e-14)


TRAJECTORY_CASES = [
    ("paper", {}),
    (
        "sinusoid",
        {
            "offset": (0.1, 0.2, 0.3),
            "amplitude": (0.0, 0.5, 1 / 3),
            "angular_frequency": (1.0, 2.0, 3.0),
            "phase": (0.0, 0.1, -0.2),
        },
    ),
    ("constant", {"position": (0.0, 1.0 / 7.0, -0.5)}),
    ("quintic", {"start": (0.1, 1.5, -0.5), "goal": (0.0, 2.0, -1.0), "t_start": 0.25, "duration": 3.3}),
    (
        "table",
        {
            "time": (0.0, 0.5, 2.0),
            "table_position": ((0, 1.5, -0.5), (0, 1.6, -0.4), (0, 1.7, -0.3)),
            "table_velocity": ((0, 0, 0), (0, 0.1, 0.1), (0, 0, 0)),
            "table_acceleration": ((0, 0, 0), (0, 0, 0), (0, 0, 0)),
        },
    ),
]


def _trajectory_values(text: str) -> dict[str, list[float] | str]:
    """The trajectory keys of a file: kind and numbers (continuations joined)."""
    out: dict[str, list[float] | str] = {}
    for line in text.replace("\\\n", " ").splitlines():
        key, _, value = line.partition("=")
        key = key.strip()
        if key == "trajectory":
            out[key] = value.strip()
        elif key.startswith("trajectory."):
            out[key] = [float(v) for v in value.split()]
    return out


@needs_tool
@pytest.mark.parametrize("with_spec", [True, False])
@pytest.mark.parametrize("kind,spec", TRAJECTORY_CASES, ids=[k for k, _ in TRAJECTORY_CASES])
def test_every_trajectory_kind_round_trips_between_python_and_cpp(tmp_path, kind, spec, with_spec):
    from flexspace import config, specs
    from flexspace.flight_config import END_PREFIX, seal, write_controller_config

    tc = config.TrajectoryConfig(kind=kind, **spec)
    cfg, _ = _paper_config("computed_torque")
    cfg.trajectory = specs.core_trajectory(tc)
    path = write_controller_config(cfg, tmp_path / f"{kind}.cfg", trajectory=tc if with_spec else None)
    python_text = path.read_text()
    assert f"trajectory = {kind}\n" in python_text
    # Python writes, C++ reads (and writes again).
    resaved = tmp_path / f"{kind}.cpp.cfg"
    result = _check(path, resave=resaved)
    assert result.returncode == 0, result.stderr
    assert f"trajectory={kind} " in result.stdout
    np.testing.assert_allclose(_parse_tau(result.stdout), _tau_at_initial_state(cfg), rtol=1e-12, atol=1e-14)
    # C++ writes: Python computes the same checksum, and the trajectory is the same numbers.
    cpp_text = resaved.read_text()
    assert cpp_text.splitlines()[-1].startswith(END_PREFIX)
    assert seal(cpp_text) == cpp_text
    assert _trajectory_values(cpp_text) == _trajectory_values(python_text)
    again = _check(resaved)
    assert again.returncode == 0, again.stderr
    assert _parse_tau(again.stdout).tolist() == _parse_tau(result.stdout).tolist()


@needs_tool
def test_truncated_or_edited_python_file_is_refused_until_resealed(tmp_path):
    from flexspace.flight_config import main, write_controller_config

    cfg, _ = _paper_config()
    path = write_controller_config(cfg, tmp_path / "h.cfg")
    text = path.read_text()
    lines = text.splitlines(keepends=True)
    for k in (1, len(lines) // 2, len(lines) - 1):  # cut at line boundaries
        cut = tmp_path / f"cut{k}.cfg"
        cut.write_text("".join(lines[:k]))
        result = _check(cut)
        assert result.returncode == 1
        assert "end marker" in result.stderr, result.stderr
    edited = text.replace("kv = 3.0 3.0 3.0", "kv = 3.0 3.5 3.0")
    path.write_text(edited)
    result = _check(path)
    assert result.returncode == 1 and "checksum mismatch" in result.stderr, result.stderr
    assert main(["seal", str(path)]) == 0
    result = _check(path)
    assert result.returncode == 0, result.stderr
    assert "kv=(3,3.5,3)" in result.stdout


@needs_tool
def test_cpp_reports_line_and_key_of_a_bad_file(tmp_path):
    from flexspace.flight_config import controller_config_text, seal

    cfg, _ = _paper_config()
    text = seal(controller_config_text(cfg).replace("kv = 3.0 3.0 3.0", "kv = 3.0 three 3.0"))
    path = tmp_path / "bad.cfg"
    path.write_text(text)
    line = next(i for i, s in enumerate(text.splitlines(), start=1) if s.startswith("kv ="))
    result = _check(path)
    assert result.returncode == 1
    assert f"bad.cfg:{line}: key 'kv': value #2 'three' is not a number" in result.stderr


@needs_tool
def test_shipped_example_matches_the_python_design(tmp_path):
    """examples/hybrid_rbf_n2.cfg is the paper scenario's design (scenarios/paper.toml):
    regenerating it gives the same controller."""
    from flexspace import config, specs
    from flexspace.flight_config import write_controller_config

    shipped = _check(ROOT / "examples" / "hybrid_rbf_n2.cfg")
    assert shipped.returncode == 0, shipped.stderr
    spec = specs.controller_spec(config.load_scenario(ROOT / "python" / "flexspace" / "scenarios" / "paper.toml"))
    fresh = _check(write_controller_config(specs.core_controller_config(spec), tmp_path / "fresh.cfg"))
    assert fresh.returncode == 0, fresh.stderr
    summary = re.compile(r"^ok (.*) tau0=")
    assert summary.match(shipped.stdout).group(1) == summary.match(fresh.stdout).group(1)
    np.testing.assert_allclose(_parse_tau(shipped.stdout), _parse_tau(fresh.stdout), rtol=1e-9, atol=1e-12)


@needs_tool
def test_cpp_loads_a_python_gain_schedule_and_computes_the_same_torque(tmp_path):
    import dataclasses

    from flexspace import config, specs
    from flexspace.flight_config import write_controller_config

    s = config.Scenario().with_scheme("hybrid")
    s = dataclasses.replace(
        s, lqr=dataclasses.replace(s.lqr, schedule_theta1=(1.0, 1.5, 2.0), schedule_theta2=(-1.0, -0.4))
    )
    cfg = specs.core_controller_config(specs.controller_spec(s))
    path = write_controller_config(cfg, tmp_path / "scheduled.cfg")
    assert "hybrid.schedule_theta1" in path.read_text()
    result = _check(path)
    assert result.returncode == 0, result.stderr
    np.testing.assert_allclose(_parse_tau(result.stdout), _tau_at_initial_state(cfg), rtol=1e-12, atol=1e-14)


@needs_tool
def test_cpp_check_steps_at_the_files_own_period(tmp_path):
    # A valid design of another period than 1 ms: the check tool steps it at its period.
    from flexspace.flight_config import write_controller_config

    cfg = _core.load_controller_config(str(ROOT / "examples" / "flight_n2.cfg"))
    n = cfg.nominal.params.n_modes
    o = cfg.observer_lqr
    o.period = 0.002
    K = np.zeros((3, 2 * n + 9))
    for i in range(3):
        K[i, i], K[i, 3 + i], K[i, 6 + n + i] = 200.0, 100.0, 20.0  # xi, e, e': a slow stable rigid loop
    o.set_gain(K)
    cfg.observer_lqr = o
    path = write_controller_config(cfg, tmp_path / "period_2ms.cfg")
    result = _check(path)
    assert result.returncode == 0, result.stderr
    assert "period=0.002" in result.stdout
    assert np.all(np.isfinite(_parse_tau(result.stdout)))


def test_the_safety_layer_is_set_from_python_and_checked_by_the_step():
    cfg = _core.load_controller_config(str(ROOT / "examples" / "flight_n2.cfg"))
    n = cfg.nominal.params.n_modes
    safety = cfg.safety
    assert np.all(np.isinf(safety.torque_limit))  # a file without [safety]: no bounds
    safety.torque_limit = [2.0, 1.5, 1.0]
    cfg.safety = safety
    controller = _core.Controller(cfg, n)
    q = np.zeros(3 + n)
    q[:3] = (0.1, 1.5, -0.5)
    tau = np.asarray(controller.step(0.0, q, np.zeros(3 + n), np.zeros(3), 1e-3))
    assert np.all(np.abs(tau) <= [2.0, 1.5, 1.0])
    assert np.any(np.abs(tau) == [2.0, 1.5, 1.0])  # the start's demand is clipped
    with pytest.raises(RuntimeError, match="sample grid"):  # the same time again: not the next sample
        controller.step(0.0, q, np.zeros(3 + n), np.zeros(3), 1e-3)

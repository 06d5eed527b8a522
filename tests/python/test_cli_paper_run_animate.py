"""The command-line tool end to end: run, paper (quick), animate, and its error handling."""

import json

import numpy as np
import pytest
from flexspace.cli import main
from flexspace.simulation import load_result

SHORT = """
name = "short"
[plant]  # the paper's arm (an empty table states it explicitly)
[controller]
scheme = "{scheme}"
[rbf]
inputs = ["theta", "theta_rate", "eta", "eta_rate"]
scale = {{ eta = 0.03, eta_rate = 3.0 }}
width = 4.0
gamma = 300.0
[simulation]
duration = 0.5
dt = 0.001
"""
# A 0.5 s run ends before t_settle = 4 s: it completes and writes everything, but tracking is never
# measured, so its status is unverified and `flexspace run` exits 3 (not ok).
UNVERIFIED = 3


@pytest.mark.parametrize("scheme", ["computed_torque", "rbf", "hybrid", "hybrid_without_rbf"])
def test_run_writes_npz_csv_plots_and_report(tmp_path, scheme, capsys):
    cfg = tmp_path / "s.toml"
    cfg.write_text(SHORT.format(scheme=scheme))
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out)]) == UNVERIFIED
    signals, meta = load_result(out / f"{scheme}.npz")
    n = signals["t"].shape[0]
    assert n == 501 and signals["q"].shape == (n, 5) and signals["tau"].shape == (n, 3)
    assert meta["scheme"] == scheme and meta["status"].startswith("unverified: no sample at or after t_settle")
    header = (out / f"{scheme}.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "th0", "th1", "th2"] and "weight_norm" in header
    data = np.loadtxt(out / f"{scheme}.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 0], signals["t"])
    report = (out / "report.md").read_text()
    assert "max abs e after 4 s" in report and "integrator, step" in report
    assert len(list(out.glob("*.png"))) >= 5
    assert "status unverified" in capsys.readouterr().out


def test_paper_quick_writes_the_contract_files(tmp_path):
    out = tmp_path / "paper"
    assert main(["paper", "--out", str(out), "--quick"]) == 0
    for sub in (out, out / "as_printed"):
        for scheme in ("computed_torque", "rbf", "hybrid", "hybrid_without_rbf"):
            signals, meta = load_result(sub / f"{scheme}.npz")
            n = signals["t"].shape[0]
            assert signals["q"].shape == (n, 5) and signals["qd"].shape == (n, 5) and signals["tau"].shape == (n, 3)
            assert signals["t"][-1] == pytest.approx(8.0)
        for k in range(2, 8):
            assert next(sub.glob(f"fig{k}_*.png")).stat().st_size > 1000
    report = (out / "report.md").read_text()
    for needle in ("0.0075", "Table 1", "As printed", "Choices of paper.toml", "gamma"):
        assert needle in report


def test_animate_writes_a_gif(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text(SHORT.format(scheme="hybrid"))
    out = tmp_path / "out"
    assert main(["run", str(cfg), "--out", str(out)]) == UNVERIFIED
    gif = tmp_path / "arm.gif"
    assert main(["animate", str(out / "hybrid.npz"), "--out", str(gif), "--fps", "10", "--duration", "0.3"]) == 0
    from PIL import Image

    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames >= 3 and im.size == (400, 400)


def test_cli_reports_config_errors_without_a_traceback(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[rbf]\nwidth = -2.0\n")
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "width" in err and "Traceback" not in err


def test_metadata_is_json(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text(SHORT.format(scheme="hybrid"))
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == UNVERIFIED
    with np.load(tmp_path / "o" / "hybrid.npz") as data:
        meta = json.loads(str(data["metadata"]))
    assert meta["design"]["mu"] > 0 and len(meta["design"]["K_F"]) == 3


@pytest.mark.parametrize("th0", [0.0, 0.3, np.pi / 2, -2.0])
def test_animation_draws_the_base_as_a_body_turned_by_th0(th0):
    from flexspace.animation import base_outline

    centre = np.array([0.2, -0.1])
    outline = base_outline(centre, th0, 0.5)
    notch = outline[2] - centre  # the notch sits on the +x0 face, so it points along e(th0)
    np.testing.assert_allclose(notch / np.linalg.norm(notch), [np.cos(th0), np.sin(th0)], atol=1e-12)
    np.testing.assert_allclose(outline[0], outline[-1])  # closed
    assert np.ptp(outline, axis=0).min() > 0.5  # a body, not a point


def test_run_with_an_automatic_step_records_it(tmp_path):
    # n = 4 on RK4 with dt = "auto": omega_max = 1833 rad/s, so dt = 1 ms / 4; the report and the
    # metadata say which step was used and how it was chosen.
    cfg = tmp_path / "s.toml"
    text = SHORT.format(scheme="computed_torque").replace("dt = 0.001", 'dt = "auto"')
    cfg.write_text(
        text.replace("[plant]  # the paper's arm (an empty table states it explicitly)", "[plant]\nn_modes = 4")
    )
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == UNVERIFIED
    _, meta = load_result(tmp_path / "o" / "computed_torque.npz")
    assert meta["integrator"] == "rk4" and meta["dt"] == pytest.approx(2.5e-4)
    assert meta["dt_rule"].startswith("auto: omega_max dt <= 0.5")
    assert meta["wall_time_s"] > 0.0
    assert "dt = 0.00025 s" in (tmp_path / "o" / "report.md").read_text()


def test_run_with_an_explicit_step_past_the_bound_warns_and_the_report_states_the_bound(tmp_path, capsys):
    # dt = 1 ms with 4 modes: omega_max dt = 1.83 for the stiffest free mode, past RK4's 0.5.
    cfg = tmp_path / "s.toml"
    cfg.write_text(SHORT.format(scheme="computed_torque"))
    main(
        ["run", str(cfg), "--out", str(tmp_path / "o"), "--set", "plant.n_modes=4", "--set", "simulation.duration=0.05"]
    )
    err = capsys.readouterr().err
    assert "WARNING" in err and "free mode 4 of 4" in err and "above the rk4 accuracy bound 0.5" in err
    report = (tmp_path / "o" / "report.md").read_text()
    assert "| step accuracy bound | omega_max dt = 1.83 (bound 0.5, free mode 4 of 4 at 1833 rad/s): BROKEN |" in report
    _, meta = load_result(tmp_path / "o" / "computed_torque.npz")
    assert meta["step_bound"].endswith("BROKEN")


def test_each_schemes_report_lists_the_choices_that_scheme_uses(tmp_path):
    from flexspace import load_scenario, report

    paper, flight = load_scenario("bundled:paper"), load_scenario("bundled:flight")
    design = {
        "flight": {
            "bandwidth_rad_s": 100.0,
            "observer_gain": 1.0,
            "design_radius_max": 0.99674,
            "check_max_radius": 0.99539,
            "schedule_theta1": [0.0] * 7,
            "schedule_theta2": [0.0] * 7,
        }
    }
    observer = report.choices_table(flight, "observer_lqr", design)
    for used in (
        "control period T | 0.001 s",
        "bandwidth [rad/s] | 100 (auto)",
        "observer gain L | 1 (auto)",
        "gain schedule | 7 x 7 nodes",
        "A - B K (max over the schedule nodes) | 0.99674",
        "stability check along the run, nominal plant) | 0.99539",
        "step accuracy bound",
    ):
        assert used in observer, used
    for unused in ("gamma", "LQR weights q, r", "gains kp, kv", "command generator", "RBF"):
        assert unused not in observer, unused
    computed = report.choices_table(paper, "computed_torque")
    assert "gains kp, kv" in computed and "RBF" not in computed and "LQR" not in computed
    hybrid = report.choices_table(paper, "hybrid")
    assert all(k in hybrid for k in ("RBF inputs", "LQR weights q, r", "command generator", "gains kp, kv"))
    assert "bandwidth" not in hybrid
    on_top = report.choices_table(flight, "hybrid_observer_lqr", design)
    assert "command generator" in on_top and "bandwidth" in on_top and "RBF" not in on_top
    normalized = report.choices_table(flight, "rbf_normalized")
    assert "from the rate" in normalized and "RBF inputs" in normalized and "LQR" not in normalized

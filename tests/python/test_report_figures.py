"""The report's figures compare: paper reference lines, shared axes of each pair, th_h in Fig. 3,
a torque figure, distinguishable schemes, distinct titles per set, no solid-block modal plots,
every mode in the tables. Read back from the PNGs of one `flexspace paper` run (the axes limits,
title and legend labels are stored in each PNG's text chunks)."""

import json

import numpy as np
from flexspace import plotting
from PIL import Image


def info(path):
    with Image.open(path) as im:
        return im.text["Title"], json.loads(im.text["Description"])


def test_figs_4_5_and_6_7_share_their_y_range_and_show_the_papers_table1(paper_run):
    for sub in (paper_run, paper_run / "as_printed"):
        for a, b in (("fig4_eta1_rbf", "fig5_eta1_hybrid"), ("fig6_eta2_rbf", "fig7_eta2_hybrid")):
            (_, ia), (_, ib) = info(sub / f"{a}.png"), info(sub / f"{b}.png")
            assert ia["ylim"][0] == ib["ylim"][0]  # the main panels; the hybrid figure adds a zoom
            assert any(label.startswith("paper, Table 1") for label in ia["legend"])
            assert any(label.startswith("paper, Table 1") for label in ib["legend"])


def test_figs_5_and_7_zoom_on_the_table1_window_at_a_scale_where_the_papers_level_reads(paper_run):
    from flexspace.report import PAPER_TABLE1

    for mode, name in enumerate(("fig5_eta1_hybrid", "fig7_eta2_hybrid")):
        _, meta = info(paper_run / f"{name}.png")
        main_lim, zoom_lim = meta["ylim"]
        level = PAPER_TABLE1["hybrid"][mode]
        assert zoom_lim[1] >= level and zoom_lim[1] < main_lim[1] / 5, (name, zoom_lim, main_lim)


def test_no_legend_covers_data(paper_run):
    pngs = sorted(paper_run.rglob("*.png"))
    assert len(pngs) == 16  # Figs. 2-7, errors and torques of each set
    for path in pngs:
        with Image.open(path) as im:
            if "Description" in im.text:  # the figures drawn by flexspace.plotting
                assert json.loads(im.text["Description"])["legends_over_data"] == 0, path.name


def test_tracking_errors_carry_the_papers_figures_and_fig3_shows_th_h(paper_run):
    _, errors = info(paper_run / "tracking_errors.png")
    assert sum(label.startswith("paper: ") for label in errors["legend"]) == 3
    _, fig3 = info(paper_run / "fig3_joints.png")
    assert any("th_h" in label for label in fig3["legend"])


def test_torque_figure_shows_every_scheme_with_its_peak(paper_run):
    _, torques = info(paper_run / "torques.png")
    assert len(torques["ylim"]) == 3
    for scheme in ("computed_torque", "rbf", "hybrid", "hybrid_without_rbf"):
        assert any(label.startswith(f"{scheme} (peak") for label in torques["legend"])
    assert "torques.png" in (paper_run / "report.md").read_text()


def test_as_printed_figures_have_their_own_titles(paper_run):
    for name in ("fig2_base_attitude", "fig5_eta1_hybrid", "tracking_errors", "torques"):
        ours, printed = info(paper_run / f"{name}.png")[0], info(paper_run / "as_printed" / f"{name}.png")[0]
        assert ours != printed and "as printed" in printed


def test_computed_torque_and_hybrid_without_rbf_are_drawn_differently():
    a, b = plotting.STYLES["computed_torque"], plotting.STYLES["hybrid_without_rbf"]
    assert a["ls"] != b["ls"] and a["lw"] != b["lw"] and a["color"] != b["color"]


def test_densely_sampled_modal_plot_is_a_band_not_a_block(tmp_path):
    t = np.linspace(0.0, 8.0, 80001)
    q = np.zeros((t.size, 5))
    q[:, 3] = 1e-3 * np.sin(2 * np.pi * 75.0 * t) + 5e-3 * np.sin(0.5 * t)  # 75 Hz: finer than a pixel
    _, meta = info(plotting.modal_figure({"t": t, "q": q}, 0, tmp_path / "m.png", "m"))
    assert "eta_1: oscillation (min/max)" in meta["legend"] and "0.1 s moving average" in meta["legend"]
    tb, lo, hi = plotting._minmax_bins(t, q[:, 3])
    assert tb.size == plotting.BINS and np.all(lo <= hi)
    coarse = {"t": t[::400], "q": q[::400]}
    _, meta = info(plotting.modal_figure(coarse, 0, tmp_path / "c.png", "c"))
    assert meta["legend"] == ["eta_1"]


def test_scheme_tables_show_every_mode(tmp_path):
    from flexspace import load_scenario, report, run

    s = (
        load_scenario("bundled:paper")
        .with_modes(4)
        .replace("simulation", duration=0.2, dt=2.5e-4, control_period=2.5e-4)
    )
    m = run(s, "computed_torque").metrics()
    row = report.scheme_table({"computed_torque": m}, {}).splitlines()[2].split("|")
    assert "eta1..4" in report.scheme_table({"computed_torque": m}, {})
    assert len(row[3].split(",")) == 4 and len(row[4].split(",")) == 4 and len(row[5].split(",")) == 4


def test_a_status_with_a_pipe_does_not_split_its_table_row():
    import re

    from flexspace import report

    m = {k: [1.0, 2.0] for k in ("deflection_late", "vibration_late", "vibration_early")}
    m |= {"tracking_error_after": [1.0, 2.0, 3.0], "peak_torque": [1.0, 2.0, 3.0]}
    table = report.scheme_table({"rbf": m}, {"rbf": "tracking_lost: max |e| after settling = 9.9 rad > 0.05 rad"})
    header, _, row = table.splitlines()
    assert len(re.findall(r"(?<!\\)\|", row)) == len(re.findall(r"(?<!\\)\|", header))

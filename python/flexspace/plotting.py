"""Figures of a run, drawn with matplotlib's Agg backend (no display needed).

``paper_figures`` redraws the paper's Figs. 2-7 from our runs; ``run_figures`` draws the usual
set for one run. Every function writes PNG files and returns their paths.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# The paper's stated figures, drawn as labelled reference lines (docs/conventions.md, E9).
from .outputs import save_figure  # noqa: E402
from .report import PAPER_TABLE1, PAPER_TRACKING_ERROR  # noqa: E402

DPI = 100
SIZE = (8.0, 4.5)  # inches -> 800 x 450 pixels


STYLES = {  # computed torque and hybrid-without-RBF nearly coincide: different dashes and widths
    "computed_torque": {"color": "tab:blue", "ls": "-", "lw": 2.2},
    "rbf": {"color": "tab:orange", "ls": "-", "lw": 0.9},
    "hybrid": {"color": "tab:green", "ls": "-", "lw": 0.9},
    "hybrid_without_rbf": {"color": "tab:red", "ls": (0, (4, 3)), "lw": 1.3},
}
BINS = 400  # min/max bins across the plot: about two pixels each at SIZE and DPI


def legend_outside(ax, **kwargs):
    """The legend to the right of the axes, where it cannot cover a curve (tight_layout makes room)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kwargs)


def legends_over_data(fig) -> int:
    """How many legends overlap an axes' plotting area of the figure (0: no legend covers data)."""
    renderer = fig.canvas.get_renderer()
    boxes = [ax.get_window_extent(renderer) for ax in fig.axes]
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend()] + list(fig.legends)
    return sum(any(leg.get_window_extent(renderer).overlaps(box) for box in boxes) for leg in legends)


def _save(fig, path: Path) -> Path:
    """Write the PNG with the title, the axes limits, the legend labels and how many legends cover
    an axes in its text chunks (read back by tests)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    title = fig._suptitle.get_text() if fig._suptitle else fig.axes[0].get_title()
    fig.canvas.draw()
    info = {
        "ylim": [list(ax.get_ylim()) for ax in fig.axes],
        "legend": _legend_labels(fig),
        "legends_over_data": legends_over_data(fig),
    }
    save_figure(fig, path, dpi=DPI, metadata={"Title": title, "Description": json.dumps(info)})
    plt.close(fig)
    return path


def _legend_labels(fig) -> list[str]:
    return [t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()]


def tracking_figure(signals: Mapping[str, np.ndarray], joints: tuple[int, ...], path: Path, title: str) -> Path:
    fig, axes = plt.subplots(len(joints), 1, figsize=SIZE, sharex=True, squeeze=False)
    t = signals["t"]
    names = ["base attitude th0", "joint 1 th1", "joint 2 th2"]
    hybrid = "th_h" in signals and not np.allclose(signals["th_h"], signals["th_d"])
    for ax, j in zip(axes[:, 0], joints):
        ax.plot(t, signals["q"][:, j], "-", label="actual th")
        ax.plot(t, signals["th_d"][:, j], ":", color="k", label="desired th_d")
        if hybrid:  # the trajectory the hybrid scheme actually tracks (Eq. 28-30)
            ax.plot(t, signals["th_h"][:, j], "--", color="tab:purple", lw=1, label="hybrid th_h = th_d + e_h")
        ax.set_ylabel(f"{names[j]} [rad]")
        ax.grid(True, alpha=0.3)
        legend_outside(ax, fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


def _minmax_bins(t: np.ndarray, x: np.ndarray, bins: int = BINS) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(bin centre times, min, max) of x in `bins` equal bins, or None when x is sampled coarser
    than the bins (then a plain line shows every oscillation)."""
    per = x.size // bins
    if per < 4:
        return None
    k = per * bins
    xs = x[:k].reshape(bins, per)
    return t[:k].reshape(bins, per).mean(axis=1), xs.min(axis=1), xs.max(axis=1)


def modal_limit(signals: Mapping[str, np.ndarray], mode: int, levels: tuple[float, ...] = ()) -> float:
    """Half-height of a modal plot showing the signal and the reference levels."""
    return 1.1 * max([float(np.max(np.abs(signals["q"][:, 3 + mode])))] + [abs(v) for v in levels] + [1e-12])


def modal_figure(
    signals: Mapping[str, np.ndarray],
    mode: int,
    path: Path,
    title: str,
    reference: tuple[float, str] | None = None,
    limit: float | None = None,
    zoom_from: float | None = None,
) -> Path:
    """eta_mode(t). Sampled finer than the plot resolves, the oscillation is drawn as its min/max
    band with the 0.1 s moving average (the quasi-static deflection) on top, not as a solid block
    of line. `reference` = (level [m], label) draws +-level dashed; `limit` fixes the y-range
    (figures meant to be compared share it). `zoom_from` [s] adds a lower panel of t >= zoom_from
    scaled to the signal and the reference there, where a small level can be read."""
    from .simulation import moving_average

    t, x = signals["t"], signals["q"][:, 3 + mode]
    zoom = zoom_from is not None and bool(np.any(t >= zoom_from))
    if zoom:
        fig, (ax, az) = plt.subplots(2, 1, figsize=SIZE, gridspec_kw={"height_ratios": (3, 2)})
    else:
        fig, ax = plt.subplots(figsize=SIZE)
    band = _minmax_bins(t, x)
    average = None
    if band is None:
        ax.plot(t, x, lw=1, label=f"eta_{mode + 1}")
    else:
        tb, lo, hi = band
        ax.fill_between(tb, lo, hi, color="tab:blue", alpha=0.35, lw=0, label=f"eta_{mode + 1}: oscillation (min/max)")
        average = moving_average(x[:, None], round(0.1 / float(t[1] - t[0])))[:, 0]
        ax.plot(t, average, color="tab:blue", lw=1.2, label="0.1 s moving average")
    if reference is not None:
        level, label = reference
        ax.axhline(level, color="tab:red", ls="--", lw=1, label=label)
        ax.axhline(-level, color="tab:red", ls="--", lw=1)
        ax.axvspan(7.0, float(t[-1]), color="0.5", alpha=0.08, label="t >= 7 s (Table 1 window)")
    if limit is not None:
        ax.set_ylim(-limit, limit)
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"eta_{mode + 1} [m]")
    ax.grid(True, alpha=0.3)
    legend_outside(ax, fontsize=7)
    ax.set_title(title)
    if zoom:
        window = t >= zoom_from
        az.plot(t[window], x[window], color="tab:blue", lw=0.6)
        if average is not None:
            az.plot(t[window], average[window], color="tab:blue", lw=1.2)
        level = reference[0] if reference is not None else 0.0
        if reference is not None:
            az.axhline(level, color="tab:red", ls="--", lw=1)
            az.axhline(-level, color="tab:red", ls="--", lw=1)
        half = 1.2 * max(float(np.max(np.abs(x[window]))), level, 1e-12)
        az.set_ylim(-half, half)
        az.set_xlim(zoom_from, float(t[-1]))
        az.set_xlabel(f"t [s] (zoom: t >= {zoom_from:g} s)")
        az.set_ylabel(f"eta_{mode + 1} [m]")
        az.grid(True, alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def error_figure(results: Mapping[str, Mapping[str, np.ndarray]], path: Path, title: str, paper: bool = False) -> Path:
    """|e_i(t)| of several runs on a log scale, one panel per coordinate; with ``paper`` the
    paper's tracking errors after 4 s as labelled reference lines."""
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 6.0), sharex=True)
    for label, s in results.items():
        style = STYLES.get(label, {"lw": 1})
        for j, ax in enumerate(axes):
            ax.semilogy(s["t"], np.maximum(np.abs(s["e"][:, j]), 1e-12), label=label, **style)
    for j, ax in enumerate(axes):
        if paper:
            t_end = max(float(s["t"][-1]) for s in results.values())
            ax.hlines(
                PAPER_TRACKING_ERROR[j],
                4.0,
                t_end,
                colors="k",
                linestyles="--",
                lw=1.5,
                label=f"paper: {PAPER_TRACKING_ERROR[j]:g} rad after 4 s (hybrid + RBF)",
            )
        ax.set_ylabel(f"|e{j}| [rad]")
        ax.grid(True, which="both", alpha=0.3)
        legend_outside(ax, fontsize=6)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


def torque_figure(signals: Mapping[str, np.ndarray], path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=SIZE)
    for j in range(3):
        ax.plot(signals["t"], signals["tau"][:, j], label=f"tau{j}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("torque [N m]")
    ax.grid(True, alpha=0.3)
    legend_outside(ax, fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def torque_comparison_figure(results: Mapping[str, Mapping[str, np.ndarray]], path: Path, title: str) -> Path:
    """tau_j(t) of several runs, one panel per input, the peak |tau_j| of each run in its label."""
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 6.0), sharex=True)
    for label, s in results.items():
        style = STYLES.get(label, {"lw": 1})
        for j, ax in enumerate(axes):
            peak = float(np.max(np.abs(s["tau"][:, j])))
            ax.plot(s["t"], s["tau"][:, j], label=f"{label} (peak {peak:.3g} N m)", **style)
    for j, ax in enumerate(axes):
        ax.set_ylabel(f"tau{j} [N m]")
        ax.grid(True, alpha=0.3)
        legend_outside(ax, fontsize=6)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


def run_figures(signals: Mapping[str, np.ndarray], out_dir: Path, label: str) -> list[Path]:
    out_dir = Path(out_dir)
    n_modes = signals["q"].shape[1] - 3
    paths = [
        tracking_figure(signals, (0,), out_dir / f"{label}_base_attitude.png", f"{label}: base attitude"),
        tracking_figure(signals, (1, 2), out_dir / f"{label}_joints.png", f"{label}: joint angles"),
        torque_figure(signals, out_dir / f"{label}_torques.png", f"{label}: torques"),
        error_figure({label: signals}, out_dir / f"{label}_errors.png", f"{label}: tracking error"),
    ]
    for i in range(n_modes):
        paths.append(
            modal_figure(signals, i, out_dir / f"{label}_eta{i + 1}.png", f"{label}: modal coordinate {i + 1}")
        )
    return paths


def paper_figures(
    rbf: Mapping[str, np.ndarray], hybrid: Mapping[str, np.ndarray], out_dir: Path, label: str = ""
) -> dict[str, Path]:
    """The paper's Figs. 2-7 redrawn: 2-3 tracking (hybrid scheme, the one the paper simulates),
    4 and 6 eta under RBF compensation only, 5 and 7 eta under the hybrid trajectory. Each pair
    (4, 5) and (6, 7) shares its y-range, and carries the paper's Table 1 level as a reference.
    ``label`` tells sets apart in the titles (e.g. "as printed")."""
    out_dir = Path(out_dir)
    tag = f" [{label}]" if label else ""
    figs = {
        "fig2": tracking_figure(
            hybrid, (0,), out_dir / "fig2_base_attitude.png", f"Fig. 2: base attitude (hybrid + RBF){tag}"
        ),
        "fig3": tracking_figure(
            hybrid, (1, 2), out_dir / "fig3_joints.png", f"Fig. 3: joint angles (hybrid + RBF){tag}"
        ),
    }
    names = {"rbf": "RBF compensation control", "hybrid": "hybrid trajectory control"}
    for mode, (k_rbf, k_hyb) in enumerate(((4, 5), (6, 7))):
        levels = (PAPER_TABLE1["rbf"][mode], PAPER_TABLE1["hybrid"][mode])
        limit = max(modal_limit(rbf, mode, levels), modal_limit(hybrid, mode, levels))
        for k, key, signals in ((k_rbf, "rbf", rbf), (k_hyb, "hybrid", hybrid)):
            level = PAPER_TABLE1[key][mode]
            figs[f"fig{k}"] = modal_figure(
                signals,
                mode,
                out_dir / f"fig{k}_eta{mode + 1}_{key}.png",
                f"Fig. {k}: eta_{mode + 1}, {names[key]}{tag}",
                reference=(level, f"paper, Table 1: +-{level:g} m"),
                limit=limit,
                zoom_from=7.0 if key == "hybrid" else None,  # the hybrid levels are too small to read at full scale
            )
    return figs


def report_figures(results: Mapping, out_dir: Path, label: str, paper: bool = True) -> dict[str, Path]:
    """The report's figures of a set of runs (``Result`` per scheme): the paper's Figs. 2-7, the
    tracking errors (with the paper's figures) and the torques of every scheme."""
    out_dir = Path(out_dir)
    signals = {k: r.signals for k, r in results.items()}
    figs = paper_figures(signals["rbf"], signals["hybrid"], out_dir, label) if paper else {}
    figs["errors"] = error_figure(signals, out_dir / "tracking_errors.png", f"tracking error, {label}", paper=paper)
    figs["torques"] = torque_comparison_figure(signals, out_dir / "torques.png", f"torques, {label}")
    return figs

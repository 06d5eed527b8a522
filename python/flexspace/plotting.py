"""Figures of a run, drawn with matplotlib's Agg backend (no display needed).

``paper_figures`` redraws the paper's Figs. 2-7 from our runs; ``run_figures`` draws the usual
set for one run. Every function writes PNG files and returns their paths.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

DPI = 100
SIZE = (8.0, 4.5)  # inches -> 800 x 450 pixels


def _save(fig, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def tracking_figure(signals: Mapping[str, np.ndarray], joints: tuple[int, ...], path: Path, title: str) -> Path:
    fig, axes = plt.subplots(len(joints), 1, figsize=SIZE, sharex=True, squeeze=False)
    t = signals["t"]
    names = ["base attitude th0", "joint 1 th1", "joint 2 th2"]
    for ax, j in zip(axes[:, 0], joints):
        ax.plot(t, signals["q"][:, j], "-", label="actual")
        ax.plot(t, signals["th_d"][:, j], ":", label="desired")
        ax.set_ylabel(f"{names[j]} [rad]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


def modal_figure(signals: Mapping[str, np.ndarray], mode: int, path: Path, title: str) -> Path:
    fig, ax = plt.subplots(figsize=SIZE)
    ax.plot(signals["t"], signals["q"][:, 3 + mode])
    ax.set_xlabel("t [s]")
    ax.set_ylabel(f"eta_{mode + 1} [m]")
    ax.grid(True, alpha=0.3)
    ax.set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def error_figure(results: Mapping[str, Mapping[str, np.ndarray]], path: Path, title: str) -> Path:
    """|e_i(t)| of several runs on a log scale, one panel per coordinate."""
    fig, axes = plt.subplots(3, 1, figsize=(8.0, 6.0), sharex=True)
    for label, s in results.items():
        for j, ax in enumerate(axes):
            ax.semilogy(s["t"], np.maximum(np.abs(s["e"][:, j]), 1e-12), label=label, lw=1)
    for j, ax in enumerate(axes):
        ax.set_ylabel(f"|e{j}| [rad]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, loc="best")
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
    ax.legend(fontsize=8)
    ax.set_title(title)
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
    for i in range(min(n_modes, 4)):
        paths.append(
            modal_figure(signals, i, out_dir / f"{label}_eta{i + 1}.png", f"{label}: modal coordinate {i + 1}")
        )
    return paths


def paper_figures(rbf: Mapping[str, np.ndarray], hybrid: Mapping[str, np.ndarray], out_dir: Path) -> dict[str, Path]:
    """The paper's Figs. 2-7 redrawn: 2-3 tracking (hybrid scheme, the one the paper simulates),
    4 and 6 eta under RBF compensation only, 5 and 7 eta under the hybrid trajectory."""
    out_dir = Path(out_dir)
    return {
        "fig2": tracking_figure(
            hybrid, (0,), out_dir / "fig2_base_attitude.png", "Fig. 2: base attitude (hybrid + RBF)"
        ),
        "fig3": tracking_figure(hybrid, (1, 2), out_dir / "fig3_joints.png", "Fig. 3: joint angles (hybrid + RBF)"),
        "fig4": modal_figure(rbf, 0, out_dir / "fig4_eta1_rbf.png", "Fig. 4: eta_1, RBF compensation control"),
        "fig5": modal_figure(hybrid, 0, out_dir / "fig5_eta1_hybrid.png", "Fig. 5: eta_1, hybrid trajectory control"),
        "fig6": modal_figure(rbf, 1, out_dir / "fig6_eta2_rbf.png", "Fig. 6: eta_2, RBF compensation control"),
        "fig7": modal_figure(hybrid, 1, out_dir / "fig7_eta2_hybrid.png", "Fig. 7: eta_2, hybrid trajectory control"),
    }

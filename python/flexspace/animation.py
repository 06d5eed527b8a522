"""Animation of a saved run: the arm drawn in the inertial frame (system centre of mass at the
origin, where momentum conservation keeps it), the flexible link's deflection magnified."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

from .params import PlantParams  # noqa: E402
from .plant import Plant  # noqa: E402


def arm_polylines(plant: Plant, q: np.ndarray, exaggerate: float, points: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """(rigid polyline base -> O1 -> O2, flexible link points) with eta scaled by `exaggerate`."""
    qx = np.array(q, dtype=float)
    qx[3:] *= exaggerate
    b = plant.body_positions(qx)
    rigid = np.vstack([b["base"], b["joint1"], b["joint2"]])
    link = plant.flexible_link_points(qx, np.linspace(0.0, plant.params.l2, points))
    return rigid, link


def base_outline(centre: np.ndarray, th0: float, half: float) -> np.ndarray:
    """Closed outline of the base drawn as a square of half-side `half` about its centroid,
    turned by the attitude th0, with a notch on its +x0 face so that a rotation by 90 degrees is
    visible too."""
    corners = np.array([[1, -1], [1, -0.25], [0.75, 0], [1, 0.25], [1, 1], [-1, 1], [-1, -1], [1, -1]]) * half
    c, s = np.cos(th0), np.sin(th0)
    return np.asarray(centre) + corners @ np.array([[c, s], [-s, c]])


# A GIF player shows at most 50-100 frames per second; more only multiplies the frames drawn.
MAX_FPS = 100


def load_animation_input(path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """(signals, metadata) of a result file, or ValueError naming it: not a regular file, not a
    whole .npz (torn, truncated), no t or q signal, or a q that cannot be drawn (NaN, inf)."""
    from .guards import check_regular_file
    from .simulation import load_result

    check_regular_file(path, "result file", limit=1 << 40)
    try:
        signals, meta = load_result(path)
    except FileNotFoundError:
        raise
    except Exception as exc:  # BadZipFile, EOFError, ValueError, KeyError, zlib.error: all "not whole"
        raise ValueError(
            f"{path}: not a result file written by 'flexspace run' or 'paper' (.npz), or a torn one "
            f"({type(exc).__name__})"
        ) from None
    missing = [k for k in ("t", "q") if k not in signals]
    if missing:
        raise ValueError(f"{path}: has no {', '.join(missing)} signal: not a result of 'flexspace run'")
    t, q = np.asarray(signals["t"]), np.asarray(signals["q"])
    if t.ndim != 1 or q.ndim != 2 or q.shape[0] != t.shape[0] or q.shape[1] < 3 or t.dtype.kind != "f":
        raise ValueError(f"{path}: t {t.shape} and q {q.shape} are not a recorded run (N,) and (N, 3 + n)")
    bad = ~np.isfinite(q).all(axis=1) | ~np.isfinite(t)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(f"{path}: q or t is not finite from sample {k} (t = {t[k]!r}): nothing to draw there")
    return signals, meta


def animate(
    signals: Mapping[str, np.ndarray],
    meta: Mapping[str, Any],
    out: Path,
    exaggerate: float = 20.0,
    fps: int = 20,
    duration: float | None = None,
) -> Path:
    from .guards import bounded_count

    fps = bounded_count("fps", fps, 1, MAX_FPS)
    plant_dict = dict(meta.get("plant", {}))
    plant_dict["damping_ratio"] = tuple(plant_dict.get("damping_ratio", ()))
    plant = Plant(PlantParams(**plant_dict) if plant_dict else PlantParams.paper())
    t, q = signals["t"], signals["q"]
    if duration is not None:
        keep = t <= duration
        t, q = t[keep], q[keep]
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    stride = max(1, round(1.0 / (fps * dt)))
    frames = range(0, t.size, stride)
    reach = plant.params.l0 + plant.params.l1 + plant.params.l2 + 0.5

    fig, ax = plt.subplots(figsize=(5, 5), dpi=80, layout="tight")
    ax.set_xlim(-reach, reach)
    ax.set_ylim(-reach, reach)
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x [m] (inertial, centre of mass at 0)")
    ax.set_ylabel("y [m]")
    ax.plot([0], [0], "k+", ms=10)
    half = 0.4 * plant.params.l0  # drawing size only: the model's base is a rigid body (m0, J0)
    (base_line,) = ax.plot([], [], "-", color="0.3", lw=2)
    (rigid_line,) = ax.plot([], [], "o-", color="tab:blue", lw=3)
    (link_line,) = ax.plot([], [], "-", color="tab:orange", lw=2)
    title = ax.set_title("")
    scheme = meta.get("scheme", "")

    def draw(k: int):
        rigid, link = arm_polylines(plant, q[k], exaggerate)
        rigid_line.set_data(rigid[:, 0], rigid[:, 1])
        link_line.set_data(link[:, 0], link[:, 1])
        outline = base_outline(rigid[0], float(q[k, 0]), half)
        base_line.set_data(outline[:, 0], outline[:, 1])
        title.set_text(f"{scheme}  t = {t[k]:.2f} s  th0 = {q[k, 0]:+.3f} rad  (deflection x{exaggerate:g})")
        return base_line, rigid_line, link_line, title

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # Written beside the target and renamed over it, so an interrupted or full-disk save never
    # leaves a torn GIF under the real name; the temporary keeps the suffix Pillow reads the format by.
    tmp = out.with_name(f".{out.stem}.tmp{os.getpid()}{out.suffix}")
    try:
        anim.save(tmp, writer=PillowWriter(fps=fps))
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(fig)
    return out

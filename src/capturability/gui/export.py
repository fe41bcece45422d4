"""Export of the explorer's view as PNG or SVG (matplotlib, imported lazily)."""

from __future__ import annotations

import io
import math
from typing import Any

import numpy as np

from .engine import MODEL_LABELS, Explorer
from .regions_layer import N_VALUES, n_label

__all__ = ["REGION_COLORS", "render_view"]

#: Fill colours of the N-step capture regions, N = 1 … 4 and ∞ (darkest = fewest steps).
REGION_COLORS: dict[float, str] = {1: "#08519c", 2: "#3182bd", 3: "#6baed6", 4: "#9ecae1", math.inf: "#deebf7"}


def render_view(ex: Explorer, x_range: tuple[float, float], y_range: tuple[float, float], fmt: str = "png",
                dpi: int = 120) -> bytes:
    """The current view (regions, feet, markers, trails) as a PNG or SVG image.

    Parameters
    ----------
    ex : Explorer
    x_range, y_range : (float, float)
        Visible window (m).
    fmt : {"png", "svg"}
    dpi : int
        Resolution of the PNG.
    """
    if fmt not in ("png", "svg"):
        raise ValueError(f"fmt must be 'png' or 'svg' (got {fmt!r})")
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, PathPatch
    from matplotlib.patches import Polygon as MplPolygon
    from matplotlib.path import Path

    fig = Figure(figsize=(7.5, 7.0))
    ax = fig.add_subplot(1, 1, 1)
    R = ex.regions()
    for stone in ex.footholds:
        ax.add_patch(MplPolygon(stone, closed=True, facecolor="#d9c8a9", edgecolor="#8c6d46", lw=1, zorder=0))
    for n in reversed(N_VALUES):
        col = REGION_COLORS[n]
        label = f"{n_label(n)}-step capture region"
        for poly in R.polygons.get(n, []):
            verts: list[Any] = []
            codes: list[Any] = []
            for xs, ys in poly:
                pts = np.column_stack([xs, ys])
                verts += pts.tolist()
                codes += [Path.MOVETO] + [Path.LINETO] * (len(pts) - 2) + [Path.CLOSEPOLY]
            ax.add_patch(PathPatch(Path(verts, codes), facecolor=col, edgecolor="#08306b", lw=0.6, alpha=0.85, label=label, zorder=1))
            label = "_"
        for xs, ys in R.lines.get(n, []):
            ax.plot(xs, ys, color=col, lw=4, label=label, zorder=2)
            label = "_"
    for ankle, yaw in ex.sim.footprints:
        fw = ex.foot_world(ankle, yaw)
        if len(fw) > 1:
            ax.add_patch(MplPolygon(fw, closed=True, facecolor="#bdbdbd", edgecolor="#636363", alpha=0.6, zorder=2))
        else:
            ax.plot(*fw[0], "o", color="#636363", ms=5, zorder=2)
    fw = ex.foot_world()
    if len(fw) > 1:
        ax.add_patch(MplPolygon(fw, closed=True, facecolor="none", edgecolor="black", lw=1.5, label="stance foot", zorder=3))
    ax.add_patch(Circle(tuple(ex.sim.ankle), ex.model.l_max, fill=False, ls="--", color="#444444", label="step circle (l_max)", zorder=3))
    trail = np.asarray(ex.sim.trail)
    ax.plot(trail[:, 0], trail[:, 1], color="#7a0177", lw=1.2, label="CoM trajectory", zorder=4)
    icp, cmp, com = ex.icp(), ex.cmp(), ex.sim.com
    line = icp_line(ex)
    ax.plot(line[0], line[1], color="#e6550d", lw=1, ls=":", label="ICP line", zorder=4)
    ax.annotate("", xy=tuple(icp), xytext=tuple(com), arrowprops={"arrowstyle": "->", "color": "black"}, zorder=5)
    ax.plot(*com, "o", color="black", ms=9, label="CoM", zorder=6)
    ax.plot(*icp, "X", color="#e6550d", ms=10, label="ICP", zorder=6)
    ax.plot(*ex.sim.cop, "s", color="#31a354", ms=7, label="CoP", zorder=6)
    ax.plot(*cmp, "^", color="#de2d26", ms=7, label="CMP", zorder=6)
    ax.plot(*ex.sim.ankle, "+", color="black", ms=10, label="ankle", zorder=6)
    if ex.sim.pending is not None:
        ax.plot(*ex.sim.pending, "P", color="#d95f0e", ms=11, label="next step", zorder=6)
    ax.set_xlim(*x_range)
    ax.set_ylim(*y_range)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{MODEL_LABELS[ex.kind]}: t = {ex.sim.t:.3f} s, stance {ex.sim.stance}")
    ax.grid(alpha=0.3)
    handles, labels = ax.get_legend_handles_labels()

    def rank(label: str) -> tuple[int, str]:  # 1-step ... 4-step, ∞-step, then the rest in drawing order (stable sort)
        if "capture region" not in label:
            return (2, "")
        return (0, label) if label[0].isdigit() else (1, "")

    order = sorted(range(len(labels)), key=lambda i: rank(labels[i]))
    ax.legend([handles[i] for i in order], [labels[i] for i in order], loc="upper left", fontsize=7, framealpha=0.85)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight")
    return buf.getvalue()


def icp_line(ex: Explorer) -> tuple[list[float], list[float]]:
    """The line from the CMP through the ICP (Theorem 1: the ICP moves along it, away from the CMP), m."""
    icp, cmp = ex.icp(), ex.cmp()
    d = icp - cmp
    n = float(np.linalg.norm(d))
    far = 3.0 * (ex.model.l_max + ex.model.z0)
    if n < 1e-12:
        return [float(cmp[0]), float(icp[0])], [float(cmp[1]), float(icp[1])]
    end = cmp + d / n * far
    return [float(cmp[0]), float(end[0])], [float(cmp[1]), float(end[1])]

"""The one place where the explorer gets its capture regions: :meth:`GaitModel.capture_regions`.

The regions (shapely geometries from :mod:`capturability.regions`) are turned into plain
coordinate lists that Bokeh's ``multi_polygons`` and ``multi_line`` glyphs (and matplotlib
for the exports) draw directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..models import GaitModel
from ..state import State

__all__ = ["N_VALUES", "RegionView", "compute_regions", "n_label"]

#: The regions shown: N = 1 … 4 and ∞.
N_VALUES: tuple[float, ...] = (1, 2, 3, 4, math.inf)


def n_label(n: float) -> str:
    return "∞" if math.isinf(n) else str(int(n))


@dataclass(frozen=True)
class MoreSteps:
    """Capturable on the stones, in between ``low`` and ``high`` steps (both certified).

    With every step on a stone (``constrain="all"``) the library's count is ``None`` when no inner
    region up to n_max holds a foothold, while its ∞ level may hold the first footholds of plans of at
    most :attr:`StoneCaptureRegions.inf_depth` steps (``high``); ``low`` is the first level whose
    outer region is not empty (no plan with fewer steps exists). The explorer shows "low–high"
    instead of "not capturable".
    """

    low: int
    high: int

    def __str__(self) -> str:
        return f"{self.low}–{self.high}" if self.high > self.low else str(self.low)


@dataclass
class RegionView:
    """Capture regions ready to draw.

    Attributes
    ----------
    polygons : dict
        For each N, a list of polygons, each a list of rings (exterior first, then holes),
        each ring a pair ``(xs, ys)`` of coordinate lists (m).
    lines : dict
        For each N, a list of ``(xs, ys)`` line pieces (the point-foot one-step region is a segment).
    margins : dict
        For each N, the region's area (m²), :meth:`CaptureRegions.margin`.
    error : str
        Why the regions could not be computed (empty when they were).
    steps : tuple or None
        With stepping stones, ``(N,)``: the smallest N whose region meets the stones
        (:attr:`CaptureRegions.steps_to_capture`, ``None`` inside when there is none; a
        :class:`MoreSteps` when only the ∞ level of ``constrain="all"`` holds footholds);
        ``None`` without stones (the model's own count applies).
    """

    polygons: dict[float, list[list[tuple[list[float], list[float]]]]] = field(default_factory=dict)
    lines: dict[float, list[tuple[list[float], list[float]]]] = field(default_factory=dict)
    margins: dict[float, float] = field(default_factory=dict)
    error: str = ""
    steps: tuple[Any, ...] | None = None

    def nonempty(self, n: float) -> bool:
        return bool(self.polygons.get(n)) or bool(self.lines.get(n))

    @property
    def count(self) -> int:
        """Number of non-empty regions among N = 1 … 4, ∞."""
        return sum(self.nonempty(n) for n in N_VALUES)


def _ring(coords: Any) -> tuple[list[float], list[float]]:
    a = np.asarray(coords, dtype=float)
    return a[:, 0].tolist(), a[:, 1].tolist()


def _split(geom: Any, polys: list[list[tuple[list[float], list[float]]]], lines: list[tuple[list[float], list[float]]]) -> None:
    if geom is None or geom.is_empty:
        return
    gt = geom.geom_type
    if gt == "Polygon":
        polys.append([_ring(geom.exterior.coords)] + [_ring(r.coords) for r in geom.interiors])
    elif gt in ("LineString", "LinearRing"):
        lines.append(_ring(geom.coords))
    elif gt == "Point":
        lines.append(([geom.x, geom.x], [geom.y, geom.y]))
    elif hasattr(geom, "geoms"):
        for g in geom.geoms:
            _split(g, polys, lines)


def footholds_geometry(footholds: list[np.ndarray] | None) -> Any:
    """Stepping stones as a list of shapely polygons (or ``None``)."""
    if not footholds:
        return None
    from shapely.geometry import Polygon

    return [Polygon(p) for p in footholds]


def compute_regions(model: GaitModel, state: State, footholds: list[np.ndarray] | None = None,
                    chord_tol: float | None = None, constrain: str = "next") -> RegionView:
    """N-step capture regions (N = 1 … 4, ∞) of ``state``, clipped to ``footholds`` if given.

    Uses :meth:`GaitModel.capture_regions` (Sec. 5.7, 6.6, 7.6). Failures are reported in
    :attr:`RegionView.error` so that the page keeps working. ``chord_tol`` (m) is the largest
    distance of a drawn chord from the exact arc (``None``: the library's default); it is
    clamped to the library's smallest accepted value. Margins are exact whatever it is.
    """
    view = RegionView()
    if chord_tol is not None:
        from ..regions import CHORD_TOL_MIN

        chord_tol = max(float(chord_tol), 2.0 * CHORD_TOL_MIN * model.l_max)
    try:
        regs = model.capture_regions(state, n_max=4, footholds=footholds_geometry(footholds), chord_tol=chord_tol,
                                     constrain=constrain if footholds else "next")
    except ImportError as exc:  # capturability.regions not installed in this checkout
        view.error = f"capture regions unavailable: {exc}"
        return view
    except Exception as exc:  # a page must survive any state it is handed; show why instead
        view.error = f"capture regions could not be computed for this state ({type(exc).__name__}: {exc})"
        return view
    for n in N_VALUES:
        polys: list[list[tuple[list[float], list[float]]]] = []
        lines: list[tuple[list[float], list[float]]] = []
        if n in regs.n_values:
            _split(regs[n], polys, lines)
        view.polygons[n] = polys
        view.lines[n] = lines
        view.margins[n] = float(regs.margin(n)) if n in regs.n_values else 0.0
    if footholds:
        steps = regs.steps_to_capture
        from .._stone_regions import StoneCaptureRegions

        # constrain="all": the ∞ level holds the first footholds of plans of up to inf_depth steps
        if (steps is None and isinstance(regs, StoneCaptureRegions) and view.margins.get(math.inf, 0.0) > 0.0
                and regs.inf_depth > 4):
            # certified bounds: no plan of fewer steps than the first non-empty outer level, one of at most inf_depth
            low = next((n for n in range(1, 5) if not regs.outer_geometry(n).is_empty), 5)
            steps = MoreSteps(low, int(regs.inf_depth))
        view.steps = (steps,)
    return view

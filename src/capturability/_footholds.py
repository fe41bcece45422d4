"""Sparse footholds (Fig. 2c): validation and exact areas of regions clipped to them.

The exact area of a capture region :math:`R` (segments and arcs) intersected with the
union :math:`H` of foothold polygons follows from Green's theorem as the sum over the
pieces of :math:`\\partial R` inside :math:`H` and the pieces of :math:`\\partial H` inside
:math:`R` (outer rings counter-clockwise, holes clockwise).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry
from shapely.geometry.polygon import orient

from . import _arcgeom as ag
from .errors import InvalidParameterError, InvalidTypeError, NonFiniteError

TWO_PI = 2.0 * math.pi


def as_geometry(footholds: Any) -> BaseGeometry | None:
    """Validate footholds and return their union (or ``None``)."""
    if footholds is None:
        return None
    items: list[Any]
    if isinstance(footholds, BaseGeometry):
        items = [footholds]
    elif isinstance(footholds, Iterable) and not isinstance(footholds, (str, bytes)):
        items = list(footholds)
    else:
        raise InvalidTypeError(
            "footholds", f"footholds must be shapely Polygons/MultiPolygons or a sequence of them (got {type(footholds).__name__})")
    for i, g in enumerate(items):
        if not isinstance(g, (Polygon, MultiPolygon)):
            raise InvalidTypeError("footholds", f"footholds[{i}] must be a shapely Polygon or MultiPolygon (got {type(g).__name__})")
        coords = shapely.get_coordinates(g)
        if not np.all(np.isfinite(coords)):
            raise NonFiniteError("footholds", f"footholds[{i}] has NaN or infinite coordinates")
        if not g.is_valid:
            raise InvalidParameterError("footholds", f"footholds[{i}] is not a valid polygon ({shapely.is_valid_reason(g)})")
    return shapely.union_all(items) if items else Polygon()


def _rings(h: BaseGeometry, shift: np.ndarray) -> list[np.ndarray]:
    polys = [h] if isinstance(h, Polygon) else list(getattr(h, "geoms", []))
    out = []
    for p in polys:
        if not isinstance(p, Polygon) or p.is_empty:
            continue
        p = orient(p, sign=1.0)
        out.append(np.asarray(p.exterior.coords)[:-1] - shift)
        out.extend(np.asarray(r.coords)[:-1] - shift for r in p.interiors)
    return out


def _seg_params(a: np.ndarray, b: np.ndarray, edges_a: np.ndarray, edges_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Intersection parameters (s along a→b, t along each edge) of a segment with many segments."""
    d = b - a
    e = edges_b - edges_a
    den = d[0] * e[:, 1] - d[1] * e[:, 0]
    w = edges_a - a
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (w[:, 0] * e[:, 1] - w[:, 1] * e[:, 0]) / den
        t = (w[:, 0] * d[1] - w[:, 1] * d[0]) / den
    ok = (den != 0) & (s >= 0) & (s <= 1) & (t >= 0) & (t <= 1)
    return s[ok], np.nonzero(ok)[0]


def _circle_edge(o: np.ndarray, r: float, ea: np.ndarray, eb: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angles on circle (o, r) and edge parameters where edges ea→eb cross it."""
    d = eb - ea
    f = ea - o
    a = np.einsum("ij,ij->i", d, d)
    b = np.einsum("ij,ij->i", f, d)
    c = np.einsum("ij,ij->i", f, f) - r * r
    disc = b * b - a * c
    ok = (disc >= 0) & (a > 0)
    sq = np.sqrt(np.where(ok, disc, 0.0))
    angs, ts = [], []
    for sign in (-1.0, 1.0):
        t = np.where(ok, (-b + sign * sq) / np.where(a > 0, a, 1.0), -1.0)
        good = ok & (t >= 0) & (t <= 1)
        pts = ea[good] + t[good, None] * d[good]
        angs.append(np.arctan2(pts[:, 1] - o[1], pts[:, 0] - o[0]))
        ts.append(np.stack([np.nonzero(good)[0].astype(float), t[good]], -1))
    return np.concatenate(angs), np.concatenate(ts, axis=0)


def _arc_green(o: np.ndarray, r: float, lo: float, hi: float) -> float:
    return 0.5 * (r * r * (hi - lo) + r * (o[0] * (math.sin(hi) - math.sin(lo)) - o[1] * (math.cos(hi) - math.cos(lo))))


def _inside_h(h_rel: BaseGeometry, pts: np.ndarray) -> np.ndarray:
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    return np.asarray(shapely.contains_xy(h_rel, pts[:, 0], pts[:, 1]), dtype=bool)


def clipped_area(p: ag.Pieces, b: int, lev: int, poly: np.ndarray, rho: float, captured: bool,
                 holds: BaseGeometry, ankle: np.ndarray, radius: float) -> float:
    """Exact area of region (b, lev) intersected with ``holds`` (world frame)."""
    rings = _rings(holds, ankle)
    if not rings:
        return 0.0
    h_rel = shapely.affinity.translate(holds, -ankle[0], -ankle[1])
    ea = np.concatenate([r for r in rings])
    eb = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    total = 0.0
    # primitives of dR: ('s', a, b) or ('a', centre, radius, lo, hi)
    prims: list[tuple[Any, ...]] = []
    if captured:
        prims.append(("a", np.zeros(2), radius, 0.0, TWO_PI))
    else:
        for j in np.nonzero(p.seg_keep[b, lev])[0]:
            prims.append(("s", p.seg_a[b, lev, j], p.seg_b[b, lev, j]))
        r = float(p.arc_radius[b, lev, 0])
        for k in range(2):
            for j in np.nonzero(p.arc_keep[b, lev, k])[0]:
                prims.append(("a", p.arc_center[b, 0, j], r, float(p.arc_lo[b, lev, k, j]), float(p.arc_hi[b, lev, k, j])))
        for lo, hi in ag.circle_arcs(p, b, lev):
            prims.append(("a", np.zeros(2), radius, lo, hi))
    # pieces of dR inside H
    for pr in prims:
        if pr[0] == "s":
            a, c = pr[1], pr[2]
            s, _ = _seg_params(a, c, ea, eb)
            cuts = np.unique(np.concatenate([[0.0, 1.0], s]))
            mids = a + 0.5 * (cuts[:-1] + cuts[1:])[:, None] * (c - a)
            ins = _inside_h(h_rel, mids)
            for i in np.nonzero(ins)[0]:
                p0 = a + cuts[i] * (c - a)
                p1 = a + cuts[i + 1] * (c - a)
                total += 0.5 * (p0[0] * p1[1] - p0[1] * p1[0])
        else:
            o, rr, lo, hi = pr[1], pr[2], pr[3], pr[4]
            if rr <= 0 or hi <= lo:
                continue
            angs, _ = _circle_edge(o, rr, ea, eb)
            rel = np.mod(angs - lo, TWO_PI)
            cuts = np.unique(np.concatenate([[0.0, hi - lo], rel[rel <= hi - lo]])) + lo
            mids = 0.5 * (cuts[:-1] + cuts[1:])
            ins = _inside_h(h_rel, o + rr * np.stack([np.cos(mids), np.sin(mids)], -1))
            for i in np.nonzero(ins)[0]:
                total += _arc_green(o, rr, float(cuts[i]), float(cuts[i + 1]))
    # pieces of dH inside R
    def inside_r(pts: np.ndarray) -> np.ndarray:
        ok = np.hypot(pts[:, 0], pts[:, 1]) <= radius
        if captured:
            return ok
        return ok & ag._point_in_rounded(pts[None, :, :], poly[None], (np.linalg.norm(np.roll(poly, -1, 0) - poly, axis=1) > 0)[None],
                                         np.full((1, len(pts)), rho))[0]

    for ei in range(len(ea)):
        a, c = ea[ei], eb[ei]
        cut_list: list[float] = [0.0, 1.0]
        for pr in prims:
            if pr[0] == "s":
                s, _ = _seg_params(pr[1], pr[2], a[None], c[None])
                # parameters along the H edge: recompute from the point
                for sv in s:
                    q = pr[1] + sv * (pr[2] - pr[1])
                    dd = c - a
                    cut_list.append(float(np.dot(q - a, dd) / np.dot(dd, dd)))
            else:
                o, rr, lo, hi = pr[1], pr[2], pr[3], pr[4]
                if rr <= 0:
                    continue
                angs, ts = _circle_edge(o, rr, a[None], c[None])
                rel = np.mod(angs - lo, TWO_PI)
                cut_list.extend(ts[rel <= hi - lo + 1e-12, 1].tolist())
        cu = np.unique(np.clip(cut_list, 0.0, 1.0))
        mids = a + 0.5 * (cu[:-1] + cu[1:])[:, None] * (c - a)
        ins = inside_r(mids)
        for kk in np.nonzero(ins)[0]:
            p0 = a + cu[kk] * (c - a)
            p1 = a + cu[kk + 1] * (c - a)
            total += 0.5 * (p0[0] * p1[1] - p0[1] * p1[0])
    return max(total, 0.0)


def clipped_areas(p: ag.Pieces, data: dict[str, np.ndarray], holds: BaseGeometry, radius: float) -> np.ndarray:
    """Exact areas (B, L) of all regions clipped to the footholds."""
    B, L = data["rho"].shape
    out = np.zeros((B, L))
    if holds.is_empty:
        return out
    for b in range(B):
        poly = data["wedge"][b] - data["ankle"][b]
        for lev in range(L):
            out[b, lev] = clipped_area(p, b, lev, poly, float(data["rho"][b, lev]), bool(data["captured"][b]), holds,
                                       data["ankle"][b], radius)
    return out

r"""Exact geometry of convex regions bounded by segments and circular arcs (numpy only).

Every capture region of Sec. 5.7, 6.6 and 7.6 has the form

.. math:: R = (W \oplus \mathrm{disk}(\rho)) \cap \mathrm{disk}(\mathbf c, R_{step})

with :math:`W` a convex polygon (possibly degenerate: a segment or a point), because
region B is region A offset by the lunge disk, region C is B plus the cone of lines of
sight, and the N-step regions are C offset by :math:`d_{N-1}`; Minkowski sums commute.
This module computes the exact area of such regions, batched over states and offsets,
with Green's theorem: the boundary of :math:`Q \cap D` (:math:`Q = W\oplus\mathrm{disk}(\rho)`)
is made of the pieces of :math:`\partial Q` inside :math:`D` and the arcs of
:math:`\partial D` inside :math:`Q`; each piece contributes
:math:`\tfrac12\oint x\,dy - y\,dx` in closed form (segments :math:`\tfrac12\,\mathbf p\times\mathbf q`,
arcs :math:`\tfrac12[r^2\Delta\phi + r(o_x\Delta\sin\phi - o_y\Delta\cos\phi)]`). The arcs of
:math:`\partial D` run from each exit of :math:`\partial Q` to the next entry; their total
follows from the crossing angles alone (no pairing needed), measured from a reference
direction in the widest gap between crossings.

All arrays are expressed relative to the circle centre (the ankle), which keeps the
Green sums well conditioned.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi


def _nxt(a: np.ndarray) -> np.ndarray:
    """Next vertex along axis -2 (cyclic); cheaper than np.roll."""
    return np.concatenate([a[..., 1:, :], a[..., :1, :]], axis=-2)


@dataclass(frozen=True)
class Pieces:
    """Boundary pieces of :math:`(W\\oplus\\mathrm{disk}(\\rho))\\cap\\mathrm{disk}(0, R)`.

    Shapes: batch ``(B, L)`` of states × offsets, ``m`` primitives per polygon.
    """

    seg_a: np.ndarray  # (B, L, m, 2) start of the kept part of offset edge j
    seg_b: np.ndarray  # (B, L, m, 2) end
    seg_keep: np.ndarray  # (B, L, m)
    arc_center: np.ndarray  # (B, 1, m, 2)
    arc_radius: np.ndarray  # (B, L, 1)
    arc_lo: np.ndarray  # (B, L, 2, m) absolute start angle of kept arc pieces (two per vertex arc)
    arc_hi: np.ndarray  # (B, L, 2, m)
    arc_keep: np.ndarray  # (B, L, 2, m)
    entries: np.ndarray  # (B, L, K) crossing angles where dQ enters the disk, in [0, 2 pi)
    exits: np.ndarray  # (B, L, K)
    entry_mask: np.ndarray  # (B, L, K) which entries exist
    exit_mask: np.ndarray  # (B, L, K)
    ref_angle: np.ndarray  # (B, L)
    ref_inside: np.ndarray  # (B, L) whether the circle point at ref_angle lies in Q
    radius: np.ndarray  # (B,) circle radius
    arc_pa: np.ndarray  # (B, L, 2, m, 2) arc piece start points
    arc_pb: np.ndarray  # (B, L, 2, m, 2) arc piece end points


def _point_in_rounded(pts: np.ndarray, poly: np.ndarray, valid: np.ndarray, rho: np.ndarray) -> np.ndarray:
    """dist(pts, poly) <= rho for pts (B, L, 2), poly (B, m, 2), rho (B, L)."""
    e = _nxt(poly) - poly  # (B, m, 2)
    rel = pts[:, :, None, :] - poly[:, None, :, :]  # (B, L, m, 2)
    ee = np.einsum("bmi,bmi->bm", e, e)[:, None, :]
    t = np.clip(np.einsum("blmi,bmi->blm", rel, e) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    diff = rel - t[..., None] * e[:, None]
    d2 = np.einsum("blmi,blmi->blm", diff, diff).min(axis=-1)
    crs = e[:, None, :, 0] * rel[..., 1] - e[:, None, :, 1] * rel[..., 0]
    inside = np.all((crs >= 0) | ~valid[:, None, :], axis=-1) & np.any(valid, axis=-1)[:, None]
    nx = _nxt(poly)
    area2 = (poly[..., 0] * nx[..., 1] - nx[..., 0] * poly[..., 1]).sum(-1)
    inside &= (area2 > 0)[:, None]
    return inside | (d2 <= (rho * (1 + 1e-12)) ** 2 + 1e-30)


def pieces(poly: np.ndarray, rho: np.ndarray, radius: np.ndarray) -> Pieces:
    """Boundary pieces for polygons ``poly (B, m, 2)`` (relative to the circle centre),
    offsets ``rho (B, L)`` >= 0 and circle radii ``radius (B,)``."""
    B, m, _ = poly.shape
    L = rho.shape[1]
    R = radius[:, None]  # (B, 1)
    scale = np.maximum(radius, np.abs(poly).max(axis=(1, 2)))
    e = _nxt(poly) - poly
    elen = np.hypot(e[..., 0], e[..., 1])
    valid = elen > 1e-13 * scale[:, None]
    safe = np.where(valid, elen, 1.0)
    nrm = np.stack([e[..., 1] / safe, -e[..., 0] / safe], -1)  # outward normals (B, m, 2)
    ang_n = np.arctan2(nrm[..., 1], nrm[..., 0])
    idx = np.where(valid, np.arange(m), -1)
    ff = np.maximum.accumulate(idx, axis=1)
    last = ff[:, -1:]
    prev = np.concatenate([np.broadcast_to(last, (B, 1)), ff[:, :-1]], axis=1)
    prev = np.where(prev < 0, last, prev)
    any_valid = valid.any(axis=1)
    start_ang = np.take_along_axis(ang_n, np.maximum(prev, 0), axis=1)
    span = np.mod(ang_n - start_ang + 1e-12, TWO_PI) - 1e-12
    span = np.clip(span, 0.0, math.pi)
    arc_valid = valid.copy()
    # a single point: the offset region is one full circle
    point_only = ~any_valid
    if np.any(point_only):
        arc_valid[point_only, 0] = True
        span[point_only, 0] = TWO_PI
        start_ang[point_only, 0] = 0.0

    # ---- offset edges, clipped to the disk
    off = rho[:, :, None, None] * nrm[:, None, :, :]  # (B, L, m, 2)
    s0 = poly[:, None] + off
    d = e[:, None]
    a = (elen**2)[:, None, :]
    b = np.einsum("blmi,blmi->blm", s0, np.broadcast_to(d, s0.shape))
    cc = np.einsum("blmi,blmi->blm", s0, s0) - (R**2)[:, :, None]
    disc = b * b - a * cc
    sq = np.sqrt(np.maximum(disc, 0.0))
    aa = np.where(a > 0, a, 1.0)
    t1 = (-b - sq) / aa
    t2 = (-b + sq) / aa
    lo = np.maximum(t1, 0.0)
    hi = np.minimum(t2, 1.0)
    seg_keep = valid[:, None, :] & (disc >= 0) & (lo <= hi)
    seg_a = s0 + lo[..., None] * d
    seg_b = s0 + hi[..., None] * d

    # ---- vertex arcs, clipped to the disk
    rr = rho[:, :, None]  # (B, L, 1)
    o = poly[:, None]  # (B, 1, m, 2)
    dist = np.hypot(o[..., 0], o[..., 1])  # (B, 1, m)
    psi = np.arctan2(o[..., 1], o[..., 0])
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = (R[:, :, None] ** 2 - dist**2 - rr**2) / (2.0 * rr * dist)
    kappa = np.where(dist <= 0, np.where(rr <= R[:, :, None], np.inf, -np.inf), kappa)
    whole = kappa >= 1.0
    none = kappa < -1.0
    gam = np.arccos(np.clip(kappa, -1.0, 1.0))
    phi0 = start_ang[:, None, :]
    sp = span[:, None, :]
    s = np.where(whole, 0.0, np.mod(psi + gam - phi0, TWO_PI))
    ln = np.where(whole, TWO_PI, TWO_PI - 2.0 * gam)
    lo1, hi1 = np.maximum(s, 0.0), np.minimum(sp, s + ln)
    lo2, hi2 = np.maximum(s - TWO_PI, 0.0), np.minimum(sp, s + ln - TWO_PI)
    base = arc_valid[:, None, :] & (rr > 0) & ~none & (sp > 0)
    arc_lo = np.stack([lo1, lo2], axis=2) + phi0[:, :, None, :]
    arc_hi = np.stack([hi1, hi2], axis=2) + phi0[:, :, None, :]
    arc_keep = base[:, :, None, :] & (np.stack([lo1 <= hi1, lo2 <= hi2], axis=2))

    # ---- crossings: piece ends on the circle
    tol = 1e-9 * R[:, :, None]

    def on_circle(p: np.ndarray) -> np.ndarray:
        return np.abs(np.hypot(p[..., 0], p[..., 1]) - R[:, :, None]) <= tol

    def angle(p: np.ndarray) -> np.ndarray:
        return np.arctan2(p[..., 1], p[..., 0])

    ent_sm = seg_keep & on_circle(seg_a)
    ext_sm = seg_keep & on_circle(seg_b)
    pa = o[:, :, None] + rr[..., None, None] * np.stack([np.cos(arc_lo), np.sin(arc_lo)], -1)
    pb = o[:, :, None] + rr[..., None, None] * np.stack([np.cos(arc_hi), np.sin(arc_hi)], -1)
    tol4 = tol[:, :, None]
    oc_a = np.abs(np.hypot(pa[..., 0], pa[..., 1]) - R[:, :, None, None]) <= tol4
    oc_b = np.abs(np.hypot(pb[..., 0], pb[..., 1]) - R[:, :, None, None]) <= tol4
    entry_mask = np.concatenate([ent_sm, (arc_keep & oc_a).reshape(B, L, 2 * m)], axis=-1)
    exit_mask = np.concatenate([ext_sm, (arc_keep & oc_b).reshape(B, L, 2 * m)], axis=-1)
    entries = np.mod(np.concatenate([angle(seg_a), angle(pa).reshape(B, L, 2 * m)], axis=-1), TWO_PI)
    exits = np.mod(np.concatenate([angle(seg_b), angle(pb).reshape(B, L, 2 * m)], axis=-1), TWO_PI)
    entries = np.where(entry_mask, entries, 0.0)
    exits = np.where(exit_mask, exits, 0.0)

    allc = np.concatenate([entries, exits], axis=-1)
    isn = ~np.concatenate([entry_mask, exit_mask], axis=-1)
    cnt = allc.shape[-1] - np.sum(isn, axis=-1)
    kmax = max(int(cnt.max()) if cnt.size else 0, 1)
    # sort with +inf for "no crossing" (far faster than sorting NaNs), keep the first kmax columns
    srt = np.sort(np.where(isn, np.inf, allc), axis=-1)[..., :kmax]
    first = srt[..., :1]
    nxt = np.concatenate([srt[..., 1:], np.full_like(first, np.inf)], axis=-1)
    last_idx = np.maximum(cnt - 1, 0)[..., None]
    lastv = np.take_along_axis(srt, last_idx, axis=-1)
    with np.errstate(invalid="ignore"):
        gaps = nxt - srt
        wrap_gap = first + TWO_PI - lastv
        gaps = np.where(np.isfinite(gaps), gaps, -np.inf)
        gi = np.argmax(gaps, axis=-1)[..., None]
        gbest = np.take_along_axis(gaps, gi, axis=-1)
        mid_in = np.take_along_axis(srt, gi, axis=-1) + 0.5 * gbest
        mid_wrap = lastv + 0.5 * wrap_gap
    ref = np.where(wrap_gap >= gbest, mid_wrap, mid_in)[..., 0]
    ref = np.where(cnt > 0, np.mod(ref, TWO_PI), 0.0)
    ref_pt = R[..., None] * np.stack([np.cos(ref), np.sin(ref)], -1)  # (B, L, 2)
    ref_inside = _point_in_rounded(ref_pt, poly, valid, rho)
    return Pieces(seg_a, seg_b, seg_keep, o, rr, arc_lo, arc_hi, arc_keep, entries, exits, entry_mask, exit_mask, ref, ref_inside,
                  radius, pa, pb)


def area(p: Pieces) -> np.ndarray:
    """Exact area (B, L) of the regions described by ``p`` (Green's theorem)."""
    segc = 0.5 * (p.seg_a[..., 0] * p.seg_b[..., 1] - p.seg_a[..., 1] * p.seg_b[..., 0])
    total = np.where(p.seg_keep, segc, 0.0).sum(-1)
    r = p.arc_radius[..., None]  # (B, L, 1, 1)
    ox = p.arc_center[..., 0][:, :, None, :]
    oy = p.arc_center[..., 1][:, :, None, :]
    # r (o_x (sin b - sin a) - o_y (cos b - cos a)) = o x (P_b - P_a) with the arc's end points P
    dp = p.arc_pb - p.arc_pa
    arcc = 0.5 * (r * r * (p.arc_hi - p.arc_lo) + ox * dp[..., 1] - oy * dp[..., 0])
    total = total + np.where(p.arc_keep, arcc, 0.0).sum(axis=(-1, -2))
    R = p.radius[:, None]
    ref = p.ref_angle[..., None]
    rel_e = p.entries - ref
    rel_e = np.where(rel_e < 0, rel_e + TWO_PI, rel_e)
    rel_x = p.exits - ref
    rel_x = np.where(rel_x < 0, rel_x + TWO_PI, rel_x)
    circ = 0.5 * R**2 * ((rel_e * p.entry_mask).sum(-1) - (rel_x * p.exit_mask).sum(-1)) + math.pi * R**2 * p.ref_inside
    return np.maximum(total + circ, 0.0)


def arc_samples(lo: float, hi: float, r: float, chord_tol: float) -> np.ndarray:
    """Angles sampling an arc so that every chord deviates from it by at most ``chord_tol``."""
    if r <= 0 or hi <= lo:
        return np.array([lo, hi]) if hi > lo else np.array([lo])
    step = 2.0 * math.acos(max(-1.0, 1.0 - chord_tol / r)) if chord_tol < 2 * r else math.pi / 2
    step = min(step, math.pi / 8)
    n = max(1, math.ceil((hi - lo) / step))
    return np.linspace(lo, hi, n + 1)


def boundary_points(p: Pieces, b: int, lev: int, chord_tol: float) -> np.ndarray:
    """Points on the boundary of region (b, lev), dense enough for ``chord_tol`` (m).

    The convex hull of these points is the inscribed polygon of the (convex) region.
    """
    pts: list[np.ndarray] = []
    keep = p.seg_keep[b, lev]
    pts.append(p.seg_a[b, lev][keep])
    pts.append(p.seg_b[b, lev][keep])
    r = float(p.arc_radius[b, lev, 0])
    centers = p.arc_center[b, 0]
    for piece in range(2):
        for j in np.nonzero(p.arc_keep[b, lev, piece])[0]:
            th = arc_samples(float(p.arc_lo[b, lev, piece, j]), float(p.arc_hi[b, lev, piece, j]), r, chord_tol)
            pts.append(centers[j] + r * np.stack([np.cos(th), np.sin(th)], -1))
    # arcs of the step circle inside Q: from each exit CCW to the next entry
    R = float(p.radius[b])
    ent = np.sort(p.entries[b, lev][p.entry_mask[b, lev]])
    ext = p.exits[b, lev][p.exit_mask[b, lev]]
    if len(ent) == 0 and bool(p.ref_inside[b, lev]):
        th = arc_samples(0.0, TWO_PI, R, chord_tol)
        pts.append(R * np.stack([np.cos(th), np.sin(th)], -1))
    elif len(ent):
        for x in ext:
            later = ent[ent >= x - 1e-15]
            nxt = later[0] if len(later) else ent[0] + TWO_PI
            if nxt - x > 1e-12:
                th = arc_samples(float(x), float(nxt), R, chord_tol)
                pts.append(R * np.stack([np.cos(th), np.sin(th)], -1))
    return np.concatenate(pts, axis=0) if pts else np.zeros((0, 2))


def circle_arcs(p: Pieces, b: int, lev: int) -> list[tuple[float, float]]:
    """Arcs (start, end angle, CCW) of the step circle on the boundary of region (b, lev)."""
    ent = np.sort(p.entries[b, lev][p.entry_mask[b, lev]])
    ext = p.exits[b, lev][p.exit_mask[b, lev]]
    if len(ent) == 0:
        return [(0.0, TWO_PI)] if bool(p.ref_inside[b, lev]) else []
    out = []
    for x in ext:
        later = ent[ent >= x - 1e-15]
        nxt = later[0] if len(later) else ent[0] + TWO_PI
        if nxt - x > 1e-12:
            out.append((float(x), float(nxt)))
    return out

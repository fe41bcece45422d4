"""Compiled kernels (numba) for the exact capturability margins of single states.

The same construction as :mod:`capturability._geometry` and :mod:`capturability._arcgeom`
(region A, the cone of lines of sight, the wedge as a Minkowski sum, and the exact area
of the wedge offset by each :math:`d_{N-1}` and clipped to the step circle, by Green's
theorem), written as scalar loops so that one state costs microseconds instead of the
fixed overhead of a few hundred small numpy calls. :func:`single` and :func:`batch` take the
states' fields (validated once in :func:`capturability._fast_capture.region_margins`).
The numpy path stays the reference; the tests require both to agree to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi
Bufs = tuple[np.ndarray, ...]  # scratch buffers (see _scratch)
FAN_PIECES = 2


@njit(cache=True)
def _fan_angles(fan: np.ndarray, a0: float, phi: float, length: float) -> int:
    """Fan of the cone of directions [a0, a0 + phi] into ``fan`` (same layout as _geometry.fan_from_angles);
    returns its number of vertices."""
    fan[0, 0] = 0.0
    fan[0, 1] = 0.0
    fan[1, 0] = length * math.cos(a0)
    fan[1, 1] = length * math.sin(a0)
    rmid = length / math.cos(phi / (2 * FAN_PIECES))
    for j in range(FAN_PIECES):
        mid = a0 + (j + 0.5) * phi / FAN_PIECES
        fan[2 + j, 0] = rmid * math.cos(mid)
        fan[2 + j, 1] = rmid * math.sin(mid)
    fan[FAN_PIECES + 2, 0] = length * math.cos(a0 + phi)
    fan[FAN_PIECES + 2, 1] = length * math.sin(a0 + phi)
    return FAN_PIECES + 3


@njit(cache=True, inline="always")
def _wedge(cx: float, cy: float, radius: float, foot: np.ndarray, k: float, length: float, mode: int, a_0: float,
           phi_0: float, bufs: Bufs, ox: float = 0.0, oy: float = 0.0) -> np.ndarray:
    """Wedge polygon W (region C = W ⊕ disk(delta)) of one state, world frame: a view of the buffer ``bufs[2]``.

    ``mode`` 0: the cone of lines of sight from the foot through the lunge disk about ``(cx, cy)``
    (not 0-step capturable); 1: the cone of directions [a_0, a_0 + phi_0] (a 0-step capturable
    state on the foot's boundary, ``(cx, cy)`` the point on it); 2: the point cone (point foot).
    ``bufs`` are the scratch buffers of :func:`_scratch` (no allocation per state); the polygon is
    stored relative to the point (ox, oy).
    """
    a_buf, fan_buf, w_buf, work, ints = bufs
    n = foot.shape[0]
    a = a_buf[:n]  # region A, (1 + k) c - k f, put there by _prepare
    if mode == 1:
        nf = _fan_angles(fan_buf, a_0, phi_0, length)
    elif mode == 2:
        fan_buf[:2] = 0.0
        nf = 2
    else:
        nf = _fan_generic(fan_buf, cx, cy, radius, foot, length)
    return _sum(a, fan_buf[:nf], work, ints, w_buf, ox, oy)


@njit(cache=True)
def _centre_dir(x: float, y: float, foot: np.ndarray) -> tuple[float, float, float]:
    """Unit direction from the mean of the foot's vertices to (x, y) (zero if they coincide) and the distance."""
    n = foot.shape[0]
    mx = 0.0
    my = 0.0
    for i in range(n):
        mx += foot[i, 0]
        my += foot[i, 1]
    rx = x - mx / n
    ry = y - my / n
    rn = math.sqrt(rx * rx + ry * ry)
    if rn > 0:
        rx /= rn
        ry /= rn
    return rx, ry, rn


@njit(cache=True)
def _fan_generic(fan: np.ndarray, x: float, y: float, radius: float, foot: np.ndarray, length: float) -> int:
    """Fan of the cone of lines of sight into ``fan`` (same layout as _geometry.cone_fan); returns its
    number of vertices.

    The extreme lines of sight from the foot's vertices through the lunge disk about (x, y) (the
    tangents to it; with no disk, the directions to (x, y)) are found by cross products (the cone is
    narrower than pi: the disk misses the foot). The fan's directions are then those unit vectors,
    their bisector and the quarter directions (square roots only); a cone wider than about 150 degrees
    takes the angles and their cosines and sines instead.
    """
    n = foot.shape[0]
    fan[0, 0] = 0.0
    fan[0, 1] = 0.0
    if n == 1 and not radius > 0:
        rx, ry, rn = _centre_dir(x, y, foot)
        if not rn > 0:
            rx = 1.0
        fan[1, 0] = length * rx
        fan[1, 1] = length * ry
        return 2
    if radius > 0:
        # the tangents from the vertices to the lunge disk: w turned by -half (l) and by +half (u)
        tlx = tly = thx = thy = 0.0
        for i in range(n):
            wx = x - foot[i, 0]
            wy = y - foot[i, 1]
            # the tangents scaled by |w| (one square root): only their directions are compared, and the
            # extreme ones normalised after the loop
            cs = math.sqrt(max(wx * wx + wy * wy - radius * radius, 0.0))
            lx = cs * wx + radius * wy
            ly = -radius * wx + cs * wy
            ux = cs * wx - radius * wy
            uy = radius * wx + cs * wy
            if i == 0 or tlx * ly - tly * lx < 0:
                tlx = lx
                tly = ly
            if i == 0 or thx * uy - thy * ux > 0:
                thx = ux
                thy = uy
    else:
        ilo = 0
        ihi = 0
        for i in range(1, n):
            wx = x - foot[i, 0]
            wy = y - foot[i, 1]
            if (x - foot[ilo, 0]) * wy - (y - foot[ilo, 1]) * wx < 0:
                ilo = i
            if (x - foot[ihi, 0]) * wy - (y - foot[ihi, 1]) * wx > 0:
                ihi = i
        tlx = x - foot[ilo, 0]
        tly = y - foot[ilo, 1]
        thx = x - foot[ihi, 0]
        thy = y - foot[ihi, 1]
    nl = math.sqrt(tlx * tlx + tly * tly)
    nh = math.sqrt(thx * thx + thy * thy)
    tlx /= nl
    tly /= nl
    thx /= nh
    thy /= nh
    sx = tlx + thx
    sy = tly + thy
    s2 = sx * sx + sy * sy
    if FAN_PIECES == 2 and tlx * thy - tly * thx >= 0.0 and s2 > 0.25:
        sn_ = math.sqrt(s2)
        mx = sx / sn_  # the bisector, lo + phi / 2
        my = sy / sn_
        ax = tlx + mx  # lo + phi / 4
        ay = tly + my
        na = math.sqrt(ax * ax + ay * ay)
        ax /= na
        ay /= na
        bx = mx + thx  # lo + 3 phi / 4
        by = my + thy
        nb = math.sqrt(bx * bx + by * by)
        bx /= nb
        by /= nb
        rmid = length / (tlx * ax + tly * ay)  # length / cos(phi / 4)
        fan[1, 0] = length * tlx
        fan[1, 1] = length * tly
        fan[2, 0] = rmid * ax
        fan[2, 1] = rmid * ay
        fan[3, 0] = rmid * bx
        fan[3, 1] = rmid * by
        fan[4, 0] = length * thx
        fan[4, 1] = length * thy
        return FAN_PIECES + 3
    # a wide cone: by angles (relative to the direction r from the foot's centre, so that lo <= hi)
    rx, ry, rn = _centre_dir(x, y, foot)
    lo = math.atan2(rx * tly - ry * tlx, rx * tlx + ry * tly)
    hi = math.atan2(rx * thy - ry * thx, rx * thx + ry * thy)
    if hi < lo:
        lo, hi = hi, lo
    base = math.atan2(ry, rx)
    phi = hi - lo
    a0 = base + lo
    a1 = base + hi
    fan[1, 0] = length * math.cos(a0)
    fan[1, 1] = length * math.sin(a0)
    rmid = length / math.cos(phi / (2 * FAN_PIECES))
    for j in range(FAN_PIECES):
        mid = base + lo + (j + 0.5) * phi / FAN_PIECES
        fan[2 + j, 0] = rmid * math.cos(mid)
        fan[2 + j, 1] = rmid * math.sin(mid)
    fan[FAN_PIECES + 2, 0] = length * math.cos(a1)
    fan[FAN_PIECES + 2, 1] = length * math.sin(a1)
    return FAN_PIECES + 3


@njit(cache=True)
def _pseudo_angle(x: float, y: float) -> float:
    """A number in [0, 4) increasing with the angle atan2(y, x) mod 2 pi (no transcendental function)."""
    if y >= 0.0:
        if x >= 0.0:
            return y / (x + y) if x + y > 0.0 else 0.0
        return 1.0 - x / (y - x)
    if x < 0.0:
        return 2.0 - y / (-x - y)
    return 3.0 + x / (x - y)


@njit(cache=True, inline="always")
def _collect(a: np.ndarray, ex: np.ndarray, ey: np.ndarray, key: np.ndarray, tail: np.ndarray, off: int,
             half: bool) -> int:
    """Non-zero edges of polygon ``a`` stored from ``off``: vector, key, tail vertex; returns their number. The key
    is the pseudo-angle (:func:`_pseudo_angle`), or with ``half`` the half of the plane of the edge's direction
    (0: angle in [0, pi), the pseudo-angles [0, 2); 1: [pi, 2 pi))."""
    n = a.shape[0]
    cnt = 0
    for i in range(n):
        j = i + 1 if i + 1 < n else 0
        dx = a[j, 0] - a[i, 0]
        dy = a[j, 1] - a[i, 1]
        if dx == 0.0 and dy == 0.0:
            continue
        ex[off + cnt] = dx
        ey[off + cnt] = dy
        if half:
            key[off + cnt] = 0.0 if dy > 0.0 or (dy == 0.0 and dx > 0.0) else 1.0
        else:
            key[off + cnt] = _pseudo_angle(dx, dy)
        tail[off + cnt] = i
        cnt += 1
    return cnt


@njit(cache=True)
def _edges(a: np.ndarray, ex: np.ndarray, ey: np.ndarray, ang: np.ndarray, tail: np.ndarray, off: int) -> tuple[int, int]:
    """Non-zero edges of polygon ``a`` stored from ``off`` (:func:`_collect`, by pseudo-angle).

    Returns their number and the position (relative to ``off``) where the cyclic sequence of
    angles starts: after its largest drop, so that a tie between the first and the last edge (the
    half-plane fan) or round-off cannot put an edge out of order."""
    cnt = _collect(a, ex, ey, ang, tail, off, False)
    start = 0
    drop = -1e300
    for t in range(cnt):
        d = ang[off + (t - 1 if t > 0 else cnt - 1)] - ang[off + t]
        if d > drop:
            drop = d
            start = t
    return cnt, start


@njit(cache=True)
def _edges_half(a: np.ndarray, ex: np.ndarray, ey: np.ndarray, half: np.ndarray, tail: np.ndarray) -> tuple[int, int]:
    """Non-zero edges of the convex polygon ``a`` (from 0, :func:`_collect` by half-plane); returns their number and
    the position where the cyclic sequence starts (the one edge of the upper half after one of the lower), or -1
    when that place is not unique (round-off in a degenerate polygon: :func:`_edges` then)."""
    cnt = _collect(a, ex, ey, half, tail, 0, True)
    start = -1
    for t in range(cnt):
        if half[t] == 0.0 and half[t - 1 if t > 0 else cnt - 1] == 1.0:
            if start >= 0:
                return cnt, -1
            start = t
    return cnt, start


@njit(cache=True, inline="always")
def _sum(a: np.ndarray, fan: np.ndarray, work: np.ndarray, ints: np.ndarray, out: np.ndarray, ox: float = 0.0,
         oy: float = 0.0) -> np.ndarray:
    """Minkowski sum of the convex CCW polygon a (or a point) and the fan (or a segment): a view of ``out``.

    Edges are merged by angle (the classic O(n + m) construction, as _geometry.minkowski_sum);
    both edge sequences are already cyclically sorted, so no sort is needed. The polygon's sequence
    starts where the directions pass from the lower half-plane to the upper (sign tests only), the
    fan's after its largest drop of pseudo-angle; two edges are compared by their half-planes, then by
    their cross product (the order of the pseudo-angles, without a division per edge). Zero-length edges
    add nothing and are left out; a polygon whose edges all vanish is a point. ``work`` (>= 3 rows
    of n + m), ``ints`` (>= n + m) and ``out`` (>= n + m rows) are scratch buffers; the sum is stored
    relative to the point (ox, oy).
    """
    n = a.shape[0]
    m = fan.shape[0]
    ex = work[0]  # edge vectors and pseudo-angles
    ey = work[1]
    ang = work[2]
    tail = ints
    na, sa = _edges_half(a, ex, ey, ang, tail)
    if sa < 0:
        na, sa = _edges(a, ex, ey, ang, tail, 0)
        for t in range(na):
            ang[t] = 0.0 if ang[t] < 2.0 else 1.0
    if na == 0:  # a point
        for i in range(m):
            out[i, 0] = (fan[i, 0] + a[0, 0]) - ox
            out[i, 1] = (fan[i, 1] + a[0, 1]) - oy
        return out[:m]
    nf, sf = _edges(fan, ex, ey, ang, tail, na)
    for t in range(na, na + nf):
        ang[t] = 0.0 if ang[t] < 2.0 else 1.0  # the half-planes, as those of the polygon's edges
    if nf == 0:
        for i in range(n):
            out[i, 0] = (a[i, 0] + fan[0, 0]) - ox
            out[i, 1] = (a[i, 1] + fan[0, 1]) - oy
        return out[:n]
    ia = tail[sa]
    iq = tail[na + sf]
    out[0, 0] = (a[ia, 0] + fan[iq, 0]) - ox
    out[0, 1] = (a[ia, 1] + fan[iq, 1]) - oy
    i = 0
    j = 0
    for s in range(na + nf - 1):
        ea = sa + i if sa + i < na else sa + i - na  # (sa + i) mod na, no division
        ef = sf + j if sf + j < nf else sf + j - nf
        if j == nf or (i < na and (ang[ea] < ang[na + ef] or (ang[ea] == ang[na + ef]
                                                              and ex[ea] * ey[na + ef] - ey[ea] * ex[na + ef] >= 0.0))):
            ia = tail[ea] + 1 if tail[ea] + 1 < n else 0  # the head of the edge (zero-length edges: the same point)
            i += 1
        else:
            iq = tail[na + ef] + 1 if tail[na + ef] + 1 < m else 0
            j += 1
        # each vertex as the sum of its two vertices, not a running sum of the edges: a running sum carries the
        # round-off of the far vertices (~1e-16 of the fan's length) back to the vertices next to the apex, which
        # turned the wrong way where region A is tiny (k ~ 1e-9; test_near_wedge_areas_equal_the_definitions)
        out[s + 1, 0] = (a[ia, 0] + fan[iq, 0]) - ox
        out[s + 1, 1] = (a[ia, 1] + fan[iq, 1]) - oy
    return out[:na + nf]


@njit(cache=True)
def _inside_rounded(x: float, y: float, p: np.ndarray, valid: np.ndarray, any_valid: bool, area2: float, rho: float) -> bool:
    """Whether (x, y) lies in P ⊕ disk(rho): inside the polygon P (a proper one: some valid edge and a
    positive area), or within rho (to a relative 1e-12) of its boundary. The inside test first (cross
    products only); the distances only when it fails, stopping at the first edge close enough."""
    m = p.shape[0]
    if any_valid and area2 > 0:
        inside = True
        for j in range(m):
            if valid[j]:
                jn = j + 1 if j + 1 < m else 0
                if (p[jn, 0] - p[j, 0]) * (y - p[j, 1]) - (p[jn, 1] - p[j, 1]) * (x - p[j, 0]) < 0:
                    inside = False
                    break
        if inside:
            return True
    lim = (rho * (1 + 1e-12)) ** 2 + 1e-30
    for j in range(m):
        jn = j + 1 if j + 1 < m else 0
        ex = p[jn, 0] - p[j, 0]
        ey = p[jn, 1] - p[j, 1]
        rx = x - p[j, 0]
        ry = y - p[j, 1]
        ee = ex * ex + ey * ey
        cr = ex * ry - ey * rx
        if cr * cr > lim * ee * (1.0 + 1e-9):  # the edge's line (so the edge too) is farther than rho: no division
            continue
        t = (rx * ex + ry * ey) / ee if ee > 0 else 0.0
        t = min(max(t, 0.0), 1.0)
        dx = rx - t * ex
        dy = ry - t * ey
        if dx * dx + dy * dy <= lim:
            return True
    return False


@njit(cache=True)
def _record(cross: np.ndarray, cross_kind: np.ndarray, nc: int, x: float, y: float, R: float, tol: float, kind: int) -> int:
    """Append (x, y) as a crossing of the step circle (kind +1 entry, -1 exit) if it lies on it: its
    pseudo-angle (:func:`_pseudo_angle`, for the order along the circle) and the point, rows 0-2 of ``cross``."""
    r2 = x * x + y * y
    if (R - tol) * (R - tol) <= r2 <= (R + tol) * (R + tol):
        cross[0, nc] = _pseudo_angle(x, y)
        cross[1, nc] = x
        cross[2, nc] = y
        cross_kind[nc] = kind
        return nc + 1
    return nc


@njit(cache=True)
def _edge_frame(p: np.ndarray, R: float, elen: np.ndarray, nx: np.ndarray, ny: np.ndarray,
                valid: np.ndarray) -> tuple[bool, int, float]:
    """Length, outer unit normal and validity (not of zero length up to round-off: relative to the largest
    of R and the coordinates) of every edge of the polygon ``p``; returns whether any edge is valid, the
    last valid one and twice the signed area."""
    m = p.shape[0]
    scale = R
    for j in range(m):
        scale = max(scale, abs(p[j, 0]), abs(p[j, 1]))
    area2 = 0.0
    any_valid = False
    last = -1
    for j in range(m):
        jn = j + 1 if j + 1 < m else 0
        ex = p[jn, 0] - p[j, 0]
        ey = p[jn, 1] - p[j, 1]
        area2 += p[j, 0] * p[jn, 1] - p[jn, 0] * p[j, 1]
        ln = math.sqrt(ex * ex + ey * ey)
        elen[j] = ln
        valid[j] = ln > 1e-13 * scale
        s = ln if valid[j] else 1.0
        nx[j] = ey / s
        ny[j] = -ex / s
        if valid[j]:
            any_valid = True
            last = j
    return any_valid, last, area2


@njit(cache=True)
def _kappa(dj: float, rho: float, R: float) -> float:
    """Cosine of the half-angle (seen from the vertex) of the part of the circle of radius rho about a
    vertex at distance dj from the centre that lies inside disk(0, R): < -1 none, >= 1 all of it."""
    if dj <= 0:
        return math.inf if rho <= R else -math.inf
    return (R * R - dj * dj - rho * rho) / (2.0 * rho * dj)


@njit(cache=True)
def _window(kappa: float, psi: float, phi0: float) -> tuple[float, float]:
    """Start (from the angle phi0) and length of the angular window of the vertex circle inside the step
    disk: centred on the direction psi of the vertex, the half-width acos(kappa) short of a full turn."""
    if kappa >= 1.0:
        return 0.0, TWO_PI
    gam = math.acos(min(max(kappa, -1.0), 1.0))
    s = psi + gam - phi0  # in [-2 pi, 3 pi]: mod 2 pi by one addition (the value of s % TWO_PI, no fmod call)
    if s < 0.0:
        s += TWO_PI
    elif s >= TWO_PI:
        s -= TWO_PI  # exact (Sterbenz), as fmod
    return s, TWO_PI - 2.0 * gam


@njit(cache=True)
def _piece(s: float, ln: float, sp: float, piece: int) -> tuple[float, float]:
    """The two parts (piece 0, 1) of the window [s, s + ln) (mod 2 pi) within the arc [0, sp]: lo, hi (empty if lo > hi)."""
    if piece == 0:
        return max(s, 0.0), min(sp, s + ln)
    return max(s - TWO_PI, 0.0), min(sp, s + ln - TWO_PI)


@njit(cache=True)
def _clip_edge(p: np.ndarray, j: int, jn: int, rho: float, nx: float, ny: float, elen: float,
               R: float) -> tuple[bool, float, float, float, float]:
    """The edge p_j p_jn offset by rho along its outer normal (nx, ny), clipped to the disk(0, R):
    whether a part is inside, and its ends (the chord of the line through the disk, by the roots of
    a quadratic in the edge parameter)."""
    s0x = p[j, 0] + rho * nx
    s0y = p[j, 1] + rho * ny
    dx = p[jn, 0] - p[j, 0]
    dy = p[jn, 1] - p[j, 1]
    a = elen * elen
    b = s0x * dx + s0y * dy
    c = s0x * s0x + s0y * s0y - R * R
    disc = b * b - a * c
    if disc < 0:
        return False, 0.0, 0.0, 0.0, 0.0
    sq = math.sqrt(disc)
    lo = max((-b - sq) / a, 0.0)
    hi = min((-b + sq) / a, 1.0)
    if lo > hi:
        return False, 0.0, 0.0, 0.0, 0.0
    return True, s0x + lo * dx, s0y + lo * dy, s0x + hi * dx, s0y + hi * dy


@njit(cache=True)
def _trim(w: np.ndarray, lim: float, out: np.ndarray) -> tuple[np.ndarray, float]:
    """The convex CCW polygon ``w`` with the same part in the disk(0, lim): runs of vertices beyond
    ``lim`` replaced by chords whose outer half-planes miss that disk (greedily, each chord as long as
    it may be: the chain between two vertices of a convex polygon lies beyond their chord), so that
    (w ⊕ disk(rho)) ∩ disk(0, R) is unchanged for rho <= lim - R. Returns the polygon (``w`` itself
    or a view of ``out``) and the largest absolute coordinate of ``w`` (the scale of _edge_frame)."""
    m = w.shape[0]
    scale = 0.0
    lim2 = lim * lim
    s = -1  # a vertex within the disk
    n_far = 0
    for j in range(m):
        scale = max(scale, abs(w[j, 0]), abs(w[j, 1]))
        if w[j, 0] * w[j, 0] + w[j, 1] * w[j, 1] > lim2:
            n_far += 1
        elif s < 0:
            s = j
    if n_far < 2 or s < 0:
        return w, scale
    c = 0
    cur = -1  # the last vertex kept beyond the disk (-1: the last kept is within it)
    for t in range(m):
        j = s + t if s + t < m else s + t - m
        if w[j, 0] * w[j, 0] + w[j, 1] * w[j, 1] <= lim2:
            cur = -1
        elif cur >= 0:
            jn = j + 1 if j + 1 < m else 0  # drop j if the chord cur -> jn leaves the disk on its inner side
            dx = w[jn, 0] - w[cur, 0]
            dy = w[jn, 1] - w[cur, 1]
            h = dy * w[cur, 0] - dx * w[cur, 1]  # |chord| times the signed distance of its line from the centre
            if h > 0.0 and h * h > lim2 * (dx * dx + dy * dy) * (1.0 + 1e-9):
                continue
            cur = j
        else:
            cur = j
        out[c, 0] = w[j, 0]
        out[c, 1] = w[j, 1]
        c += 1
    return out[:c], scale


AREA_ROWS = 12  # per-piece rows of the scratch buffer of _areas
#: angle (rad) between two crossings of the step circle below which they are taken as one place (a
#: tangency or a junction of two pieces on the circle): the side of the circle is then tested directly
ISOLATED = 1e-9
#: cosine of the turn of the normals (about 168.5 degrees, short of the wrap of atan2 at 180) that a run of
#: vertex arcs may not reach (_areas)
RUN_COS = -0.98
#: |argument| (rad) of the crossings' product below which the circle's term is summed angle by angle (_areas)
BRANCH_TOL = 1e-6


@njit(cache=True)
def _gap_point(t: float) -> tuple[float, float]:
    """Unit vector of pseudo-angle ``t`` (the inverse of :func:`_pseudo_angle`, ``t`` taken mod 4)."""
    t = t % 4.0
    qd = min(int(t), 3)
    f = t - qd
    if qd == 0:
        x, y = 1.0 - f, f
    elif qd == 1:
        x, y = -f, 1.0 - f
    elif qd == 2:
        x, y = f - 1.0, -f
    else:
        x, y = f, f - 1.0
    n = math.sqrt(x * x + y * y)
    return x / n, y / n


@njit(cache=True)
def _areas(p: np.ndarray, rhos: np.ndarray, R: float, scale: float, bufs: Bufs, out: np.ndarray) -> None:
    """Exact areas of (P ⊕ disk(rho)) ∩ disk(0, R) for each rho into ``out`` (P relative to the circle centre).

    The Green terms of :func:`capturability._arcgeom.area`. What depends only on P is computed
    once; an offset edge or vertex arc that lies inside the circle (clear of it by twice the
    crossing tolerance) contributes its closed form, :math:`\\tfrac12(\\mathbf p_j\\times\\mathbf p_{j+1}
    + \\rho\\,|e_j|)` and :math:`\\tfrac12(\\rho^2\\Delta\\phi_j + \\rho\\,\\mathbf p_j\\times(\\mathbf n_j - \\mathbf n_{j-1}))`,
    with no square root or angle; only the pieces near the circle are clipped as in the reference.

    The pieces are sorted once for all levels (the rho of the levels between their least and
    largest): a piece inside the circle at every level (an edge: both offset ends inside at the
    least and the largest rho, since the squared distance of an offset end is convex in rho; an
    arc: its farthest point inside at the largest rho) goes into sums, so that its closed form at
    each level is a polynomial in rho; a piece outside at every level (an edge whose offset line
    misses the circle at every rho; an arc whose disk misses it at the largest rho) is dropped; only
    the others are visited per level, as before. ``scale`` (>= R, m) is the scale of the validity of
    the edges (:func:`_edge_frame`). ``bufs`` are the scratch buffers of :func:`_scratch`.
    """
    m = p.shape[0]
    work, flags, ints, cross = bufs[0], bufs[1], bufs[2], bufs[3]
    elen = work[0, :m]
    nx = work[1, :m]
    ny = work[2, :m]
    h = work[3, :m]  # n_j . p_j: signed distance of the edge line from the centre
    d2 = work[4, :m]
    dist = work[5, :m]
    segc = work[6, :m]
    span = work[7, :m]
    psi = work[8, :m]
    phi0 = work[9, :m]
    valid = flags[0, :m]
    arc_valid = flags[1, :m]
    far_in = flags[2, :m]  # the arc's farthest point from the centre (direction p_j) within it
    near_in = flags[3, :m]  # ... its nearest point (direction -p_j)
    hpv = work[10, :m]  # p_j . n_prev and p_j . n_j
    hjv = work[11, :m]
    prv = ints[:m]
    cross_kind = ints[m:7 * m + 2]
    e_mix = ints[7 * m + 2:8 * m + 2]  # the edges and arcs visited per level
    a_mix = ints[8 * m + 2:9 * m + 2]
    # the edge frame (as _edge_frame, ``scale`` already the largest coordinate) and the per-edge quantities,
    # the previous valid edge of each vertex (before the first valid edge: the last one, set after the loop)
    area2 = 0.0
    any_valid = False
    last = -1
    for j in range(m):
        jn = j + 1 if j + 1 < m else 0
        ex = p[jn, 0] - p[j, 0]
        ey = p[jn, 1] - p[j, 1]
        area2 += p[j, 0] * p[jn, 1] - p[jn, 0] * p[j, 1]
        ln = math.sqrt(ex * ex + ey * ey)
        elen[j] = ln
        vj = ln > 1e-13 * scale
        valid[j] = vj
        sj = ln if vj else 1.0
        nx[j] = ey / sj
        ny[j] = -ex / sj
        prv[j] = last
        psi[j] = 1e300  # angle of p_j and of the previous normal, on first use
        arc_valid[j] = vj
        if vj:
            any_valid = True
            last = j
        segc[j] = 0.5 * (p[j, 0] * p[jn, 1] - p[jn, 0] * p[j, 1])
        h[j] = nx[j] * p[j, 0] + ny[j] * p[j, 1]
        d2[j] = p[j, 0] * p[j, 0] + p[j, 1] * p[j, 1]  # (the distance |p_j| only for the arcs visited per level)
    # vertex arcs: from the normal of the previous valid edge to that of edge j (span in [0, pi])
    for j in range(m):
        if prv[j] >= 0:
            break
        prv[j] = last if last >= 0 else 0
    point_only = not any_valid
    if point_only:
        arc_valid[0] = True
    L = rhos.shape[0]
    tol = 1e-9 * R
    r_in = R - 2.0 * tol
    r_in2 = r_in * r_in
    r_out2 = (R + 2.0 * tol) * (R + 2.0 * tol)
    r_far = R + 2.0 * tol
    rlo = rhos[0]
    rhi = rhos[0]
    for lev in range(1, L):
        rlo = min(rlo, rhos[lev])
        rhi = max(rhi, rhos[lev])
    # edges: inside at every level (sums), outside at every level (dropped), or visited per level
    seg_in = 0.0  # sum of p_j x p_j+1 / 2 over the edges inside at every level
    len_in = 0.0  # ... and of their lengths
    n_in = 0
    ne = 0
    qlo = rlo * rlo
    qhi = rhi * rhi
    for j in range(m):
        if not valid[j]:
            continue
        jn = j + 1 if j + 1 < m else 0
        ql = 2.0 * rlo * h[j] + qlo
        qh = 2.0 * rhi * h[j] + qhi
        if d2[j] + ql < r_in2 and d2[jn] + ql < r_in2 and d2[j] + qh < r_in2 and d2[jn] + qh < r_in2:
            seg_in += segc[j]
            len_in += elen[j]
            n_in += 1
            continue
        if h[j] + rlo > r_far or h[j] + rhi < -r_far:  # the offset line misses the circle at every level
            continue
        e_mix[ne] = j
        ne += 1
    # vertex arcs (none when rho = 0 at a level: that level skips them, as a point they add nothing)
    span_in = 0.0  # sum of the spans of the arcs inside at every level
    cross_in = 0.0  # ... and of p_j x (n_j - n_prev)
    na = 0
    # a run of consecutive inner arcs, each turning by less than 90 degrees: its spans are summed as the
    # one angle from its first normal (ux, uy) to its last (that of edge `run_end`), one atan2 per run
    run_end = -1
    ux = 0.0
    uy = 0.0
    if rhi > 0:
        miss2 = (R + rhi) * (R + rhi)  # |p_j| - rhi > R, squared
        in2 = (r_in - rhi) * (r_in - rhi) if r_in > rhi else -1.0  # |p_j| + rhi < r_in, squared
        for j in range(m):
            if not arc_valid[j]:
                continue
            if d2[j] > miss2:  # the arc's disk misses the circle's at every level (kappa < -1)
                continue
            pj = prv[j]
            whole_in = not point_only and d2[j] < in2
            c = nx[pj] * ny[j] - ny[pj] * nx[j]
            dt = nx[pj] * nx[j] + ny[pj] * ny[j]
            hp = 0.0
            hj = 0.0
            c1 = 0.0
            c2 = 0.0
            if not point_only and not whole_in:
                # the arc inside at every level by its ends (|p + rho n|^2 is convex in rho: inside at the
                # least and the largest rho) and its farthest point (direction p) not within it (span < pi),
                # as the per-level test; or outside at every level by its ends' least distances over
                # [rlo, rhi] and its nearest point (direction -p) not within it: dropped
                hp = p[j, 0] * nx[pj] + p[j, 1] * ny[pj]
                hj = p[j, 0] * nx[j] + p[j, 1] * ny[j]
                c1 = nx[pj] * p[j, 1] - ny[pj] * p[j, 0]
                c2 = p[j, 0] * ny[j] - p[j, 1] * nx[j]
                if c >= 0.0 and dt > 0.0:
                    sp_lt_pi = True
                else:
                    sp = math.atan2(c, dt)
                    if sp < -1e-12:
                        sp += TWO_PI
                    sp_lt_pi = min(max(sp, 0.0), math.pi) < math.pi
                if sp_lt_pi:
                    if not (c1 >= 0.0 and c2 >= 0.0):
                        whole_in = (d2[j] + 2.0 * rlo * hp + qlo < r_in2 and d2[j] + 2.0 * rlo * hj + qlo < r_in2
                                    and d2[j] + 2.0 * rhi * hp + qhi < r_in2 and d2[j] + 2.0 * rhi * hj + qhi < r_in2)
                    if not whole_in and not (c1 <= 0.0 and c2 <= 0.0):
                        tp = min(max(-hp, rlo), rhi)  # the rho of the least distance of each end
                        tj = min(max(-hj, rlo), rhi)
                        if d2[j] + 2.0 * tp * hp + tp * tp > r_out2 and d2[j] + 2.0 * tj * hj + tj * tj > r_out2:
                            continue
            if whole_in:  # the whole arc inside at every level
                cross_in += p[j, 0] * (ny[j] - ny[pj]) - p[j, 1] * (nx[j] - nx[pj])
                n_in += 1
                if c >= 0.0 and dt > 0.0:
                    # the run goes on if this arc continues it and the turn from its first normal to n_j
                    # stays in [0, acos(RUN_COS)) (each arc turning by less than 90 degrees)
                    if run_end >= 0 and (run_end != pj or ux * ny[j] - uy * nx[j] < 0.0
                                         or ux * nx[j] + uy * ny[j] <= RUN_COS):
                        span_in += math.atan2(ux * ny[run_end] - uy * nx[run_end], ux * nx[run_end] + uy * ny[run_end])
                        run_end = -1
                    if run_end < 0:
                        ux = nx[pj]
                        uy = ny[pj]
                    run_end = j
                    continue
                sp = math.atan2(c, dt)
                if sp < -1e-12:
                    sp += TWO_PI
                span_in += min(max(sp, 0.0), math.pi)
                continue
            if point_only:
                span[j] = TWO_PI
            else:
                c = nx[pj] * ny[j] - ny[pj] * nx[j]
                sp = math.atan2(c, nx[pj] * nx[j] + ny[pj] * ny[j])
                if sp < -1e-12:
                    sp += TWO_PI
                span[j] = min(max(sp, 0.0), math.pi)
            if not span[j] > 0:
                continue
            dist[j] = math.sqrt(d2[j])
            hpv[j] = hp
            hjv[j] = hj
            far_in[j] = c1 >= 0.0 and c2 >= 0.0
            near_in[j] = c1 <= 0.0 and c2 <= 0.0
            a_mix[na] = j
            na += 1
        if run_end >= 0:
            span_in += math.atan2(ux * ny[run_end] - uy * nx[run_end], ux * nx[run_end] + uy * ny[run_end])
    for lev in range(L):
        rho = rhos[lev]
        rr = rho * rho
        total = seg_in + 0.5 * rho * len_in
        inner_any = n_in > 0  # a piece of the boundary of P ⊕ disk(rho) lies inside the circle
        if rho > 0:
            total += 0.5 * rr * span_in + 0.5 * rho * cross_in
        nc = 0
        # offset edges
        for t in range(ne):
            j = e_mix[t]
            jn = j + 1 if j + 1 < m else 0
            q = 2.0 * rho * h[j] + rr
            if d2[j] + q < r_in2 and d2[jn] + q < r_in2:  # inside the circle: the closed form
                total += segc[j] + 0.5 * rho * elen[j]
                inner_any = True
                continue
            hit, ax, ay, bx, by = _clip_edge(p, j, jn, rho, nx[j], ny[j], elen[j], R)
            if not hit:
                continue
            total += 0.5 * (ax * by - ay * bx)
            nc = _record(cross, cross_kind, nc, ax, ay, R, tol, 1)
            nc = _record(cross, cross_kind, nc, bx, by, R, tol, -1)
        # vertex arcs
        if rho > 0:
            for t in range(na):
                j = a_mix[t]
                dj = dist[j]
                if dj - rho > R:  # the arc's disk misses the circle's: nothing (kappa < -1)
                    continue
                pj = prv[j]
                sp = span[j]
                ox = p[j, 0]
                oy = p[j, 1]
                if not point_only:
                    # the arc from p + rho n_prev to p + rho n_j is inside the circle when its ends are and
                    # its farthest point from the centre (direction p, if within the arc) is too
                    # (and outside when its ends are and its nearest point, direction -p, is not within it)
                    inner = dj + rho < r_in
                    if not inner:
                        a2 = d2[j] + 2.0 * rho * hpv[j] + rr  # |p + rho n_prev|^2, |p + rho n_j|^2
                        b2 = d2[j] + 2.0 * rho * hjv[j] + rr
                        if a2 < r_in2 and b2 < r_in2:
                            inner = sp < math.pi and not far_in[j]
                        elif a2 > r_out2 and b2 > r_out2 and sp < math.pi and not near_in[j]:
                            continue  # outside the circle: nothing
                    if inner:  # the whole arc: its closed form
                        total += 0.5 * rr * sp + 0.5 * rho * (ox * (ny[j] - ny[pj]) - oy * (nx[j] - nx[pj]))
                        inner_any = True
                        continue
                kappa = _kappa(dj, rho, R)
                if kappa < -1.0:
                    continue
                if psi[j] == 1e300:
                    psi[j] = math.atan2(oy, ox)
                    phi0[j] = 0.0 if point_only else math.atan2(ny[pj], nx[pj])
                s, ln = _window(kappa, psi[j], phi0[j])
                for piece in range(2):
                    lo, hi = _piece(s, ln, sp, piece)
                    if lo > hi:
                        continue
                    al = phi0[j] + lo
                    ah = phi0[j] + hi
                    pax = ox + rho * math.cos(al)
                    pay = oy + rho * math.sin(al)
                    pbx = ox + rho * math.cos(ah)
                    pby = oy + rho * math.sin(ah)
                    total += 0.5 * (rr * (ah - al) + ox * (pby - pay) - oy * (pbx - pax))
                    nc = _record(cross, cross_kind, nc, pax, pay, R, tol, 1)
                    nc = _record(cross, cross_kind, nc, pbx, pby, R, tol, -1)
        # arcs of the step circle inside the region, by the crossings in their order along the circle
        if nc > 0:
            for i in range(1, nc):  # insertion sort of the few crossings by pseudo-angle (points, kinds carried along)
                va = cross[0, i]
                vx = cross[1, i]
                vy = cross[2, i]
                vk = cross_kind[i]
                t = i - 1
                while t >= 0 and cross[0, t] > va:
                    cross[0, t + 1] = cross[0, t]
                    cross[1, t + 1] = cross[1, t]
                    cross[2, t + 1] = cross[2, t]
                    cross_kind[t + 1] = cross_kind[t]
                    t -= 1
                cross[0, t + 1] = va
                cross[1, t + 1] = vx
                cross[2, t + 1] = vy
                cross_kind[t + 1] = vk
            best = cross[0, 0] + 4.0 - cross[0, nc - 1]
            ib = nc - 1  # the crossing that starts the widest gap
            for i in range(nc - 1):
                g = cross[0, i + 1] - cross[0, i]
                if g > best:
                    best = g
                    ib = i
            before = cross[0, ib] - cross[0, ib - 1] if ib > 0 else cross[0, 0] + 4.0 - cross[0, nc - 1]
            ref = 1e300  # the angle of a point of the circle in that gap, when needed
            if nc >= 2 and before > ISOLATED:
                # the crossing that starts the gap is alone near its angle (no tangency, no junction of two
                # pieces on the circle): the circle after it is inside the region iff the boundary leaves
                # the disk there (an exit, kind -1), as the arcs of the step circle in _points
                inside = cross_kind[ib] == -1
            else:
                # the middle of the gap (by pseudo-angle, the order the gap was found in)
                gx, gy = _gap_point(cross[0, ib] + 0.5 * best)
                ref = math.atan2(gy, gx)
                inside = _inside_rounded(R * gx, R * gy, p, valid, any_valid, area2, rho)
            # S = sum of kind_i * (angle_i - ref) (each in [0, 2 pi)): the circle's Green term is
            # (pi R^2 if inside) + R^2 S / 2, in [0, pi R^2], so S lies in [-2 pi, 0] (inside) or [0, 2 pi];
            # S mod 2 pi is the argument of the product of the crossings' unit vectors (conjugated for exits)
            zr = 1.0
            zi = 0.0
            inv = 1.0 / R
            for i in range(nc):
                ux = cross[1, i] * inv
                uy = cross[2, i] * inv * cross_kind[i]
                zr, zi = zr * ux - zi * uy, zr * uy + zi * ux
            a = math.atan2(zi, zr)
            if abs(a) > BRANCH_TOL:
                if inside and a > 0.0:
                    a -= TWO_PI
                elif not inside and a < 0.0:
                    a += TWO_PI
            else:  # near the ends of the branches (0 or 2 pi): the crossings' angles one by one
                if ref == 1e300:
                    gx, gy = _gap_point(cross[0, ib] + 0.5 * best)
                    ref = math.atan2(gy, gx)
                a = 0.0
                for i in range(nc):
                    rel = math.atan2(cross[2, i], cross[1, i]) - ref
                    rel = rel % TWO_PI
                    a += rel * cross_kind[i]
            circ = (math.pi * R * R if inside else 0.0) + 0.5 * R * R * a
        else:
            # no crossing: the circle is all inside P ⊕ disk(rho) or all outside; a piece of the boundary
            # inside the circle (clear of it) means outside (the disk is not in the region)
            inside = not inner_any and _inside_rounded(R, 0.0, p, valid, any_valid, area2, rho)
            circ = math.pi * R * R if inside else 0.0
        out[lev] = max(total + circ, 0.0)


@njit(cache=True)
def _scratch(n: int, L: int) -> tuple[Bufs, Bufs]:
    """Scratch buffers of the margins of states with an n-vertex foot and L levels, allocated once per call
    (batch or single state): those of the wedge (:func:`_wedge`: region A, the fan, the wedge, the edge
    work rows, the edge tails) and those of the areas (:func:`_areas`: per-piece rows, flags, indices,
    crossings, the levels' offsets rho; the trimmed wedge of :func:`_trim`)."""
    m = n + FAN_PIECES + 3  # the most vertices a wedge has
    wedge_bufs = (np.empty((n, 2)), np.empty((FAN_PIECES + 3, 2)), np.empty((m, 2)), np.empty((3, m)),
                  np.empty(m, dtype=np.int64))
    area_bufs = (np.empty((AREA_ROWS, m)), np.empty((4, m), dtype=np.bool_),
                 np.empty(9 * m + 2, dtype=np.int64), np.empty((3, 6 * m + 2)), np.empty(L), np.empty((m, 2)))
    return wedge_bufs, area_bufs


@njit(cache=True, inline="always")
def _one(xi: np.ndarray, radius: float, ankle: np.ndarray, foot: np.ndarray, k: float, l_max: float, z0: float,
         offsets: np.ndarray, window: float, tol_b: float,
         bufs: tuple[Bufs, Bufs], out: np.ndarray) -> None:
    """Margins (L,) of one state from the kernel inputs into ``out``; ``bufs`` from :func:`_scratch`."""
    plane, w, delta = _prepare(xi, radius, ankle, foot, k, z0, window, tol_b, bufs[0], True)
    L = offsets.shape[0]
    if plane:  # region C is the whole plane
        for i in range(L):
            out[i] = math.pi * l_max * l_max
        return
    rhos = bufs[1][4]
    rhi = delta + offsets[0]
    for i in range(L):
        rhos[i] = delta + offsets[i]
        rhi = max(rhi, rhos[i])
    pt, scale = _trim(w, l_max + rhi, bufs[1][5])
    _areas(pt, rhos, l_max, max(l_max, scale), bufs[1], out)


@njit(cache=True, inline="always")
def _prepare(xi: np.ndarray, radius: float, ankle: np.ndarray, foot: np.ndarray, k: float, z0: float,
             window: float, tol_b: float, bufs: Bufs, near: bool = False
             ) -> tuple[bool, np.ndarray, float]:
    """Whether region C is the whole plane; else the wedge W relative to the ankle (a view of the scratch
    buffer ``bufs[2]``, see :func:`_scratch`) and the lunge reach delta (region C = W ⊕ disk(delta)),
    the cases of models.GaitModel._wedge."""
    n = foot.shape[0]
    # 0-step capturable: the effective-ICP disk meets the foot (the cases of models.GaitModel._wedge)
    cx = xi[0]
    cy = xi[1]
    depth = 0.0
    jb = 0
    sb = 0.0
    lb = 0.0
    qx = foot[0, 0]
    qy = foot[0, 1]
    far_off = False
    if n > 1:
        # an ICP farther from the ankle than the foot's farthest vertex by more than the lunge radius (and
        # a margin): not 0-step capturable, so none of the distance loop below is needed (mode 0)
        rc2 = 0.0
        for i in range(n):
            fx = foot[i, 0] - ankle[0]
            fy = foot[i, 1] - ankle[1]
            rc2 = max(rc2, fx * fx + fy * fy)
        gx = xi[0] - ankle[0]
        gy = xi[1] - ankle[1]
        far_off = math.sqrt(gx * gx + gy * gy) > (math.sqrt(rc2) + radius + 1e-12 * z0) * (1.0 + 1e-9)
    if n == 1:
        d = math.hypot(xi[0] - foot[0, 0], xi[1] - foot[0, 1])
    elif far_off:
        d = 1e300
    else:
        d = 1e300
        inside = True
        for j in range(n):
            jn = j + 1 if j + 1 < n else 0
            ex = foot[jn, 0] - foot[j, 0]
            ey = foot[jn, 1] - foot[j, 1]
            rx = xi[0] - foot[j, 0]
            ry = xi[1] - foot[j, 1]
            if ex * ry - ey * rx < 0:
                inside = False
            ee = ex * ex + ey * ey
            dot = rx * ex + ry * ey  # t = clip(dot / ee, 0, 1), the division only inside the edge
            t = 0.0 if not dot > 0.0 else (1.0 if dot >= ee else dot / ee)
            dx = rx - t * ex
            dy = ry - t * ey
            dj = dx * dx + dy * dy  # squared: one square root after the loop
            if dj < d:
                d = dj
                jb = j
                lb = math.sqrt(ee)
                sb = t * lb
                qx = foot[j, 0] + t * ex
                qy = foot[j, 1] + t * ey
        d = math.sqrt(d)
        depth = d
        if inside:
            d = 0.0
        else:
            depth = 0.0
    mode = 0
    a_0 = 0.0
    phi_0 = 0.0
    if d <= radius + 1e-12 * z0:
        if d < radius - tol_b or depth > tol_b:  # region C is the whole plane
            return True, bufs[2][:1], 0.0
        if radius > 0 and d > 0.5 * radius:  # the lunge disk touches the foot: half-plane beyond the tangent
            if n == 1:
                px, py = foot[0, 0], foot[0, 1]
            else:
                px, py = qx, qy
            mode = 1
            a_0 = math.atan2(xi[1] - py, xi[0] - px) - 0.5 * math.pi
            phi_0 = math.pi
        elif n == 1:
            cx = foot[0, 0]
            cy = foot[0, 1]
            if radius > 0:
                mode = 1  # pragma: no cover - only for a lunge disk thinner than tol_b
                a_0 = 0.0
                phi_0 = 0.0
            else:
                mode = 2
        else:
            cx = qx
            cy = qy
            mode = 1
            jn = (jb + 1) % n
            if sb <= tol_b or lb - sb <= tol_b:  # on a vertex: the wedge of the continued edges
                vv = jb if sb <= tol_b else jn
                vn = (vv + 1) % n
                vp = (vv - 1 + n) % n
                a_0 = math.atan2(-(foot[vn, 1] - foot[vv, 1]), -(foot[vn, 0] - foot[vv, 0]))
                a_out = math.atan2(foot[vv, 1] - foot[vp, 1], foot[vv, 0] - foot[vp, 0])
                phi_0 = min(max((a_out - a_0) % TWO_PI, 0.0), math.pi)
            else:  # on an edge: the outer half-plane
                a_0 = math.atan2(-(foot[jn, 1] - foot[jb, 1]), -(foot[jn, 0] - foot[jb, 0]))
                phi_0 = math.pi
    delta = radius * (1.0 + k)
    near = near and mode == 0 and n >= 3
    fan = bufs[1]
    if near:  # the cone's directions first (a fan of unit length, scaled below): the near wedge's vertices
        _fan_generic(fan, cx, cy, radius, foot, 1.0)
    reach2 = 0.0  # the largest squared distance (one square root: the same number as the largest distance)
    a = bufs[0]  # region A for _wedge, in the same pass
    ip = iq = i2 = i3 = 0  # near: the vertices of A supporting the cone's edges and directions (near_wedge)
    b1 = b2 = b3 = b4 = 0.0
    for i in range(n):
        a[i, 0] = (1.0 + k) * cx - k * foot[i, 0]
        a[i, 1] = (1.0 + k) * cy - k * foot[i, 1]
        ax = a[i, 0] - ankle[0]
        ay = a[i, 1] - ankle[1]
        reach2 = max(reach2, ax * ax + ay * ay)
        if near:
            s1 = fan[1, 1] * ax - fan[1, 0] * ay  # right normal of the first edge of the cone
            s2 = fan[2, 0] * ax + fan[2, 1] * ay
            s3 = fan[3, 0] * ax + fan[3, 1] * ay
            s4 = fan[4, 0] * ay - fan[4, 1] * ax  # left normal of its last edge
            if i == 0 or s1 > b1:
                b1 = s1
                ip = i
            if i == 0 or s2 > b2:
                b2 = s2
                i2 = i
            if i == 0 or s3 > b3:
                b3 = s3
                i3 = i
            if i == 0 or s4 > b4:
                b4 = s4
                iq = i
    reach = math.sqrt(reach2) + delta
    length = window + 2.0 * reach + z0
    if near and ip != iq:
        w = _near_wedge(a, fan, length, ip, i2, i3, iq, ankle, bufs[2])
        if w.shape[0] > 0:
            return False, w, delta
    w = _wedge(cx, cy, radius, foot, k, length, mode, a_0, phi_0, bufs, ankle[0], ankle[1])
    return False, w, delta


@njit(cache=True)
def _near_wedge(a: np.ndarray, fan: np.ndarray, length: float, ip: int, i2: int, i3: int, iq: int, ankle: np.ndarray,
                out: np.ndarray) -> np.ndarray:
    """The part of the wedge W = A ⊕ fan (:func:`_wedge`, a cone of lines of sight) that the areas see, relative to
    the ankle: a view of ``out``.

    ``fan`` is the cone's fan of unit length (:func:`_fan_generic`; its vertices v_1 … v_4 are scaled by ``length``),
    ``ip`` / ``iq`` the vertices of region A supporting the cone's first and last edges (A lies on their left), ``i2``
    / ``i3`` those farthest in the directions of v_2 and v_3. The polygon is the chain of A from ``iq`` to ``ip``
    (counter-clockwise: the vertices of W next to the cone's apex), then A_ip + v_1, A_i2 + v_2, A_i3 + v_3,
    A_iq + v_4: boundary points of W, in its order, so a convex polygon P' inside W. What W has beyond P' lies,
    between two consecutive far points, in A ⊕ [v_j, v_j+1]; the fan's far chords are tangent to the circle of
    radius ``length`` about the apex, so every such point is farther than length - max|A - ankle| (m) from the ankle,
    more than the largest rho plus l_max (the window of :func:`_prepare`, by z0 at least): P' ⊕ disk(rho) and
    W ⊕ disk(rho) meet the step disk alike, and their areas there are equal. The chain of A beyond the cone (up to
    n - 2 vertices far out, which :func:`_trim` would then remove) is never built.

    The supporting vertices come from rounded dot products: where two of them nearly tie (region A tiny, k ~ 1e-9,
    or an edge of A nearly parallel to the cone's edge), the polygon could turn the wrong way by ~1e-7 rad, which
    :func:`_areas` would take for a vertex arc of half a turn. So every turn of the polygon but those inside A's
    chain (A's own) is checked; an empty view (no polygon) is returned when one goes clockwise or the four far
    points are not in A's order between ``ip`` and ``iq``, and :func:`_prepare` then builds the whole wedge as
    :func:`_wedge` does (whose edges are sorted by angle: convex by construction)."""
    n = a.shape[0]
    # the far points' vertices in A's counter-clockwise order from ip to iq (ties could swap them)
    r2 = i2 - ip if i2 >= ip else i2 - ip + n
    r3 = i3 - ip if i3 >= ip else i3 - ip + n
    rq = iq - ip if iq >= ip else iq - ip + n
    if not r2 <= r3 <= rq:
        return out[:0]
    ox = ankle[0]
    oy = ankle[1]
    c = 0
    j = iq
    while True:
        out[c, 0] = a[j, 0] - ox
        out[c, 1] = a[j, 1] - oy
        c += 1
        if j == ip:
            break
        j = j + 1 if j + 1 < n else 0
    h = c  # the chain of A: out[:h], at least two vertices (ip != iq)
    for t in range(4):
        i = ip if t == 0 else (i2 if t == 1 else (i3 if t == 2 else iq))
        x = (a[i, 0] - ox) + length * fan[t + 1, 0]
        y = (a[i, 1] - oy) + length * fan[t + 1, 1]
        if x == out[c - 1, 0] and y == out[c - 1, 1]:
            continue  # a cone of zero width: v_2 = v_3
        out[c, 0] = x
        out[c, 1] = y
        c += 1
    for t in range(h - 1, c + 1):  # the turns at out[h - 1] (the chain's end) ... out[c] = out[0] (its start)
        t0 = t - 1
        t1 = t if t < c else t - c
        t2 = t + 1 if t + 1 < c else t + 1 - c
        ux = out[t1, 0] - out[t0, 0]
        uy = out[t1, 1] - out[t0, 1]
        vx = out[t2, 0] - out[t1, 0]
        vy = out[t2, 1] - out[t1, 1]
        if ux * vy - uy * vx < 0.0:
            return out[:0]
    return out[:c]


# -- raw-field entry points: validation and the model-only constants stay in Python, done once ----------
# parameter vector of the raw kernels (built once per model by capturability._fast_capture.model_data)
Q_OMEGA, Q_DT, Q_LMAX, Q_Z0, Q_WINDOW, Q_TOLB, Q_FAR = range(7)
N_QPARAMS = 7
FAR_SCALE = 0.0625  # the far screen's scale (models.GaitModel._far_screen)


@njit(cache=True)
def _far(cx: float, cy: float, vx: float, vy: float, ax: float, ay: float, q: np.ndarray) -> bool:
    """The far screen of :meth:`GaitModel._far_screen`: an ICP beyond the far bound is never capturable."""
    w = q[Q_OMEGA]
    s = FAR_SCALE
    rx = (cx * s - ax * s) + vx * (s / w)
    ry = (cy * s - ay * s) + vy * (s / w)
    return not math.hypot(rx, ry) <= q[Q_FAR] * s


@njit(cache=True)
def _inputs(cx: float, cy: float, vx: float, vy: float, ax: float, ay: float, yaw: float, tss: float,
            foot_local: np.ndarray, rhox: float, rhoy: float, q: np.ndarray, xi: np.ndarray, ankle: np.ndarray,
            feet: np.ndarray) -> float:
    """The kernel inputs of one state into ``xi`` (effective ICP), ``ankle`` and ``feet`` (the foot in the
    world frame, rotated by the yaw as ``foot.rotation`` does); returns k = e^{omega0 t_r} - 1."""
    xi[0] = cx + vx / q[Q_OMEGA] - rhox
    xi[1] = cy + vy / q[Q_OMEGA] - rhoy
    ankle[0] = ax
    ankle[1] = ay
    n = foot_local.shape[0]
    if n == 1:
        feet[0, 0] = ax
        feet[0, 1] = ay
    else:
        c = math.cos(yaw)
        sn = math.sin(yaw)
        for i in range(n):
            fx = foot_local[i, 0]
            fy = foot_local[i, 1]
            feet[i, 0] = (c * fx - sn * fy) + ax
            feet[i, 1] = (sn * fx + c * fy) + ay
    return math.expm1(q[Q_OMEGA] * max(0.0, q[Q_DT] - tss))


@njit(cache=True, inline="always")
def _state(cx: float, cy: float, vx: float, vy: float, ax: float, ay: float, yaw: float, tss: float,
           foot_local: np.ndarray, radius: float, rhox: float, rhoy: float, q: np.ndarray, offsets: np.ndarray,
           xi: np.ndarray, ankle: np.ndarray, feet: np.ndarray,
           bufs: tuple[Bufs, Bufs], out: np.ndarray) -> bool:
    """Margins of one state from its fields into ``out`` (L,); returns whether the state is far.

    The far screen of :meth:`GaitModel._far_screen` (an ICP beyond the far bound is not capturable:
    zero margins), then the inputs of :func:`_one` as the reference makes them (``GaitModel._effective_icp``,
    ``_foot_world``: the foot rotated by the yaw as ``foot.rotation`` does), in the buffers
    ``xi``, ``ankle``, ``feet``; ``bufs`` the scratch buffers of :func:`_scratch`.
    """
    if _far(cx, cy, vx, vy, ax, ay, q):
        for i in range(out.shape[0]):
            out[i] = 0.0
        return True
    k = _inputs(cx, cy, vx, vy, ax, ay, yaw, tss, foot_local, rhox, rhoy, q, xi, ankle, feet)
    _one(xi, radius, ankle, feet, k, q[Q_LMAX], q[Q_Z0], offsets, q[Q_WINDOW], q[Q_TOLB], bufs, out)
    return False


@njit(cache=True)
def single(cx: float, cy: float, vx: float, vy: float, ax: float, ay: float, yaw: float, tss: float,
           foot_local: np.ndarray, radius: float, rhox: float, rhoy: float, q: np.ndarray,
           offsets: np.ndarray) -> tuple[np.ndarray, bool]:
    """Margins (L,) of one state given by its fields, and whether it is far (never capturable)."""
    out = np.empty(offsets.shape[0])
    far = _state(cx, cy, vx, vy, ax, ay, yaw, tss, foot_local, radius, rhox, rhoy, q, offsets,
                 np.empty(2), np.empty(2), np.empty((foot_local.shape[0], 2)),
                 _scratch(foot_local.shape[0], offsets.shape[0]), out)
    return out, far


@njit(cache=True)
def batch(com: np.ndarray, vel: np.ndarray, ankle: np.ndarray, yaw: np.ndarray, tss: np.ndarray,
          foot_local: np.ndarray, radius: float, rhox: float, rhoy: float, q: np.ndarray, offsets: np.ndarray,
          out: np.ndarray) -> bool:
    """Margins ``out`` (B, L) of B states from their fields (length-1 fields broadcast); whether any is far."""
    B = out.shape[0]
    s_com = 1 if com.shape[0] > 1 else 0
    s_vel = 1 if vel.shape[0] > 1 else 0
    s_ank = 1 if ankle.shape[0] > 1 else 0
    s_yaw = 1 if yaw.shape[0] > 1 else 0
    s_tss = 1 if tss.shape[0] > 1 else 0
    xi = np.empty(2)
    ank = np.empty(2)
    feet = np.empty((foot_local.shape[0], 2))
    bufs = _scratch(foot_local.shape[0], offsets.shape[0])  # once per batch, not per state
    any_far = False
    for b in range(B):
        ic = b * s_com
        iv = b * s_vel
        ia = b * s_ank
        far = _state(com[ic, 0], com[ic, 1], vel[iv, 0], vel[iv, 1], ankle[ia, 0], ankle[ia, 1], yaw[b * s_yaw],
                     tss[b * s_tss], foot_local, radius, rhox, rhoy, q, offsets, xi, ank, feet, bufs, out[b])
        any_far = any_far or far
    return any_far


# -- display polygons: boundary points of every level in one pass (capturability._arcgeom.boundary_points) --
@njit(cache=True)
def _arc_n(lo: float, hi: float, r: float, chord_tol: float) -> int:
    """Number of chords of :func:`capturability._arcgeom.arc_samples` for the arc [lo, hi] of radius r."""
    if r <= 0 or hi <= lo:
        return 1
    step = 2.0 * math.acos(max(-1.0, 1.0 - chord_tol / r)) if chord_tol < 2 * r else math.pi / 2
    step = min(step, math.pi / 8)
    return max(1, math.ceil((hi - lo) / step))


@njit(cache=True)
def _put_arc(pts: np.ndarray, c: int, ox: float, oy: float, r: float, lo: float, hi: float, chord_tol: float) -> int:
    """Append the samples of an arc (centre o, radius r, angles lo..hi) to ``pts`` from row ``c``."""
    if r <= 0 or hi <= lo:
        pts[c, 0] = ox + r * math.cos(lo)
        pts[c, 1] = oy + r * math.sin(lo)
        return c + 1
    n = _arc_n(lo, hi, r, chord_tol)
    d = (hi - lo) / n
    # the samples lo + i d by rotating the radius vector (one cos and sin per arc, not per sample);
    # the ends exactly, the inner samples to round-off (relative error below n * 1e-16)
    cd = math.cos(d)
    sd = math.sin(d)
    x = r * math.cos(lo)
    y = r * math.sin(lo)
    for _ in range(n):
        pts[c, 0] = ox + x
        pts[c, 1] = oy + y
        x, y = cd * x - sd * y, sd * x + cd * y
        c += 1
    pts[c, 0] = ox + r * math.cos(hi)
    pts[c, 1] = oy + r * math.sin(hi)
    return c + 1


@njit(cache=True)
def _points(p: np.ndarray, rhos: np.ndarray, R: float, chord_tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Boundary points (relative to the circle centre) of (P ⊕ disk(rho)) ∩ disk(0, R) for each rho,
    dense enough for ``chord_tol``: the pieces of :func:`_areas` (reference clipping for every piece)
    sampled as :func:`capturability._arcgeom.boundary_points` samples them. Returns the points and
    the number of points of each level."""
    m = p.shape[0]
    L = rhos.shape[0]
    work = np.empty((3, m))
    elen = work[0]
    nx = work[1]
    ny = work[2]
    valid = np.empty(m, dtype=np.bool_)
    any_valid, last, area2 = _edge_frame(p, R, elen, nx, ny, valid)
    start = np.empty(m)
    span = np.empty(m)
    arc_valid = valid.copy()
    prev = last
    for j in range(m):
        pj = prev if prev >= 0 else 0
        start[j] = math.atan2(ny[pj], nx[pj])
        sp = (math.atan2(ny[j], nx[j]) - start[j] + 1e-12) % TWO_PI - 1e-12
        span[j] = min(max(sp, 0.0), math.pi)
        if valid[j]:
            prev = j
    if not any_valid:
        arc_valid[0] = True
        span[0] = TWO_PI
        start[0] = 0.0
    cap = 0
    for lev in range(L):
        cap += 2 * m + 2 * m * 2 + 4 + _arc_n(0.0, TWO_PI, rhos[lev], chord_tol) + 2 * _arc_n(0.0, TWO_PI, R, chord_tol) + 4 * m
    pts = np.empty((cap, 2))
    counts = np.zeros(L, dtype=np.int64)
    tol = 1e-9 * R
    ent = np.empty(6 * m + 2)
    ext = np.empty(6 * m + 2)
    c = 0
    for lev in range(L):
        c0 = c
        rho = rhos[lev]
        ne = 0
        nx_ = 0
        for j in range(m):
            if not valid[j]:
                continue
            jn = j + 1 if j + 1 < m else 0
            hit, ax, ay, bx, by = _clip_edge(p, j, jn, rho, nx[j], ny[j], elen[j], R)
            if not hit:
                continue
            pts[c, 0] = ax
            pts[c, 1] = ay
            pts[c + 1, 0] = bx
            pts[c + 1, 1] = by
            c += 2
            if abs(math.hypot(ax, ay) - R) <= tol:
                ent[ne] = math.atan2(ay, ax) % TWO_PI
                ne += 1
            if abs(math.hypot(bx, by) - R) <= tol:
                ext[nx_] = math.atan2(by, bx) % TWO_PI
                nx_ += 1
        if rho > 0:
            for j in range(m):
                if not arc_valid[j] or not span[j] > 0:
                    continue
                ox = p[j, 0]
                oy = p[j, 1]
                dj = math.hypot(ox, oy)
                kappa = _kappa(dj, rho, R)
                if kappa < -1.0:
                    continue
                phi0 = start[j]
                sp = span[j]
                s, ln = _window(kappa, math.atan2(oy, ox), phi0)
                for piece in range(2):
                    lo, hi = _piece(s, ln, sp, piece)
                    if lo > hi:
                        continue
                    al = phi0 + lo
                    ah = phi0 + hi
                    c1 = _put_arc(pts, c, ox, oy, rho, al, ah, chord_tol)
                    pax = pts[c, 0]
                    pay = pts[c, 1]
                    pbx = pts[c1 - 1, 0]
                    pby = pts[c1 - 1, 1]
                    c = c1
                    if abs(math.hypot(pax, pay) - R) <= tol:
                        ent[ne] = math.atan2(pay, pax) % TWO_PI
                        ne += 1
                    if abs(math.hypot(pbx, pby) - R) <= tol:
                        ext[nx_] = math.atan2(pby, pbx) % TWO_PI
                        nx_ += 1
        # arcs of the step circle inside Q: from each exit CCW to the next entry
        if ne == 0:
            if _inside_rounded(R, 0.0, p, valid, any_valid, area2, rho):  # no crossing: all of the circle, or none
                c = _put_arc(pts, c, 0.0, 0.0, R, 0.0, TWO_PI, chord_tol)
        else:
            e = np.sort(ent[:ne])
            for t in range(nx_):
                x = ext[t]
                nxt = e[0] + TWO_PI
                for u in range(ne):
                    if e[u] >= x - 1e-15:
                        nxt = e[u]
                        break
                if nxt - x > 1e-12:
                    c = _put_arc(pts, c, 0.0, 0.0, R, x, nxt, chord_tol)
        counts[lev] = c - c0
    return pts[:c], counts


@njit(cache=True)
def single_points(cx: float, cy: float, vx: float, vy: float, ax: float, ay: float, yaw: float, tss: float,
                  foot_local: np.ndarray, radius: float, rhox: float, rhoy: float, q: np.ndarray, offsets: np.ndarray,
                  chord_tol: float) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """Boundary points of the N-step regions (relative to the ankle) of one state given by its fields:
    status 0 and the points with their count per level; 1: region C is the whole plane (every region
    is the step disk); 2: the state is far (every region is empty); and the offsets rho of the levels.
    Rings of three or more points are closed (:func:`_ordered`)."""
    if _far(cx, cy, vx, vy, ax, ay, q):
        return 2, np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0)
    xi = np.empty(2)
    ankle = np.empty(2)
    feet = np.empty((foot_local.shape[0], 2))
    k = _inputs(cx, cy, vx, vy, ax, ay, yaw, tss, foot_local, rhox, rhoy, q, xi, ankle, feet)
    plane, wedge, delta = _prepare(xi, radius, ankle, feet, k, q[Q_Z0], q[Q_WINDOW], q[Q_TOLB],
                                   _scratch(foot_local.shape[0], offsets.shape[0])[0])
    if plane:
        return 1, np.zeros((0, 2)), np.zeros(0, dtype=np.int64), np.zeros(0)
    rhos = np.empty(offsets.shape[0])
    for i in range(offsets.shape[0]):
        rhos[i] = delta + offsets[i]
    pts, counts = _points(wedge, rhos, q[Q_LMAX], chord_tol)
    return 0, _ordered(pts, counts), counts, rhos


@njit(cache=True)
def _ordered(pts: np.ndarray, counts: np.ndarray) -> np.ndarray:
    """Each level's points (on the boundary of a convex region) in counter-clockwise order about their
    mean, points repeated up to round-off dropped (``counts`` updated): the rings of the display polygons, as the convex
    hull would give them (with collinear points kept). A ring of three or more points is closed (its first point
    repeated at its end, counted), as :func:`shapely.from_ragged_array` takes it."""
    out = np.empty((pts.shape[0] + counts.shape[0], 2))
    c_in = 0
    c_out = 0
    for lev in range(counts.shape[0]):
        n = counts[lev]
        if n == 0:
            continue
        mx = 0.0
        my = 0.0
        for i in range(c_in, c_in + n):
            mx += pts[i, 0]
            my += pts[i, 1]
        mx /= n
        my /= n
        ang = np.empty(n)
        ext = 0.0
        for i in range(n):
            ang[i] = _pseudo_angle(pts[c_in + i, 0] - mx, pts[c_in + i, 1] - my)
            ext = max(ext, abs(pts[c_in + i, 0] - mx), abs(pts[c_in + i, 1] - my))
        tol = 1e-11 * ext  # the ends of adjacent pieces meet up to round-off: one point
        order = np.argsort(ang)
        start = c_out
        for i in range(n):
            x = pts[c_in + order[i], 0]
            y = pts[c_in + order[i], 1]
            if c_out > start and abs(x - out[c_out - 1, 0]) <= tol and abs(y - out[c_out - 1, 1]) <= tol:
                continue
            out[c_out, 0] = x
            out[c_out, 1] = y
            c_out += 1
        while c_out - start > 1 and abs(out[c_out - 1, 0] - out[start, 0]) <= tol and abs(out[c_out - 1, 1] - out[start, 1]) <= tol:
            c_out -= 1
        if c_out - start >= 3:
            out[c_out, 0] = out[start, 0]
            out[c_out, 1] = out[start, 1]
            c_out += 1
        c_in += n
        counts[lev] = c_out - start
    return out[:c_out]

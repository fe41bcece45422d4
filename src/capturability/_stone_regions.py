r"""N-step capture regions with every step on a stepping stone (``constrain="all"``, Fig. 2c).

The first foothold :math:`\mathbf s_1` is in the N-step region iff the state can be captured
in at most N steps with :math:`\mathbf s_1` first and *every* later foothold on a stone too,
within each step's limits (:math:`l_{max}`, :math:`\Delta t_s`, the foot, a lunge used before
the first step as in Sec. 7.6.3).

**Reduction to point targets.** Dimensionless units (Sec. 5.3, lengths about the ankle). After
the first step every stance i has a free yaw, so its CoP ranges over the disk
:math:`D(\mathbf s_i, r)`, :math:`r = r_{max}` (0 for a point foot; see :mod:`capturability.verify`).
With :math:`\boldsymbol\xi_i` the ICP at touchdown on :math:`\mathbf s_i` and the exact backward map
eq. (22) over a stance of duration :math:`h_i \ge \Delta t_s'`,
:math:`\boldsymbol\xi_i = b_i\boldsymbol\xi_{i+1} + (1-b_i)\mathbf c_i`,
:math:`b_i = e^{-h_i} \in (0, \beta]`, :math:`\beta = e^{-\Delta t_s'}`, and the end condition
:math:`\boldsymbol\xi_n \in D(\mathbf s_n, r)` (Sec. 6.5.1), unrolling gives

.. math:: \boldsymbol\xi_1 \in \textstyle\sum_i w_i \mathbf s_i \oplus D(r), \qquad
          w_1 = 1-b_1,\ w_2 = b_1(1-b_2),\ \dots,\ w_n = b_1\cdots b_{n-1}

(the CoP offsets, each in a disk of radius r, add up to one disk since :math:`\sum w_i = 1`).
The ICP at the first step time ranges over region C (the lines of sight of Sec. 6.6.2/7.6.2,
``GaitModel._wedge``: :math:`C = W \oplus D(\delta)`), so with
:math:`C_\rho = W \oplus D(\rho)`, :math:`\rho = \delta + r`, the condition is
:math:`(1-\theta)\mathbf s_1 + \theta\mathbf x \in C_\rho` for some :math:`\theta \in [0,\beta]` and some
"target" :math:`\mathbf x` of the remaining footholds (:math:`\theta = 0`: capture on
:math:`\mathbf s_1`). In the unconstrained case this is eq. (26a): :math:`d_N = r + \dots`.

**Backward recursion over stones (exact).** Suppose the later footholds range over convex
cells :math:`S_2, \dots, S_n` (pieces of stones) such that every point of :math:`S_i` is within
:math:`l_{max}` of every point of :math:`S_{i+1}` ("fully reachable" pairs: then the footholds
can be chosen independently). The target set of the suffix :math:`(S_i, \dots, S_n)` is

.. math:: X_n = S_n, \qquad X_i = \bigcup_{\theta\in[0,\beta]} (1-\theta) S_i + \theta X_{i+1}
          = \mathrm{conv}\big(S_i \cup ((1-\beta) S_i \oplus \beta X_{i+1})\big),

convex (a union of convex combinations of two convex sets with weight in an interval is the
convex hull of the two end sets), and the first footholds of that sequence form

.. math:: H(X_2) = \{\mathbf s : \exists\theta\in[0,\beta], \mathbf x\in X_2:
          (1-\theta)\mathbf s + \theta\mathbf x \in C_\rho\}
          = \mathrm{conv}\big(C_\rho \cup (C_\rho \oplus (-\beta X_2))/(1-\beta)\big),

convex as well (with :math:`u = \theta/(1-\theta)` it is :math:`\bigcup_u (1+u)C_\rho - uX_2`).
Every stance duration :math:`h \ge \Delta t_s'` is covered *exactly* (waiting is the union over
:math:`\theta`; no time grid). The N-step region on the first cell :math:`F` (a cell clipped to
the step disk) is :math:`F \cap [C_\rho \cup \bigcup H(X)]` over all suffixes of length
:math:`\le N-1` whose first cell is fully reachable from F; the suffix sets of a cell are
shared by all its predecessors (memoised per cell and remaining step count, sets contained in
another one dropped). So far everything is exact: every region is a union of convex polygons whose
boundaries are segments, except the circles.

**Representation.** Every convex set is held by its support function
:math:`h(\mathbf u) = \max_{\mathbf x} \mathbf u\cdot\mathbf x` and a support point on a fixed set of
directions (:data:`DIRECTIONS` uniform ones plus the outward edge normals of the stones and of
region C, with their opposites). The operations above are exact on support functions:
:math:`h_{aA \oplus bB} = a h_A + b h_B`, :math:`h_{\mathrm{conv}(A \cup B)} = \max(h_A, h_B)`,
:math:`h_{-X}(\mathbf u) = h_X(-\mathbf u)`, :math:`h_{D(\rho)} = \rho` (the disk exactly). A set is
drawn as two polygons: the convex hull of its support points (inside it) and the polygon of its
tangent lines (containing it). Polygon edges whose normals are among the directions are exact;
an edge made by a hull (no such normal) is bridged with an error of at most
:math:`\tfrac12 L\tan(\Delta/2)` (L its length, :math:`\Delta` = 2π/DIRECTIONS).

**Approximations and their bounds.**

* *Circles.* The disk :math:`D(\rho)` is exact (above). The step circle that clips the first
  footholds is a regular polygon with :data:`STEP_SIDES` sides (inscribed for the inner,
  circumscribed for the outer approximation); the reach disk only prunes stones (circumscribed).
* *Partly reachable pairs.* A pair of cells whose distances straddle :math:`l_{max}` makes both
  cells split (bisection across the longer side; :data:`SPLIT_ROUNDS` rounds, cells not below
  :data:`CELL_MIN` :math:`l_{max}`, at most :data:`CELLS_MAX` cells). For a pair still mixed the
  inner approximation restricts the earlier cell A to the points that reach *all* of the later
  cell B, :math:`A \cap \bigcap_{\mathbf b \in \mathrm{vert}(B)} D(\mathbf b, l_{max})` (convex;
  inscribed disk polygons), the outer approximation keeps all of A (every pair with some distance
  <= l_max counts as fully reachable).
* *Suffix sets.* At most :data:`PIECES_MAX` suffix sets are kept per cell and step count (the
  largest, after dropping sets inside another one); the inner approximation drops the others,
  the outer one replaces them by the convex hull of their union.

Hence **inner ⊆ true region ⊆ outer**, certified: the inner region (``geometry``, ``margin``)
only contains footholds with a true plan, the outer one (:meth:`StoneCaptureRegions.outer_geometry`)
every foothold with one, and (when no suffix sets were merged) the outer region is contained
in the true region of the same stones for a model with :math:`l_{max}` enlarged by
:attr:`StoneCaptureRegions.mixed_size` (the largest sum of the diameters of a partly reachable
pair; 0 when there is none, then the two differ by the polygons above only). When one stone
contains every foothold reachable in n_max steps the constraint is void and the regions are the
unconstrained ones of :mod:`capturability.regions` (exact arcs).

**Computation** (no further approximation; the sets above are formed exactly as described, as
array operations over all cells and pairs at once). The suffix sets of a level are grown for
every pair in one step and pruned per cell in one step (support points, needed only for the inner
polygons, are formed for the kept sets alone); the cell distances of a splitting round are kept
for the cells it leaves unchanged. A first-step foothold set f is intersected with a polygon of
H(X) by shapely only when two certified tests on the directions leave it open: f beyond a
tangent line of H (:math:`\min_{\mathbf x \in f} \mathbf u_j\cdot\mathbf x > h_H(\mathbf u_j)`) is
disjoint from it; for the inner polygon (the hull of the support points :math:`\mathbf p_j`), f with
:math:`\max_{\mathbf x \in f} \mathbf u_j\cdot\mathbf x < \mathbf u_j\cdot\mathbf p_{j+1}` on every
direction lies in none of the triangles :math:`(\mathbf p_j, \mathbf v_j, \mathbf p_{j+1})` between
it and the tangent-line polygon (every point of such a triangle has
:math:`\mathbf u_j\cdot\mathbf x \ge \mathbf u_j\cdot\mathbf p_{j+1}`), so inside the hull; for the outer
polygon :math:`\max_f \mathbf u_j\cdot\mathbf x < h_H(\mathbf u_j)` on every direction. Both tests keep a
margin of :math:`10^{-9} l_{max}` (an undecided piece goes to shapely), so the pieces, hence the
regions, are those of the plain construction (checked against it in the tests).

**The ∞ level** (``n_values`` = 1 … n_max, ∞, as for the unconstrained regions): the first
footholds from which the state can be captured in *some* finite number of steps, every one on
a stone; the union of the nested N-step regions. The suffix target sets converge: by eq. (22)
unrolled, a target of a suffix :math:`(\mathbf s_2, \dots, \mathbf s_n)` of any length and the
target of its truncation :math:`(\mathbf s_2, \dots, \mathbf s_N)` (the same stance times, capture
on :math:`\mathbf s_N`; a valid suffix of N - 1 footholds, all within N :math:`l_{max}` of the
ankle) differ by :math:`b_2\cdots b_{N-1}(\mathbf x_N - \mathbf s_N)`, a product of N - 2 ratios
:math:`\le\beta`, and :math:`\|\mathbf x_N - \mathbf s_N\| \le l_{max}(\beta + \beta^2 + \dots) =
l_{max}\beta/(1-\beta)` (:math:`\mathbf x_N` is a convex combination of the later footholds,
step by step at most :math:`l_{max}` apart). So with the depth N

* **inner ∞ region** = the inner n_max-step region together with the first footholds of the
  inner suffix sets of depth N (the same construction with the cells of N :math:`l_{max}`; the
  inner N-step region itself unless pruning dropped sets in between; the levels beyond n_max
  keep at most :data:`PIECES_DEEP` = 6 sets per cell, dropping (inner) or merging (outer) the others
  as above, about 40 % less suffix work on the bench): every foothold in it has a true plan of at most
  N steps (certified as above);
* **outer ∞ region** = the outer N-step construction with the support function of every
  suffix set :math:`X` of depth N raised, per direction :math:`\mathbf u`, by the tail bound
  :math:`\beta^{N-2}\min(L, \max(0, \max_c h_{E_c}(\mathbf u)))`, :math:`L = l_{max}\beta/(1-\beta)`,
  :math:`E_c = (A \cap D(\mathbf c_c, L + r_c)) \oplus (-c)` (A the convex hull of *all* the stones,
  where every later foothold and hence :math:`\mathbf x_N` lies; c the cells, :math:`\mathbf c_c, r_c`
  a centre and circumradius; circumscribed disk polygons; both bounds hold on every direction,
  and each direction is one tangent line of the outer polygons), then intersected with the
  unconstrained ∞ region (stones only remove plans; its display polygon widened by twice its
  chord tolerance). A raise of at most :math:`\epsilon` in :math:`h_X` raises :math:`h_{H(X)}` by
  at most :math:`\beta\epsilon/(1-\beta)`, so the outer ∞ region lies within the depth-N outer
  construction with every H(X) enlarged by at most
  :math:`\eta_N = \beta^{N-1} L/(1-\beta) = l_{max}\beta^N/(1-\beta)^2` (:attr:`StoneCaptureRegions.inf_bound`).

The depth is adaptive: the smallest N >= max(n_max, 2) with :math:`\eta_N \le` :data:`INF_TOL`
:math:`l_{max}` (:math:`10^{-3} l_{max}`; N = 9 for the anthropomorphic preset, β = 0.38, and 8 for
β = e^{-1}), at most :data:`INF_DEPTH_MAX` (16): beyond that (β > 0.58 or so, a short
:math:`\Delta t_s'`) the depth stops there, the bound is larger than the tolerance and
:attr:`~StoneCaptureRegions.inf_converged` is False; the result stays certified (inner ⊆ true ⊆
outer) and the work is bounded (16 levels over at most :data:`CELLS_MAX` cells). The recursion
stops earlier where it reaches a **fixed point**: a level whose suffix sets equal those of the level
before, array for array (then every deeper level is the same, the map being deterministic), e.g.
when no two stones are within l_max of each other (a later step on the same convex stone S adds no
target: :math:`\mathrm{conv}(S \cup ((1-\beta)S \oplus \beta S)) = S`). Where the outer recursion
reaches one, :attr:`~StoneCaptureRegions.inf_exact` is True, the tail bound is 0 and the ∞ level
is the depth-N level with the same inner/outer approximation as the finite levels (exact where
those are). When one stone holds the disk of radius M :math:`l_{max}` about the ankle (M >=
n_max; the constraint is void), the ∞ level is taken from the unconstrained regions: inner =
the unconstrained N-step region (N <= M the smallest with :math:`d_\infty - d_{N-1} \le`
INF_TOL :math:`l_{max}`, eq. 16/26a: the offsets of region C, Sec. 7.6.3), outer = the
unconstrained ∞ region, bound :math:`d_\infty - d_{N-1}`.

Reaction-mass models: an available lunge is used before the first step (region B,
Sec. 7.6.1), as in the unconstrained construction (so "every foothold with a plan" means a plan
that uses the lunge before the first step); a lunge in progress shifts the effective ICP.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
import shapely.affinity
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from ._stones import as_stones
from .errors import InvalidParameterError
from .regions import CaptureRegions, capture_regions

if TYPE_CHECKING:  # pragma: no cover
    from .models import GaitModel
    from .state import State

__all__ = ["INF_DEPTH_MAX", "INF_TOL", "N_MAX_STONES", "PIECES_MAX", "SIDES", "StoneCaptureRegions",
           "stone_capture_regions"]

#: Sides of the regular polygons that replace circles.
SIDES = 32
#: Sides of the step-circle polygon that clips the first footholds.
STEP_SIDES = 512
#: Largest n_max of the stone-constrained regions (the suffix sets grow with the steps).
N_MAX_STONES = 8
#: Largest number of suffix sets kept per cell and step count (module docstring).
PIECES_MAX = 12
#: The same for the levels deeper than n_max that only the ∞ level uses (module docstring, "The ∞ level").
PIECES_DEEP = 6
#: Rounds of bisection of the cells of partly reachable pairs, smallest cell (units of l_max), most cells.
SPLIT_ROUNDS = 3
CELL_MIN = 1.0 / 50.0
CELLS_MAX = 24
#: Uniformly spaced directions of the support functions (plus the edge normals of the stones and region C).
DIRECTIONS = 128
#: Tolerance (units of l_max) of the truncation bound of the ∞ level (module docstring).
INF_TOL = 1e-3
#: Largest depth N of the ∞ level (the work limit: N - 1 levels of suffix sets over the stones within N l_max).
INF_DEPTH_MAX = 16


def _disk(radius: float, outer: bool, sides: int = SIDES) -> np.ndarray:
    ang = 2.0 * math.pi * np.arange(sides) / sides
    rad = radius / math.cos(math.pi / sides) if outer else radius
    return rad * np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _verts_all(geoms: np.ndarray) -> list[np.ndarray]:
    """Vertices of every geometry of an array (one shapely call): a Polygon's exterior without the
    closing vertex, all coordinates of anything else."""
    if len(geoms) == 0:
        return []
    is_poly = shapely.get_type_id(geoms) == 3
    rings = np.where(is_poly, shapely.get_exterior_ring(geoms), geoms)
    xy, idx = shapely.get_coordinates(rings, return_index=True)
    parts = np.split(xy, np.cumsum(np.bincount(idx, minlength=len(geoms)))[:-1])
    return [v[:-1] if poly and len(v) else v for v, poly in zip(parts, is_poly, strict=True)]


def _pad(vs: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Vertex lists as one (K, m, 2) array padded with the last vertex (NaN for an empty list), and their lengths."""
    counts = np.array([len(v) for v in vs], dtype=int)
    out = np.full((len(vs), max(int(counts.max(initial=0)), 1), 2), np.nan)
    for k, v in enumerate(vs):
        if len(v):
            out[k, : len(v)] = v
            out[k, len(v):] = v[-1]
    return out, counts


def _dmax(pa: np.ndarray, pb: np.ndarray) -> np.ndarray:
    """Largest vertex distance of every pair of convex polygons (padded vertex arrays; inf for an empty one)."""
    if len(pa) == 0 or len(pb) == 0:
        return np.zeros((len(pa), len(pb)))
    dx = pa[:, None, :, None, 0] - pb[None, :, None, :, 0]
    dy = pa[:, None, :, None, 1] - pb[None, :, None, :, 1]
    d2 = dx * dx + dy * dy
    return np.nan_to_num(np.sqrt(d2.max(axis=(2, 3))), nan=np.inf)  # sqrt is monotone: the same as max of sqrt


def _dmin(ga: np.ndarray, gb: np.ndarray, pa: np.ndarray, pb: np.ndarray, need: np.ndarray, limit: float,
          known: np.ndarray | None = None, values: np.ndarray | None = None) -> np.ndarray:
    """Distances of the pairs of polygons where ``need`` (shapely, one call), except where a lower
    bound (vertex centres and radii of the padded vertex arrays) exceeds ``limit``: there, and where
    not needed, the lower bound (so that ``dmin <= limit`` is decided exactly wherever needed).
    Where ``known``, ``values`` (such an answer of an earlier round for the same pair) are taken."""

    def centres(pv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ok = ~np.isnan(pv[:, 0, 0])
        q = np.where(ok[:, None, None], pv, 0.0)
        c = q.mean(axis=1)  # the padding repeats a vertex: inside the polygon
        r = np.where(ok, np.hypot(q[..., 0] - c[:, None, 0], q[..., 1] - c[:, None, 1]).max(axis=1), np.inf)
        return c, r

    (ca, ra), (cb, rb) = centres(pa), centres(pb)
    low = np.hypot(ca[:, None, 0] - cb[None, :, 0], ca[:, None, 1] - cb[None, :, 1]) - ra[:, None] - rb[None]
    todo = need & (low <= limit)
    if known is not None and values is not None:
        low[known] = values[known]
        todo &= ~known
    ia, ib = np.nonzero(todo)
    if len(ia):
        low[ia, ib] = shapely.distance(ga[ia], gb[ib])
    return low


def _restrict(geoms: np.ndarray, partner: np.ndarray, pv: np.ndarray, counts: np.ndarray, lmax: float) -> np.ndarray:
    r"""The points of each geometry within l_max of all vertices of its partner cell (index ``partner``
    into the padded vertices ``pv`` of the cells):
    :math:`A \cap \bigcap_{\mathbf b \in \mathrm{vert}(B)} D(\mathbf b, l_{max})`, inscribed disk
    polygons, one vertex of B after the other (all pairs at once); a disk polygon that holds the
    whole geometry (its vertices within the inradius) leaves it as it is and is skipped."""
    disk = _disk(lmax, False)
    g = np.array(geoms, dtype=object)
    gv = _pad(_verts_all(g))[0]
    inradius = lmax * math.cos(math.pi / SIDES) * (1.0 - 1e-12)
    q, cnt = pv[partner], counts[partner]
    for k in range(q.shape[1]):
        qk = q[:, k]
        holds = np.all(np.hypot(gv[..., 0] - qk[:, None, 0], gv[..., 1] - qk[:, None, 1]) < inradius, axis=1)
        sel = np.nonzero((cnt > k) & ~holds & ~shapely.is_empty(g))[0]
        if len(sel):
            g[sel] = shapely.intersection(g[sel], shapely.polygons(disk[None] + qk[sel][:, None]))
    return g


class _Measure:
    """Vertices, distances and step-disk clipping of a list of cells (one round of :class:`_Cells`).

    With ``prev`` (the measure of the round before) and ``src`` (index of every cell there; -1 for
    a new cell), the clipping, vertices and polygon distances of the unchanged cells are taken over."""

    d_raw: np.ndarray  # _dmin answers cell/cell (symmetric) and first-step set/cell
    f_raw: np.ndarray

    def __init__(self, cells: np.ndarray, step_poly: BaseGeometry, lm: float, prev: _Measure | None = None,
                 src: np.ndarray | None = None) -> None:
        n = len(cells)
        if prev is None or src is None:
            src = np.full(n, -1)
        old = src >= 0
        fresh = np.nonzero(~old)[0]
        self.cells = cells
        self.first = np.empty(n, dtype=object)
        self.first[fresh] = shapely.intersection(cells[fresh], step_poly)
        self.verts: list[np.ndarray] = [np.zeros((0, 2))] * n
        self.fverts: list[np.ndarray] = [np.zeros((0, 2))] * n
        for i, v, f in zip(fresh, _verts_all(cells[fresh]), _verts_all(self.first[fresh]), strict=True):
            self.verts[i], self.fverts[i] = v, f
        if prev is not None:
            for i in np.nonzero(old)[0]:
                j = src[i]
                self.first[i], self.verts[i], self.fverts[i] = prev.first[j], prev.verts[j], prev.fverts[j]
        self.pv, self.counts = _pad(self.verts)
        self.pf, _ = _pad(self.fverts)
        self.fvalid = ~shapely.is_empty(self.first)
        self.dmax = _dmax(self.pv, self.pv)
        self.diam = np.diag(self.dmax).copy()
        self.fdmax = _dmax(self.pf, self.pv)
        # the smallest distances matter only where the largest exceed l_max (else: fully reachable)
        far = self.dmax > lm
        both = old[:, None] & old[None, :]
        ks = np.where(old, src, 0)
        self.d_raw = np.triu(_dmin(cells, cells, self.pv, self.pv, np.triu(far, k=1), lm, both,
                                   None if prev is None else prev.d_raw[ks[:, None], ks[None, :]]), k=1)
        self.d_raw = self.d_raw + self.d_raw.T
        self.dmin = np.where(far, self.d_raw, self.dmax)
        need = self.fvalid[:, None] & (self.fdmax > lm)
        self.f_raw = _dmin(self.first, cells, self.pf, self.pv, need, lm, both,
                           None if prev is None else prev.f_raw[ks[:, None], ks[None, :]])
        self.fdmin = np.where(need, self.f_raw, self.fdmax)
        self.fdmin[~self.fvalid] = np.inf

    def mixed(self, lm: float) -> np.ndarray:
        return ((self.dmin <= lm) & (self.dmax > lm)) | ((self.fdmin <= lm) & (self.fdmax > lm))  # type: ignore[no-any-return]


class _Cells:
    r"""The stones (relative to the ankle, clipped to the reach disk) and the reachability of their pairs.

    A pair (A, B) is *full* when every point of A is within l_max of every point of B (the
    largest vertex distance), *mixed* when only some are. For a mixed pair the inner
    approximation restricts A to :math:`A \cap \bigcap_{b \in \mathrm{vert}(B)} D(b, l_{max})`
    (the points of A that reach all of B; inscribed disk polygons), the outer one keeps A.

    The pairs are flat arrays in the order (earlier cell, later cell): ``pair_a``, ``pair_b``,
    ``pair_own`` (A itself; else the mixed pair's set of A, whose vertices are the rows of
    ``mixed_verts`` in order: restricted, or A's hull for the outer approximation); the first
    steps likewise ``first_a``, ``first_b``, ``first_geom`` (the cell clipped to the step disk,
    restricted for the inner approximation of a mixed pair; ``first_full``: not restricted).
    The distances of a splitting round are kept for the cells it leaves unchanged (:class:`_Measure`).
    """

    def __init__(self, stones: list[np.ndarray], lmax: float, reach: np.ndarray, step: np.ndarray, outer: bool) -> None:
        reach_poly = Polygon(reach)
        step_poly = Polygon(step)
        clipped = shapely.intersection(np.array([Polygon(s) for s in stones], dtype=object), reach_poly)
        cells = shapely.convex_hull(clipped[shapely.area(clipped) > 0]) if len(clipped) else np.empty(0, dtype=object)
        lm = lmax * (1.0 + 1e-12)
        # split the cells of partly reachable pairs (bisection across the longer side), a few rounds
        meas: _Measure | None = None
        prev: _Measure | None = None
        src: np.ndarray | None = None
        for _ in range(SPLIT_ROUNDS):
            if len(cells) == 0:
                break
            meas = _Measure(cells, step_poly, lm, prev, src)
            mixed = meas.mixed(lm)
            bad = np.nonzero((mixed.any(axis=0) | mixed.any(axis=1)) & (meas.diam > CELL_MIN * lmax))[0]
            if len(bad) == 0 or len(cells) + len(bad) > CELLS_MAX:
                break
            cells, src = _bisect(cells, bad)
            prev, meas = meas, None
        n = len(cells)
        self.cells = cells
        self.mixed_size = 0.0
        empty = np.zeros(0, dtype=int)
        self.pair_a, self.pair_b, self.pair_own, self.mixed_verts = empty, empty, np.zeros(0, dtype=bool), np.zeros((0, 1, 2))
        self.first_a, self.first_b, self.first_geom = empty, empty, np.empty(0, dtype=object)
        self.first_full = np.zeros(0, dtype=bool)
        if n == 0:
            self.first = np.empty(0, dtype=object)
            self.verts: list[np.ndarray] = []
            return
        if meas is None:
            meas = _Measure(cells, step_poly, lm, prev, src)
        self.first, self.verts = meas.first, meas.verts
        full = meas.dmax <= lm
        mixed = ~full & (meas.dmin <= lm)
        if mixed.any():
            ia, ib = np.nonzero(mixed)
            self.mixed_size = float((meas.diam[ia] + meas.diam[ib]).max())
        pa, pb = np.nonzero(full | mixed)
        keep = np.ones(len(pa), dtype=bool)
        own = np.ones(len(pa), dtype=bool)
        mixed_verts: list[np.ndarray] = []
        mix = np.nonzero(mixed[pa, pb])[0]
        if len(mix):
            g = cells[pa[mix]]
            if not outer:
                g = _restrict(g, pb[mix], meas.pv, meas.counts, lmax)
            ok = ~shapely.is_empty(g) & (shapely.area(g) > 0)
            keep[mix[~ok]] = False
            own[mix] = False
            mixed_verts = _verts_all(shapely.convex_hull(g[ok]))
        self.pair_a, self.pair_b, self.pair_own = pa[keep], pb[keep], own[keep]
        self.mixed_verts = _pad(mixed_verts)[0] if mixed_verts else np.zeros((0, 1, 2))
        # first steps: the cell clipped to the step disk, and a later cell within reach of some of it
        fa, fb = np.nonzero(meas.fvalid[:, None] & (meas.fdmin <= lm))
        fg = meas.first[fa]
        fmix = np.nonzero(meas.fdmax[fa, fb] > lm)[0]
        full_f = np.ones(len(fa), dtype=bool)
        if len(fmix):
            fdiam = np.array([_diam(v) for v in meas.fverts])
            self.mixed_size = max(self.mixed_size, float((fdiam[fa[fmix]] + meas.diam[fb[fmix]]).max()))
            if not outer:
                fg = fg.copy()
                fg[fmix] = _restrict(fg[fmix], fb[fmix], meas.pv, meas.counts, lmax)
                full_f[fmix] = False
        ok = ~shapely.is_empty(fg) & (shapely.area(fg) > 0) if len(fg) else np.zeros(0, dtype=bool)
        self.first_a, self.first_b, self.first_geom, self.first_full = fa[ok], fb[ok], fg[ok], full_f[ok]


def _bisect(cells: np.ndarray, bad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The cells with those in ``bad`` cut in two across their longer side (halves with area, hulled), in
    order, and the index of every cell among the old ones (-1: a half)."""
    x0, y0, x1, y1 = shapely.bounds(cells[bad]).T
    wide = x1 - x0 >= y1 - y0
    xm, ym = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    lo = shapely.box(x0 - 1, y0 - 1, np.where(wide, xm, x1 + 1), np.where(wide, y1 + 1, ym))
    hi = shapely.box(np.where(wide, xm, x0 - 1), np.where(wide, y0 - 1, ym), x1 + 1, y1 + 1)
    halves = shapely.intersection(np.repeat(cells[bad], 2), np.stack([lo, hi], axis=1).ravel())
    ok = shapely.area(halves) > 0
    halves[ok] = shapely.convex_hull(halves[ok])
    parts: list[Any] = []
    src: list[int] = []
    at = dict(zip(bad.tolist(), range(len(bad)), strict=True))
    for i, g in enumerate(cells):
        k = at.get(i)
        new = [g] if k is None else [h for h, o in zip(halves[2 * k:2 * k + 2], ok[2 * k:2 * k + 2], strict=True) if o]
        parts.extend(new)
        src.extend([i if k is None else -1] * len(new))
    out = np.empty(len(parts), dtype=object)
    out[:] = parts
    return out, np.array(src, dtype=int)


def _diam(v: np.ndarray) -> float:
    if len(v) < 2:
        return 0.0
    return float(np.sqrt(((v[:, None] - v[None]) ** 2).sum(-1)).max())


def _directions(extra: list[np.ndarray]) -> np.ndarray:
    """Unit directions (D, 2) sorted by angle: DIRECTIONS uniform ones, the outward edge normals of the
    polygons in ``extra`` (so that their edges are exact), all with their opposites."""
    ang = [2.0 * math.pi * np.arange(DIRECTIONS) / DIRECTIONS]
    extra = [v for v in extra if len(v) >= 2]
    if extra:
        v = np.concatenate(extra)
        nxt = np.concatenate([np.roll(np.arange(len(x)), -1) for x in extra]) + np.repeat(
            np.cumsum([0] + [len(x) for x in extra[:-1]]), [len(x) for x in extra])
        e = v[nxt] - v
        keep = np.hypot(e[:, 0], e[:, 1]) > 0
        a = np.arctan2(-e[keep, 0], e[keep, 1])  # outward normal of a CCW edge
        ang += [a, a + math.pi]
    a = np.unique(np.round(np.mod(np.concatenate(ang), 2.0 * math.pi), 12))
    return np.stack([np.cos(a), np.sin(a)], axis=1)


def _opposite(u: np.ndarray) -> np.ndarray:
    """Index of -u for every direction of a symmetric set."""
    return np.argmax(-u @ u.T, axis=1)  # type: ignore[no-any-return]


class _Support:
    """Convex sets by their support function h(u) and a support point p(u) on directions U (exact algebra)."""

    def __init__(self, h: np.ndarray, p: np.ndarray) -> None:
        self.h, self.p = h, p  # (K, D), (K, D, 2)

    @staticmethod
    def of(verts: list[np.ndarray], u: np.ndarray) -> _Support:
        """Support of convex polygons (vertex arrays), all at once (padded with a repeated vertex)."""
        if not verts:
            return _Support(np.zeros((0, len(u))), np.zeros((0, len(u), 2)))
        return _Support.of_padded(_pad(verts)[0], u)

    @staticmethod
    def of_padded(pad: np.ndarray, u: np.ndarray) -> _Support:
        """Support of convex polygons given as a (K, m, 2) array padded with a repeated vertex."""
        d = pad @ u.T  # (K, m, D)
        i = np.argmax(d, axis=1)  # (K, D)
        h = np.take_along_axis(d, i[:, None, :], axis=1)[:, 0]
        p = np.take_along_axis(pad, i[..., None], axis=1)
        return _Support(h, p)

    def __len__(self) -> int:
        return len(self.h)

    def inner(self) -> np.ndarray:
        """Convex polygons through the support points (inside the sets), shapely."""
        return shapely.convex_hull(shapely.polygons(np.concatenate([self.p, self.p[:, :1]], axis=1)))  # type: ignore[no-any-return]

    def outer(self, u: np.ndarray) -> np.ndarray:
        """Polygons of the tangent lines (containing the sets), shapely."""
        u2 = np.roll(u, -1, axis=0)
        h2 = np.roll(self.h, -1, axis=1)
        det = u[:, 0] * u2[:, 1] - u[:, 1] * u2[:, 0]
        x = (self.h * u2[:, 1] - h2 * u[:, 1]) / det
        y = (u[:, 0] * h2 - u2[:, 0] * self.h) / det
        pts = np.stack([x, y], axis=-1)
        return shapely.convex_hull(shapely.polygons(np.concatenate([pts, pts[:, :1]], axis=1)))  # type: ignore[no-any-return]


def _ragged(offs: np.ndarray, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row indices of the groups ``which`` (group g = rows offs[g]:offs[g+1]), concatenated, and their counts."""
    cnt = offs[which + 1] - offs[which]
    start = np.repeat(offs[which] - (np.cumsum(cnt) - cnt), cnt)
    return start + np.arange(int(cnt.sum())), cnt


def _prune(h: np.ndarray, own: np.ndarray, groups: int, outer: bool, pieces: int = PIECES_MAX
           ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Per group (the candidate suffix sets of one cell: the rows where ``own == g``, in order), at
    most ``pieces`` (PIECES_MAX) sets: sorted by the sum of the support function (largest first, stable), drop
    the sets whose support function is below an earlier one's on every direction (inside its outer
    polygon: the inner union stays inner, the outer union outer) among the first 3 ``pieces``, then
    beyond ``pieces`` drop the others (inner) or merge them into the hull of their union (outer:
    the largest support on every direction).

    Returns the support functions of the kept sets (grouped, in order), their input rows (inner;
    ``None`` for the outer approximation, which needs no support points) and the group offsets."""
    n_rows, n_dir = h.shape
    if n_rows == 0:
        return h, (None if outer else np.zeros(0, dtype=int)), np.zeros(groups + 1, dtype=int)
    order = np.lexsort((-h.sum(axis=1), own))
    own_s = own[order]
    size = np.bincount(own_s, minlength=groups)
    offs = np.concatenate([[0], np.cumsum(size)])
    rank = np.arange(n_rows) - offs[own_s]
    m = np.minimum(size, 3 * pieces)
    top = rank < m[own_s]
    mt = int(m.max(initial=0))
    top_rows = order[top]
    top_h = h[top_rows]
    big = np.full((groups, mt, n_dir), -np.inf)
    big[own_s[top], rank[top]] = top_h
    absmax = np.zeros((groups, mt))
    absmax[own_s[top], rank[top]] = np.abs(top_h).max(axis=1)
    tol = 1e-12 * (1.0 + absmax.max(axis=1))
    raised = big + tol[:, None, None]
    # X_j inside an earlier X_i: a coarse subset of the directions first, then all of them
    cand = np.tril(np.ones((groups, mt, mt), dtype=bool), k=-1)
    coarse_big = np.ascontiguousarray(big[:, :, ::8].transpose(2, 0, 1))  # (D/8, groups, mt)
    coarse_raised = coarse_big + tol[None, :, None]
    for cb, cr in zip(coarse_big, coarse_raised, strict=True):
        cand &= cb[:, :, None] <= cr[:, None, :]
    g_, j_, i_ = np.nonzero(cand)
    flat_big, flat_raised = big.reshape(-1, n_dir), raised.reshape(-1, n_dir)
    jj, ii = g_ * mt + j_, g_ * mt + i_

    def inside(sel: np.ndarray) -> np.ndarray:
        return np.all(np.take(flat_big, jj[sel], axis=0) <= np.take(flat_raised, ii[sel], axis=0), axis=1)  # type: ignore[no-any-return]

    # the first candidate of every set (the largest) mostly decides it; the others only for the rest
    first = np.nonzero(np.concatenate([[True], jj[1:] != jj[:-1]]))[0]
    dropped = np.zeros(groups * mt, dtype=bool)
    dropped[jj[first[inside(first)]]] = True
    later = np.ones(len(jj), dtype=bool)
    later[first] = False
    more = np.nonzero(later & ~dropped[jj])[0]
    dropped[jj[more[inside(more)]]] = True
    kept = top.copy()
    kept[top] = ~dropped[own_s[top] * mt + rank[top]]
    csum = np.concatenate([[0], np.cumsum(kept)])
    kr = csum[1:] - 1 - csum[offs[:-1]][own_s]  # rank among the kept sets of the group
    n_kept = csum[offs[1:]] - csum[offs[:-1]]
    if not outer:
        final = order[kept & (kr < pieces)]
        return h[final], final, np.concatenate([[0], np.cumsum(np.bincount(own[final], minlength=groups))])
    has_rest = (n_kept >= pieces) | (size > m)
    final_s = kept & ~(has_rest[own_s] & (kr >= pieces - 1))
    rest = order[has_rest[own_s] & ~final_s & (kept | ~top)]  # grouped (the sort is by group first)
    final = order[final_s]
    gr = np.nonzero(has_rest)[0]
    out_h, out_own = [h[final]], [own[final]]
    if len(gr):
        r_cnt = np.bincount(own[rest], minlength=groups)[gr]
        out_h.append(np.maximum.reduceat(h[rest], np.concatenate([[0], np.cumsum(r_cnt)[:-1]]), axis=0))
        out_own.append(gr)
    oo = np.concatenate(out_own)
    srt = np.argsort(oo, kind="stable")
    return np.concatenate(out_h)[srt], None, np.concatenate([[0], np.cumsum(np.bincount(oo, minlength=groups))])


def _suffix_sets(cells: _Cells, u: np.ndarray, beta: float, levels: int, outer: bool, deep: int | None = None
                 ) -> tuple[list[tuple[np.ndarray, np.ndarray | None, np.ndarray]], int | None]:
    r"""Suffix target sets per level m = 0 … levels-1: (h, p, offsets), the sets of cell c in rows
    offsets[c]:offsets[c+1] (cell c followed by at most m more footholds, eq. (22) unrolled):
    level 0 the cells, level m from level m-1 by :math:`\mathrm{conv}(S \cup ((1-\beta)S \oplus \beta X))`
    over the pairs (S, X's cell), all cells at once. The support points p (only the inner
    approximation draws them; ``None`` for the outer one) are formed for the kept sets only.

    Levels m >= ``deep`` (those only the ∞ level uses) keep at most :data:`PIECES_DEEP` sets per cell.
    Also returns the level m at which the recursion reached a fixed point (level m equal to level
    m-1, array for array: then every later level is level m-1 too, the map being deterministic),
    or ``None``; from there the list holds level m-1 again up to ``levels``."""
    n_cells, n_dir = len(cells.cells), len(u)
    base = _Support.of_padded(_pad(cells.verts)[0], u)
    # the set S of the earlier cell of each pair: the cell itself, or the mixed pair's own polygon
    pair_h, pair_p = base.h[cells.pair_a], base.p[cells.pair_a]
    if len(cells.mixed_verts):
        mixed = _Support.of_padded(cells.mixed_verts, u)
        pair_h[~cells.pair_own], pair_p[~cells.pair_own] = mixed.h, mixed.p
    out: list[tuple[np.ndarray, np.ndarray | None, np.ndarray]] = [(base.h, None if outer else base.p,
                                                                      np.arange(n_cells + 1))]
    for _m in range(1, levels):
        h, p, offs = out[-1]
        rows, cnt = _ragged(offs, cells.pair_b)
        which = np.repeat(np.arange(len(cells.pair_b)), cnt)  # the (restricted) predecessor of each set
        cand = np.empty((n_cells + len(rows), n_dir))
        cand[:n_cells] = base.h  # per cell: its own set first, then the grown ones
        grown = cand[n_cells:]
        np.take(h, rows, axis=0, out=grown, mode="clip")  # (rows are valid; "raise" would buffer)
        grown *= beta
        sh = np.take(pair_h, which, axis=0)
        grown += sh * (1.0 - beta)  # (1-β)S ⊕ βX
        np.maximum(sh, grown, out=grown)  # conv(S ∪ ((1-β)S ⊕ βX))
        own = np.concatenate([np.arange(n_cells), cells.pair_a[which]])
        kh, src, koffs = _prune(cand, own, n_cells, outer,
                                PIECES_MAX if deep is None or _m < deep else PIECES_DEEP)
        kp = None
        if p is not None and src is not None:
            is_grown = src >= n_cells
            g = np.where(is_grown, src - n_cells, 0)
            w_, r_ = which[g], rows[g]
            sp = pair_p[w_]
            shk = pair_h[w_]
            first_wins = shk >= (1.0 - beta) * shk + beta * h[r_]
            kp = np.where(is_grown[:, None, None],
                          np.where(first_wins[..., None], sp, (1.0 - beta) * sp + beta * p[r_]),
                          base.p[np.where(is_grown, 0, src)])
        if np.array_equal(koffs, offs) and np.array_equal(kh, h):  # no new suffix set: a fixed point
            return out + [out[-1]] * (levels - len(out)), _m
        out.append((kh, kp, koffs))
    return out, None


def _tail(cells: _Cells, rel: list[np.ndarray], u: np.ndarray, opp: np.ndarray, scale: float, chain: float) -> np.ndarray:
    r"""Support function (on the directions u) of a set holding every tail :math:`t(\mathbf x - \mathbf s)`,
    :math:`t \in [0, \beta^{N-2}]` = ``scale``, :math:`\mathbf s` in a cell, :math:`\mathbf x` a target of a
    suffix starting at :math:`\mathbf s`: :math:`\mathbf x` is a convex combination of footholds on the stones
    (in their hull A) within ``chain`` = :math:`l_{max}\beta/(1-\beta)` of :math:`\mathbf s`, so
    :math:`\mathbf x - \mathbf s \in \bigcup_c (A \cap D(\mathbf c_c, \mathrm{chain} + r_c)) \oplus (-c)`
    (:math:`\mathbf c_c, r_c`: a centre and circumradius of cell c; circumscribed disk polygons), and at most
    ``chain`` on every direction."""
    n_cells = len(cells.cells)
    if n_cells == 0 or not rel:
        return np.zeros(len(u))
    hull = shapely.convex_hull(shapely.multipoints(np.concatenate(rel)))
    centres = np.array([v.mean(axis=0) for v in cells.verts])
    radii = np.array([np.hypot(*(v - c).T).max() for v, c in zip(cells.verts, centres, strict=True)])
    disks = shapely.polygons(_disk(1.0, True)[None] * (chain + radii)[:, None, None] + centres[:, None])
    near = shapely.intersection(hull, disks)
    ok = ~shapely.is_empty(near)
    if not ok.any():
        return np.zeros(len(u))
    h_near = _Support.of(_verts_all(near[ok]), u).h
    h_cell = _Support.of_padded(_pad([cells.verts[i] for i in np.nonzero(ok)[0]])[0], u).h[:, opp]
    # per direction both bounds hold (|x - s| <= chain as well): the smaller one (each direction is one tangent line)
    return scale * np.clip((h_near + h_cell).max(axis=0), 0.0, chain)  # type: ignore[no-any-return]


def _inf_depth(beta: float, n_max: int) -> tuple[int, float]:
    r"""Depth N of the ∞ level (module docstring) and its truncation bound :math:`\eta_N / l_{max}`.

    The smallest N >= max(n_max, 2) with :math:`\eta_N = l_{max}\beta^N/(1-\beta)^2 \le` INF_TOL
    :math:`l_{max}`, at most :data:`INF_DEPTH_MAX` (then the bound is larger than the tolerance)."""
    depth = max(int(n_max), 2)
    while depth < INF_DEPTH_MAX and beta**depth / (1.0 - beta) ** 2 > INF_TOL:
        depth += 1
    return depth, beta**depth / (1.0 - beta) ** 2


def _levels(model: GaitModel, calc: State, stones: list[np.ndarray], n_max: int, outer: bool, decide: bool = True,
            inf: bool = False) -> tuple[list[BaseGeometry], float, int, dict[str, Any]]:
    r"""Region geometries (world frame) for N = 1 … n_max, the mixed size (m), the number of stones in reach
    and a dict of the ∞ level (empty without ``inf``).

    ``decide=False`` sends every first-step piece to shapely (no certified tests; the tests compare).
    ``inf``: one more geometry, the ∞ level (module docstring), and in the dict
    ``depth`` (N of the ∞ level), ``fixed`` (the suffix recursion reached a fixed point: the ∞
    level is the depth-N level, no truncation) and ``bound`` (m, the truncation bound
    :math:`\eta_N` added to the H(X) of the outer approximation; 0 when ``fixed``)."""
    lmax, beta = model.l_max, model.step_ratio
    depth, eta = _inf_depth(beta, n_max) if inf else (n_max, 0.0)
    window = (depth + 1) * lmax + 2.0 * model.r_max + model.lunge_offset_max * 3.0
    w = model._wedge(calc, window=window)
    ankle = w["ankle"][0]
    rho = float(w["delta"][0]) + model.r_max
    plane = bool(w["plane"][0])
    wedge = w["wedge"][0] - ankle
    rel = [s - ankle for s in stones]
    cells = _Cells(rel, lmax, _disk(depth * lmax, True), _disk(lmax, outer, STEP_SIDES), outer)
    n_cells = len(cells.cells)
    u = _directions(list(cells.verts) + ([] if plane else [wedge]))
    opp = _opposite(u)
    if plane:
        c_sup = _Support(np.full((1, len(u)), window), window * u[None])
    else:
        c_sup = _Support.of([wedge], u)
        c_sup = _Support(c_sup.h + rho, c_sup.p + rho * u[None])
    c_poly = (c_sup.outer(u) if outer else c_sup.inner())[0]
    # suffix sets: target sets X of cell c followed by at most m more footholds
    suffix, fixed_at = _suffix_sets(cells, u, beta, max(depth - 1, 1), outer, deep=max(n_max - 1, 1))
    first = cells.first
    r1_parts = shapely.intersection(first[~shapely.is_empty(first)], c_poly) if n_cells else []
    out = [shapely.union_all(r1_parts) if len(r1_parts) else Polygon()]
    need = np.unique(cells.first_b)
    slot = np.searchsorted(need, cells.first_b)
    # support of every first-step foothold set f on the directions: max and min of u . vertex
    f_pad = _pad(_verts_all(cells.first_geom))[0]
    f_proj = f_pad @ u.T if len(f_pad) else np.zeros((0, 1, len(u)))
    f_hi, f_lo = f_proj.max(axis=1), f_proj.min(axis=1)  # (F, D)
    tol = 1e-9 * lmax

    def grown(level: int, prev: BaseGeometry, enlarge: np.ndarray | float) -> BaseGeometry:
        """prev ∪ the first footholds of the suffix sets of ``level``, the support function of each
        target set X raised by ``enlarge`` (m, per direction; the outer ∞ level)."""
        h, p, offs = suffix[level]
        if len(need) == 0:
            return prev
        rows, cnt = _ragged(offs, need)
        # H(X) = conv(C ∪ (C ⊕ -βX)/(1-β)): support max(h_C(u), (h_C(u) + β h_X(-u))/(1-β))
        hg = (c_sup.h + beta * (h[rows] + enlarge)[:, opp]) / (1.0 - beta)
        hx = np.maximum(c_sup.h, hg)
        px = None
        if p is not None:
            pg = (c_sup.p - beta * p[rows][:, opp]) / (1.0 - beta)
            px = np.where((c_sup.h >= hg)[..., None], c_sup.p, pg)
        # the H(X) of the later cell of every first step (pair k), intersected with that step's foothold set f_k
        idx, pcnt = _ragged(np.concatenate([[0], np.cumsum(cnt)]), slot)
        k_of = np.repeat(np.arange(len(slot)), pcnt)
        # decided without shapely (exactly the same pieces): f_k beyond a tangent line of H is disjoint
        # from it; f_k inside H's polygon is the piece itself. Inner polygon = hull of the support points
        # p_j: a point x with u_j.x < u_j.p_(j+1) for all j is in none of the ears (p_j, v_j, p_(j+1))
        # between it and the tangent-line polygon, so in the hull; outer polygon: u_j.x < h_j for all j.
        apart = np.any(f_lo[k_of] > hx[idx] + tol, axis=1)
        bound = hx if px is None else np.einsum("kdi,di->kd", np.roll(px, -1, axis=1), u)
        within = np.all(f_hi[k_of] < bound[idx] - tol, axis=1)
        if not decide:
            apart[:], within[:] = False, False
        whole = np.zeros(len(slot), dtype=bool)
        whole[k_of[within]] = True
        # a first cell wholly covered through an unrestricted foothold set: its other pieces are inside it
        covered = np.zeros(n_cells, dtype=bool)
        covered[cells.first_a[whole & cells.first_full]] = True
        whole &= ~covered[cells.first_a]
        cell_whole = np.nonzero(covered)[0]
        todo = ~apart & ~whole[k_of] & ~covered[cells.first_a[k_of]]
        sets = np.unique(idx[todo])
        pieces = np.empty(0, dtype=object)
        if len(sets):
            sup = _Support(hx[sets], np.zeros((0, len(u), 2)) if px is None else px[sets])
            polys = np.empty(len(hx), dtype=object)
            polys[sets] = sup.outer(u) if px is None else sup.inner()
            pieces = shapely.intersection(polys[idx[todo]], cells.first_geom[k_of[todo]])
        return shapely.union_all(np.concatenate([np.array([prev], dtype=object), first[cell_whole],
                                                 cells.first_geom[whole], pieces]))

    for n in range(2, n_max + 1):
        out.append(grown(n - 2, out[-1], 0.0))
    info: dict[str, Any] = {}
    if inf:
        # ∞: the suffix sets of depth N (the second foothold followed by at most N - 2 more); the
        # outer approximation raises them by the tail bound (_tail) unless the recursion reached a fixed point
        fixed = fixed_at is not None
        eps: np.ndarray | float = 0.0
        if outer and not fixed:
            eps = _tail(cells, rel, u, opp, beta ** (depth - 2), lmax * beta / (1.0 - beta))
        out.append(grown(depth - 2, out[-1], eps))
        info = {"depth": depth if fixed_at is None else min(depth, fixed_at + 1), "fixed": fixed,
                "bound": 0.0 if fixed else eta * lmax}
    world = [shapely.affinity.translate(_polygonal(g), ankle[0], ankle[1]) for g in out]
    return world, cells.mixed_size, n_cells, info


def _polygonal(g: BaseGeometry) -> BaseGeometry:
    """The areal part of g (Polygon/MultiPolygon); lower-dimensional leftovers of the clipping dropped,
    except that a region without area (a point foot's 1-step segment) is kept as it is."""
    if g.is_empty or isinstance(g, (Polygon, MultiPolygon)):
        return g
    polys = [p for p in getattr(g, "geoms", []) if isinstance(p, (Polygon, MultiPolygon)) and p.area > 0]
    if polys:
        return shapely.union_all(polys)
    return g


class StoneCaptureRegions(CaptureRegions):
    """N-step capture regions with every step on a stone (``constrain="all"``); see :mod:`capturability._stone_regions`.

    ``geometry(n)`` / ``regions[n]`` and :attr:`margins` are the certified *inner* approximation
    (every foothold in it has a true capture plan on the stones); :meth:`outer_geometry` is the
    certified outer one. ``n_values`` is 1 … n_max and ``math.inf``, as for the unconstrained
    regions: the ∞ level holds the first footholds from which the state can be captured in some
    finite number of steps, every one on a stone (module docstring, "The ∞ level"). Its inner
    region is the inner region of depth :attr:`inf_depth` (a plan with at most that many steps
    exists); its outer region contains every foothold with a plan of any length, and exceeds the
    depth-:attr:`inf_depth` outer construction by at most :attr:`inf_bound` (m).

    Attributes
    ----------
    stones : tuple of ndarray
        The validated stones (CCW vertices, m).
    mixed_size : float
        Largest diameter sum (m) of a pair of cells left partly reachable (0: none; module docstring).
    cells : int
        Number of stones within reach (:attr:`inf_depth` l_max of the ankle).
    void : bool
        One stone holds every foothold reachable in n_max steps (the finite levels are the unconstrained ones).
    inf_depth : int
        Number of steps N of the plans behind the inner ∞ region (N >= n_max).
    """

    constrain = "all"

    def __init__(self, model: GaitModel, state: State, n_values: tuple[float, ...], calc: State, stones: list[np.ndarray],
                 geoms: list[BaseGeometry], mixed_size: float, cells: int, void: bool, chord_tol: float,
                 margins: np.ndarray | None = None, inf_depth: int = 0, outer: list[BaseGeometry] | None = None,
                 inf_info: dict[str, Any] | None = None) -> None:
        if margins is None:
            margins = np.array([g.area for g in geoms])
        holds = shapely.union_all([Polygon(s) for s in stones]) if stones else Polygon()
        super().__init__(model, state, n_values, None, None, margins, chord_tol, holds, calc)
        self.stones = tuple(stones)
        self._geoms = geoms
        self._outer: list[BaseGeometry] | None = outer
        self._inf_info: dict[str, Any] | None = inf_info
        self.mixed_size = mixed_size
        self.cells = cells
        self.void = void
        self.inf_depth = inf_depth

    def geometry(self, n: Any, index: Any = ()) -> BaseGeometry:
        """Inner approximation of the N-step region (world frame, m): every foothold in it has a plan."""
        self._flat(index)
        return self._geoms[self._level(n)]

    def _outer_levels(self) -> tuple[list[BaseGeometry], dict[str, Any]]:
        if self._outer is None or self._inf_info is None:
            n_max = len(self.n_values) - 1
            geoms, _m, _c, info = _levels(self.model, self._calc_state, list(self.stones), n_max, True, inf=True)
            if not info["fixed"]:
                # also inside the unconstrained ∞ region (stones only remove plans), its display polygon
                # (default chord tolerance 1e-4 l_max: within that of the exact arcs) widened by twice that
                free = capture_regions(self.model, self.state, n_max=1).geometry(math.inf)
                geoms[-1] = _polygonal(geoms[-1].intersection(free.buffer(2e-4 * self.model.l_max, 64)))
            self._outer, self._inf_info = geoms, info
        return self._outer, self._inf_info

    def outer_geometry(self, n: Any) -> BaseGeometry:
        """Outer approximation of the N-step region (world frame, m): every foothold with a plan is in it."""
        return self._outer_levels()[0][self._level(n)]

    def outer_margin(self, n: Any) -> float:
        """Area (m²) of :meth:`outer_geometry`."""
        return float(self.outer_geometry(n).area)

    @property
    def inf_exact(self) -> bool:
        """The ∞ level has no truncation error: the outer suffix recursion reached a fixed point (no new
        suffix set one step deeper), so the ∞ level is the depth-:attr:`inf_depth` level, with the same
        inner/outer approximation as the finite levels (void: the unconstrained regions of depth and ∞ coincide)."""
        return bool(self._outer_levels()[1]["fixed"])

    @property
    def inf_bound(self) -> float:
        r"""Truncation bound (m) of the outer ∞ region: every H(X) of the depth-N outer construction
        enlarged by :math:`\eta_N = l_{max}\beta^N/(1-\beta)^2` (void: :math:`d_\infty - d_{N-1}`); 0 when exact."""
        return float(self._outer_levels()[1]["bound"])

    @property
    def inf_converged(self) -> bool:
        """The truncation bound is within INF_TOL l_max (else the work limit INF_DEPTH_MAX stopped the depth)."""
        return self.inf_bound <= INF_TOL * self.model.l_max * (1.0 + 1e-9)

    @property
    def steps_to_capture(self) -> Any:
        """0 if 0-step capturable, else the smallest N <= n_max whose (inner) region is not empty, else ``None``
        (the ∞ level may still hold footholds: a plan with more than n_max steps, at most :attr:`inf_depth`)."""
        if self.captured:
            return 0
        return next((int(n) for n, g in zip(self.n_values, self._geoms, strict=True)
                     if not math.isinf(n) and not g.is_empty), None)

    def __repr__(self) -> str:
        ms = ", ".join(f"{'inf' if math.isinf(n) else int(n)}: {m:.4g}" for n, m in zip(self.n_values, self.margins, strict=False))
        return f"StoneCaptureRegions({self.model.name}, every step on {len(self.stones)} stones, margins m^2 {{{ms}}})"


def _void_inf(model: GaitModel, state: State, holder: np.ndarray, n_max: int, chord_tol: float | None
              ) -> tuple[CaptureRegions, int, dict[str, Any]]:
    r"""The unconstrained regions when one stone holds the disk of radius M l_max about the ankle (M >= n_max):
    every plan of at most M steps stays on it. Depth N: the smallest N in n_max … M with
    :math:`d_\infty - d_{N-1} \le` INF_TOL l_max (model without lunge, eq. 16/26a; the offsets of
    region C, Sec. 7.6.3), else M (at most N_MAX_LIMIT). Returns the regions (levels 1 … N, ∞), N and the ∞ info."""
    from .regions import N_MAX_LIMIT

    ankle = np.asarray(state.ankle, dtype=float)
    radius = Polygon(holder).exterior.distance(shapely.geometry.Point(ankle))
    top = int(min(max(math.floor(radius / model.l_max * (1.0 - 1e-12)), n_max), N_MAX_LIMIT))
    d_inf = float(model._d_no_lunge(math.inf))
    depth = max(n_max, 1)
    while depth < top and d_inf - float(model._d_no_lunge(depth - 1)) > INF_TOL * model.l_max:
        depth += 1
    bound = max(d_inf - float(model._d_no_lunge(depth - 1)), 0.0)
    free = capture_regions(model, state, n_max=depth, chord_tol=chord_tol)
    exact = free.margin(depth) == free.margin(math.inf)
    return free, depth, {"depth": depth, "fixed": bool(exact), "bound": 0.0 if exact else bound}


def stone_capture_regions(model: GaitModel, state: State, n_max: int, stones: Any, chord_tol: float | None = None
                          ) -> StoneCaptureRegions:
    """The regions of :func:`capturability.regions.capture_regions` with ``constrain="all"`` (module docstring)."""
    if isinstance(n_max, bool) or not isinstance(n_max, (int, np.integer)):
        from .errors import InvalidTypeError

        raise InvalidTypeError("n_max", f"n_max must be an integer >= 1 (got {n_max!r})")
    if not 1 <= n_max <= N_MAX_STONES:
        raise InvalidParameterError("n_max", f"n_max must be in 1 … N_MAX_STONES = {N_MAX_STONES} with constrain='all' "
                                             f"(got {n_max})")
    if isinstance(stones, MultiPolygon):
        stones = list(stones.geoms)
    polys = as_stones(stones)
    calc = model._tame_far_states(state)  # validates the state
    if state.shape != ():
        raise InvalidParameterError("state", "constrain='all' computes the regions of a single state (index the batch)")
    n_values = tuple(float(n) for n in range(1, int(n_max) + 1)) + (math.inf,)
    ankle = np.asarray(state.ankle, dtype=float)
    reach = Polygon(_disk(n_max * model.l_max, True) + ankle)
    tol = 1e-4 * model.l_max if chord_tol is None else float(chord_tol)
    holder = next((p for p in polys if Polygon(p).covers(reach)), None)
    if holder is not None:  # the constraint is void: the unconstrained regions (exact arcs)
        free, depth, info = _void_inf(model, state, holder, int(n_max), chord_tol)
        geoms = [free.geometry(n) for n in n_values[:-1]] + [free.geometry(depth)]
        outer = geoms[:-1] + [free.geometry(math.inf)]
        margins = np.array([free.margin(n) for n in n_values[:-1]] + [free.margin(depth)])
        return StoneCaptureRegions(model, state, n_values, calc, polys, geoms, 0.0, 1, True, tol, margins=margins,
                                   inf_depth=depth, outer=outer, inf_info=info)
    geoms, mixed, n_cells, info = _levels(model, calc, polys, int(n_max), False, inf=True)
    return StoneCaptureRegions(model, state, n_values, calc, polys, geoms, mixed, n_cells, False, tol,
                               inf_depth=int(info["depth"]))

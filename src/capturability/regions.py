r"""N-step capture regions and capturability margins (Sec. 5.7, 6.6, 7.6, 8; Fig. 6, 8, 11, 12).

The construction follows the paper for every model and extends it to every state:

1. **Region A** — effective ICPs reachable at the earliest step time: the foot reflected
   through the effective ICP and scaled by :math:`k = e^{\omega_0 t_r} - 1`,
   :math:`A = (1+k)\tilde{\boldsymbol\xi} - kF` (Sec. 6.6.1, eq. 22 with Theorem 2); a point
   for a point foot (Sec. 5.7.1). :math:`t_r` is the time until a step is allowed
   (0 once allowed: then A is the current effective ICP).
2. **Region B** — A widened by an available lunge, :math:`B = A \oplus \mathrm{disk}(\delta)`,
   :math:`\delta = \|\Delta\mathbf r_{CMP*}\|_{max} e^{\omega_0 t_r}` (Sec. 7.6.1, eq. 46). A lunge in
   progress is a fixed shift of the effective ICP instead (see :mod:`capturability.models`).
3. **Region C** — all later effective ICPs: the lines of sight from the foot through B,
   :math:`C = B \oplus \mathrm{cone}(B - F)` (Sec. 6.6.2, 7.6.2), a convex wedge.
4. **N-step regions** — points of the step circle within :math:`d_{N-1}` of C, with
   :math:`d_{N-1}` from (26a) (or (16)) even for the reaction-mass models (Sec. 7.6.3):
   :math:`R_N = (C \oplus \mathrm{disk}(d_{N-1})) \cap \mathrm{disk}(\mathbf r_{ankle}, l_{max})`.

A 0-step capturable state is no exception: its N-step region is, as for any state, the set
of footholds after which it is (N-1)-step capturable. With the effective ICP in F, the sets
:math:`\tilde{\boldsymbol\xi} + k(\tilde{\boldsymbol\xi} - F)` grow with k (F is convex and contains
:math:`\tilde{\boldsymbol\xi}`), so :math:`C = \tilde{\boldsymbol\xi} + \mathrm{cone}(\tilde{\boldsymbol\xi} - F)`
whatever :math:`t_r`: the whole plane (every region is the step disk) only when the ICP, or the
lunge disk about it, reaches into the interior of the foot; the outer half-plane when the ICP is
on an edge (where :class:`~capturability.controllers.MinimumStepCapture` leaves it after a
lunge), the wedge of the continued edges on a vertex, the half-plane beyond the tangent when the
lunge disk touches the foot, and the single point at a point foot, whose N-step region is then
:math:`\mathrm{disk}(\tilde{\boldsymbol\xi}, d_{N-1}) \cap \mathrm{disk}(\mathbf r_{ankle}, l_{max})`
(the 1-step region is that point). Region boundaries are segments and
circular arcs; margins (areas, Sec. 8) are computed from them exactly by Green's theorem
(:mod:`capturability._arcgeom`); the shapely geometries handed out for display and
point tests are inscribed polygons whose chords deviate from the arcs by at most
``chord_tol``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPoint, Point, Polygon
from shapely.geometry.base import BaseGeometry

from . import _arcgeom as ag
from . import _compiled, _footholds
from .errors import InvalidParameterError, InvalidTypeError
from .state import State as _State

if TYPE_CHECKING:  # pragma: no cover
    from .models import GaitModel
    from .state import State

__all__ = ["CHORD_TOL_MIN", "N_MAX_LIMIT", "CaptureRegions", "capture_regions"]

#: Largest ``n_max`` accepted by :func:`capture_regions`. The limits :math:`d_N` converge
#: geometrically (ratio :math:`e^{-\omega_0\Delta t_s}`, Sec. 5.6.2), so levels beyond a few
#: dozen differ from the ∞-step region by less than round-off for any realistic model; the
#: bound keeps the work (levels × states × boundary pieces) from exhausting memory.
N_MAX_LIMIT = 200
#: Smallest ``chord_tol`` accepted, relative to ``l_max``: a full step circle then has about
#: :math:`\pi/\sqrt{2\cdot 10^{-9}}` ≈ 70,000 vertices, the bound on the work of the display polygons.
CHORD_TOL_MIN = 1e-9


def _n_values(n_max: Any) -> tuple[float, ...]:
    if isinstance(n_max, bool) or not isinstance(n_max, (int, np.integer)):
        raise InvalidTypeError("n_max", f"n_max must be an integer >= 1 (got {n_max!r})")
    if n_max < 1:
        raise InvalidParameterError("n_max", f"n_max must be >= 1 (got {n_max})")
    if n_max > N_MAX_LIMIT:
        raise InvalidParameterError("n_max", f"n_max must be <= N_MAX_LIMIT = {N_MAX_LIMIT} (got {n_max}); "
                                    "the limits d_N converge geometrically, use N = inf for the limit")
    return tuple(float(n) for n in range(1, int(n_max) + 1)) + (math.inf,)


class CaptureRegions:
    """N-step capture regions of one state (or an array of states) of a gait model.

    Use :meth:`capturability.GaitModel.capture_regions` to make one.

    Attributes
    ----------
    model : GaitModel
    state : State
    n_values : tuple of float
        1, 2, …, n_max and ``math.inf``.
    margins : ndarray, shape (..., len(n_values))
        Exact N-step capturability margins (areas, m²), Sec. 8.
    chord_tol : float
        Largest deviation (m) of the display polygons' chords from the true arcs.

    Examples
    --------
    >>> import capturability as cap
    >>> m = cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0, foot=cap.Foot.rectangle(0.2, 0.05, 0.1))
    >>> R = m.capture_regions(cap.State(com=(0, 0), com_velocity=(0.3, 0.0)), n_max=2)
    >>> R.margin(1) <= R.margin(2) <= R.margin(math.inf)
    True
    """

    def __init__(self, model: GaitModel, state: State, n_values: tuple[float, ...], data: dict[str, np.ndarray] | None,
                 pieces: ag.Pieces | None, margins: np.ndarray, chord_tol: float, footholds: BaseGeometry | None,
                 calc_state: State | None = None) -> None:
        self.model = model
        self.state = state
        # the state the construction uses: far (never capturable) entries replaced by finite stand-ins
        # (None: made on first use, GaitModel._tame_far_states)
        self._calc_state_ = calc_state
        self.n_values = n_values
        self._data_ = data
        self._pieces_ = pieces
        shape = state.shape + (len(n_values),)
        self.margins = margins if margins.shape == shape else margins.reshape(shape)
        self.margins.flags.writeable = False
        self.chord_tol = chord_tol
        self.footholds = footholds
        self._cache: dict[tuple[int, int], BaseGeometry] = {}

    @property
    def _calc_state(self) -> State:
        if self._calc_state_ is None:
            self._calc_state_ = self.model._tame_far_states(self.state)
        return self._calc_state_

    # -- construction data (computed on first use when the margins came from the compiled kernel)
    @property
    def _data(self) -> dict[str, np.ndarray]:
        if self._data_ is None:
            self._data_, self._pieces_ = _construction(self.model, self._calc_state, self.n_values)
        return self._data_

    @property
    def _pieces(self) -> ag.Pieces:
        if self._pieces_ is None:
            self._data_, self._pieces_ = _construction(self.model, self._calc_state, self.n_values)
        return self._pieces_

    # -- indexing ------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, ...]:
        return self.state.shape

    def _level(self, n: Any) -> int:
        if isinstance(n, (str, bytes, bool)):
            raise InvalidTypeError("n", f"n must be one of {list(self.n_values)} (got {n!r})")
        try:
            val = float(n)
        except (TypeError, ValueError) as exc:
            raise InvalidTypeError("n", f"n must be one of {self.n_values} (got {n!r})") from exc
        if val not in self.n_values:
            raise InvalidParameterError("n", f"n must be one of {list(self.n_values)} (got {n!r})")
        return self.n_values.index(val)

    def _flat(self, index: Any) -> int:
        """Flat batch position of ``index`` (an int or a tuple of ints, one per batch axis)."""
        if self.shape == ():
            if index is None or (isinstance(index, tuple) and index == ()):
                return 0
            raise InvalidParameterError("index", f"a single state takes no index (got index={index!r})")
        if index is None or (isinstance(index, tuple) and index == ()):
            raise InvalidParameterError(
                "index", f"these regions hold a batch of states of shape {self.shape}: pass index= "
                         f"(an int{' or a tuple of ' + str(len(self.shape)) + ' ints' if len(self.shape) > 1 else ''}) "
                         "to pick one state")
        idx = index if isinstance(index, tuple) else (index,)
        if len(idx) != len(self.shape):
            raise InvalidParameterError("index", f"index must have {len(self.shape)} entries for a batch of shape "
                                        f"{self.shape} (got index={index!r})")
        out = []
        for i, n in zip(idx, self.shape, strict=True):
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
                raise InvalidTypeError("index", f"index entries must be integers (got index={index!r})")
            if not -n <= i < n:
                raise InvalidParameterError("index", f"index {index!r} is out of range for a batch of shape {self.shape}")
            out.append(int(i) % n)
        return int(np.ravel_multi_index(tuple(out), self.shape))

    def at(self, index: Any) -> CaptureRegions:
        """The regions of one state of a batch (``index``: an int or a tuple of ints); ``self`` for a single state."""
        b = self._flat(index)
        if self.shape == ():
            return self
        data = None if self._data_ is None else {k: v[b:b + 1] for k, v in self._data_.items()}
        pieces = None
        if self._pieces_ is not None:
            pieces = ag.Pieces(**{f.name: getattr(self._pieces_, f.name)[b:b + 1] for f in dataclasses.fields(ag.Pieces)})
        idx = np.unravel_index(b, self.shape)
        margins = np.array(self.margins.reshape(-1, len(self.n_values))[b])
        calc = None if self._calc_state_ is None else self._calc_state_[idx]
        return CaptureRegions(self.model, self.state[idx], self.n_values, data, pieces, margins, self.chord_tol, self.footholds,
                              calc)

    def margin(self, n: Any) -> Any:
        """Exact N-step capturability margin (m²) for N in :attr:`n_values` (float, or array for a batch)."""
        out = self.margins[..., self._level(n)]
        return float(out) if out.ndim == 0 else out

    def geometry(self, n: Any, index: Any = ()) -> BaseGeometry:
        """Shapely geometry of the N-step region of one state (world frame, m)."""
        lev = self._level(n)
        b = self._flat(index)
        key = (b, lev)
        if key not in self._cache and self.footholds is None and self._data_ is None and self.shape == ():
            self._fast_polygons()
        if key not in self._cache:
            geom = self._region_geometry(b, lev + 1)
            if self.footholds is not None:
                geom = geom.intersection(self.footholds)
            self._cache[key] = geom
        return self._cache[key]

    def _fast_polygons(self) -> None:
        """The display polygons of every N of a single state at once: boundary points by the compiled
        kernel (:func:`capturability._fast.single_points`), hulls by shapely's vectorised functions.
        Levels that are not polygons (the segment of a point foot without offset) are left to
        :meth:`_region_geometry`."""
        fast = _fast_kernel(1)
        if fast is None:
            return
        from ._fast_capture import region_points

        status, pts, counts, rhos = region_points(self.model, self.state, self.n_values, self.chord_tol)
        if status == 1:
            disk = self._disk_at(self.state.ankle)
            for lev in range(len(self.n_values)):
                self._cache[(0, lev)] = disk
            return
        if status == 2:
            for lev in range(len(self.n_values)):
                self._cache[(0, lev)] = Polygon()
            return
        counts = np.asarray(counts)
        polys = counts >= 4  # closed rings (the first point repeated at the end) of at least three points
        levels = np.nonzero(polys)[0]
        hull_of = {}
        if len(levels):
            starts = np.zeros(len(counts) + 1, dtype=np.int64)
            np.cumsum(counts, out=starts[1:])
            first, last = int(levels[0]), int(levels[-1])
            if last - first + 1 == len(levels):  # one run of rings (the usual case): a slice, no copy
                coords, offsets = pts[starts[first]:starts[last + 1]], starts[first:last + 2] - starts[first]
            else:  # the rings only (shapely wants them contiguous)
                coords = np.concatenate([pts[starts[lev]:starts[lev + 1]] for lev in levels])
                offsets = np.zeros(len(levels) + 1, dtype=np.int64)
                np.cumsum(counts[levels], out=offsets[1:])
            # one vectorised call, the rings known to be valid (convex, counter-clockwise, closed): no hull, no make_valid
            geoms = shapely.from_ragged_array(shapely.GeometryType.POLYGON, coords + self.state.ankle,
                                              (offsets, np.arange(len(levels) + 1, dtype=np.int64)))
            hull_of = dict(zip(levels.tolist(), geoms.tolist(), strict=True))
        point_foot = self.model.foot_or_none is None
        for lev in range(len(self.n_values)):
            if point_foot and rhos[lev] <= 0.0:  # no offset: a segment on the ICP ray (as _region_geometry)
                s0 = int(np.sum(counts[:lev]))
                if counts[lev] == 2:  # from region A outwards to the step circle, as the reference's segment
                    ends = pts[s0:s0 + 2]
                    x0, y0, x1, y1 = ends.ravel().tolist()
                    if math.hypot(x0, y0) > math.hypot(x1, y1):
                        ends = ends[::-1]
                    self._cache[(0, lev)] = LineString(ends + self.state.ankle)
                continue  # else a point or nothing: _region_geometry
            h = hull_of.get(lev)
            self._cache[(0, lev)] = h if isinstance(h, Polygon) else Polygon()

    def __getitem__(self, n: Any) -> Any:
        if self.shape == ():
            return self.geometry(n)
        out = np.empty(self.shape, dtype=object)
        for idx in np.ndindex(*self.shape):
            out[idx] = self.geometry(n, idx)
        return out

    def __iter__(self) -> Iterator[float]:
        return iter(self.n_values)

    def __len__(self) -> int:
        return len(self.n_values)

    def items(self) -> Iterator[tuple[float, Any]]:
        for n in self.n_values:
            yield n, self[n]

    # -- construction sets ------------------------------------------------------------------
    def _region_geometry(self, b: int, lev: int) -> BaseGeometry:
        ankle = self._data["ankle"][b]
        if self._data["plane"][b]:
            return self._disk(b)
        p = self._pieces
        rho = float(self._data["rho"][b, lev])
        if rho <= 0.0 and self.model.foot_or_none is None:  # point foot: a ray / segment (finite foot: a wedge)
            keep = np.nonzero(p.seg_keep[b, lev])[0]
            if len(keep) == 0:
                w = self._data["wedge"][b]
                if np.all(w == w[0]) and np.hypot(*(w[0] - ankle)) <= self.model.l_max:
                    return Point(w[0])  # captured on a point foot: region C is the ICP itself
                return Polygon()
            j = keep[0]
            a, c = p.seg_a[b, lev, j] + ankle, p.seg_b[b, lev, j] + ankle
            return LineString([a, c]) if np.linalg.norm(c - a) > 0 else Point(a)
        pts = ag.boundary_points(p, b, lev, self.chord_tol)
        if len(pts) < 3:
            return Polygon()
        hull = MultiPoint(pts + ankle).convex_hull
        return hull if isinstance(hull, Polygon) else Polygon()

    def _disk(self, b: int) -> Polygon:
        return self._disk_at(self._data["ankle"][b])

    def _disk_at(self, c: np.ndarray) -> Polygon:
        th = ag.arc_samples(0.0, 2 * math.pi, self.model.l_max, self.chord_tol)[:-1]
        return Polygon(c + self.model.l_max * np.stack([np.cos(th), np.sin(th)], -1))

    @property
    def step_circle(self) -> Any:
        """Disk of reachable step locations, radius l_max about the ankle (Sec. 5.2)."""
        return self._per_state(self._disk)

    def _per_state(self, fn: Any) -> Any:
        if self.shape == ():
            return fn(0)
        out = np.empty(self.shape, dtype=object)
        for idx in np.ndindex(*self.shape):
            out[idx] = fn(self._flat(idx))
        return out

    def _region_a(self, b: int) -> BaseGeometry:
        a = self._data["region_a"][b]
        if self.model.foot_or_none is None or self._data["k"][b] == 0:
            return Point(a[0])
        return Polygon(a)

    def _region_b(self, b: int) -> BaseGeometry:
        ra = self._region_a(b)
        d = float(self._data["delta"][b])
        if d <= 0 or ra.is_empty:
            return ra
        return ra.buffer(d, quad_segs=max(8, int(math.ceil(math.pi / 2 / math.acos(max(0.0, 1 - self.chord_tol / d))))))

    @property
    def region_a(self) -> Any:
        """Effective ICPs reachable at the earliest step time without the lunge (Fig. 8), shapely."""
        return self._per_state(self._region_a)

    @property
    def region_b(self) -> Any:
        """Region A offset by the lunge's reach (Fig. 11, region B), shapely."""
        return self._per_state(self._region_b)

    @property
    def region_c(self) -> Any:
        """Reachable effective ICPs before the step, clipped to the step circle (Fig. 11, region C).

        For a 0-step capturable state: the step disk when the ICP (or the lunge disk) reaches into
        the foot's interior, else the half-plane, wedge or point of the module docstring, clipped.
        """
        return self._per_state(lambda b: self._region_geometry(b, 0))

    @property
    def captured(self) -> Any:
        """Whether the state is 0-step capturable (Sec. 6.5.1, 7.5.1).

        Its regions are the whole step disk only when the ICP (or the lunge disk) reaches into
        the interior of the foot; on the foot's edge, at a point foot or with the lunge disk
        touching the foot they are smaller (module docstring).
        """
        c = self._data["captured"].reshape(self.shape)
        return bool(c) if c.ndim == 0 else c

    @property
    def whole_plane(self) -> Any:
        """Whether region C is the whole plane (the ICP, or the lunge disk, reaches into the foot's
        interior), so that every N-step region is the step disk."""
        c = self._data["plane"].reshape(self.shape)
        return bool(c) if c.ndim == 0 else c

    @property
    def icp(self) -> np.ndarray:
        """The ICP of the state (m), eq. (8)."""
        return self.state.com + self.state.com_velocity / self.model.omega0

    @property
    def effective_icp(self) -> np.ndarray:
        """The ICP minus the remaining effect of a lunge in progress (m)."""
        return self._data["xi"].reshape(self.shape + (2,)) + 0.0

    @property
    def offsets(self) -> np.ndarray:
        """Offset of region C for each N: d_{N-1} of the model without lunge (m)."""
        return np.array([self.model._d_no_lunge(n - 1) for n in self.n_values])

    @property
    def steps_to_capture(self) -> Any:
        r"""Smallest N for which the state is N-step capturable, stepping only on :attr:`footholds`.

        Without footholds this is :meth:`GaitModel.steps_to_capture`. With footholds it is 0 for a
        0-step capturable state (no step is needed), else the smallest N >= 1 whose N-step region
        meets the footholds (possibly beyond ``n_max``): with :math:`D` the distance from region
        C to the footholds inside the step circle, the smallest N with :math:`d_{N-1} \ge D`
        (:math:`d` of the model without lunge, Sec. 7.6.3). ``None`` (batch:
        :data:`~capturability.models.NOT_CAPTURABLE`) when no N suffices, ``math.inf`` (batch:
        :data:`~capturability.models.INFINITE_STEPS`) when only the limit does.
        """
        if self.footholds is None:
            return self.model.steps_to_capture(self.state)
        from .models import INFINITE_STEPS, NOT_CAPTURABLE

        data = self._data
        flat = np.empty(len(data["ankle"]), dtype=np.int64)
        for b in range(len(flat)):
            if data["captured"][b]:
                flat[b] = 0
                continue
            dist = _footholds.distance_to_holds(data["wedge"][b] - data["ankle"][b], self.footholds, data["ankle"][b],
                                                self.model.l_max)
            flat[b] = _steps_for_distance(self.model, max(dist - float(data["delta"][b]), 0.0))
        if self.shape == ():
            val = int(flat[0])
            return None if val == NOT_CAPTURABLE else (math.inf if val == INFINITE_STEPS else val)
        return flat.reshape(self.shape)

    # -- output ----------------------------------------------------------------------------
    def plot(self, ax: Any = None, *, index: Any = None, **kwargs: Any) -> Any:
        """Draw the regions as in the paper's Figures 6, 8 and 11 (matplotlib axes).

        ``index`` picks the state of a batch (an int or a tuple of ints); a batch without it is
        refused with an :class:`~capturability.errors.InvalidParameterError` naming ``index``.
        """
        from .plotting import plot_regions

        return plot_regions(self.at(index), ax=ax, **kwargs)

    def to_geojson(self, index: Any = None) -> dict[str, Any]:
        """GeoJSON FeatureCollection (RFC 7946): one feature per N with its exact margin (m²).

        Polygons have counter-clockwise outer rings and clockwise holes (RFC 7946, Sec. 3.1.6).
        Each feature's properties: ``n`` the number of steps as a JSON number, ``null`` for
        N = ∞ (JSON has no infinity), ``n_label`` the text "1", "2", … or "inf", and ``margin``.
        An empty region has ``"geometry": null``. ``index`` picks the state of a batch.
        """
        one = self.at(index)
        feats = []
        for lev, n in enumerate(one.n_values):
            geom = one.geometry(n)
            feats.append({"type": "Feature",
                          "geometry": shapely.geometry.mapping(_rfc7946(geom)) if not geom.is_empty else None,
                          "properties": {"n": None if math.isinf(n) else int(n), "n_label": "inf" if math.isinf(n) else str(int(n)),
                                         "margin": float(one.margins[lev])}})
        return {"type": "FeatureCollection", "features": feats}

    def __repr__(self) -> str:
        if self.shape:
            return f"CaptureRegions({self.model.name}, batch {self.shape}, n_values={self.n_values})"
        ms = ", ".join(f"{'inf' if math.isinf(n) else int(n)}: {m:.4g}" for n, m in zip(self.n_values, self.margins, strict=False))
        return f"CaptureRegions({self.model.name}, margins m^2 {{{ms}}})"


def capture_regions(model: GaitModel, state: State, n_max: int = 4, *, footholds: Any = None,
                    chord_tol: float | None = None, constrain: str = "next") -> CaptureRegions:
    """N-step capture regions of ``state`` for N = 1 … ``n_max`` and ∞.

    Parameters
    ----------
    model : GaitModel
    state : State
        A state or an array of states (world frame, SI).
    n_max : int
        Largest finite N, 1 <= n_max <= :data:`N_MAX_LIMIT` (200).
    footholds : shapely Polygon/MultiPolygon or sequence of them, optional
        Allowed stepping areas (Fig. 2c, m); every region is intersected with their union.
        Coordinates are limited to :data:`capturability._footholds.COORD_MAX` (1e9 m) in magnitude.
    chord_tol : float, optional
        Chord tolerance of the display polygons (m), default ``1e-4 * l_max``, at least
        :data:`CHORD_TOL_MIN` ``* l_max`` (1e-9 l_max).
    constrain : {"next", "all"}
        ``"next"`` (default): the footholds constrain the next step only (the later steps land
        anywhere). ``"all"``: every step lands on a stone; ``footholds`` are then convex stones and
        the result is a :class:`~capturability._stone_regions.StoneCaptureRegions` with levels
        1 … n_max (n_max <= 8) and ∞ (certified inner/outer approximations; the ∞ level from plans of
        up to ``inf_depth`` steps), see :mod:`capturability._stone_regions`.

    Returns
    -------
    CaptureRegions
    """
    if constrain != "next":
        if not isinstance(constrain, str) or constrain != "all":
            raise InvalidParameterError("constrain", f"constrain must be 'next' or 'all' (got {constrain!r})")
        if footholds is None:
            raise InvalidParameterError("footholds", "constrain='all' needs footholds (the stones every step must land on)")
        from ._stone_regions import stone_capture_regions

        return stone_capture_regions(model, state, n_max, footholds, chord_tol)
    n_values = _N_VALUES.get(n_max) if type(n_max) is int else None
    if n_values is None:
        n_values = _n_values(n_max)
    if chord_tol is None:
        chord_tol = 1e-4 * model.l_max
    else:
        from . import _validate as v

        chord_tol = v.scalar("chord_tol", chord_tol, unit="m", positive=True)
        if chord_tol < CHORD_TOL_MIN * model.l_max:
            raise InvalidParameterError(
                "chord_tol", f"chord_tol must be >= CHORD_TOL_MIN * l_max = {CHORD_TOL_MIN * model.l_max:.6g} m "
                             f"(got {chord_tol:.6g} m): finer display polygons would need too many vertices")
    holds = None if footholds is None else _footholds.as_geometry(footholds)
    if holds is None:
        if type(state) is _State and state._shape == ():  # type: ignore[attr-defined]
            area = _single_margins(model, state, n_values)
            if area is not None:
                return CaptureRegions(model, state, n_values, None, None, area, float(chord_tol), None)
        fast = _fast_kernel(math.prod(getattr(state, "shape", ())))
        if fast is not None:  # compiled: validation, far screen and margins in one pass (regions built on first use)
            from ._fast_capture import region_margins

            area, _ = region_margins(model, state, n_values)
            return CaptureRegions(model, state, n_values, None, None, area, float(chord_tol), None)
    calc = model._tame_far_states(state)  # validates the state; far entries (never capturable) get finite stand-ins
    data, p = _construction(model, calc, n_values)
    area = ag.area(p)[:, 1:]
    area = np.where(data["plane"][:, None], math.pi * model.l_max**2, area)
    if holds is not None:
        area = _footholds.clipped_areas(p, data, holds, model.l_max)[:, 1:]
    return CaptureRegions(model, state, n_values, data, p, area, float(chord_tol), holds, calc)


#: n_values of the usual n_max (the tuple of floats, built once)
_N_VALUES: dict[int, tuple[float, ...]] = {n: _n_values(n) for n in range(1, 9)}


def _steps_for_distance(model: GaitModel, dist: float) -> int:
    """Smallest N >= 1 with d_{N-1} >= dist (model without lunge), coded as in ``steps_to_capture``."""
    from .models import INFINITE_STEPS, NOT_CAPTURABLE

    tol = 1e-12 * model.z0
    d_inf = float(model._d_no_lunge(math.inf))
    if dist > d_inf + tol:
        return NOT_CAPTURABLE
    if dist >= d_inf - tol:
        return INFINITE_STEPS
    n = 0
    e = model.step_ratio
    excess = dist - model.r_max
    if excess > 0:
        q = model.l_max * e / (1.0 - e)
        n = max(0, math.ceil(math.log1p(-excess / q) / math.log(e)) - 1)
    while float(model._d_no_lunge(n)) < dist - tol:  # guard the rounding of the closed-form inverse
        n += 1
    while n > 0 and float(model._d_no_lunge(n - 1)) >= dist - tol:
        n -= 1
    return n + 1


def _rfc7946(geom: BaseGeometry) -> BaseGeometry:
    """``geom`` with counter-clockwise outer rings and clockwise holes (RFC 7946, Sec. 3.1.6)."""
    return shapely.orient_polygons(geom, exterior_cw=False)


def _offsets(model: GaitModel, n_values: tuple[float, ...]) -> tuple[np.ndarray, float]:
    """d_{N-1} of the model without lunge for each N (m), and the window radius about the ankle (m)."""
    d_off = np.array([model._d_no_lunge(n - 1) for n in n_values])
    return d_off, model.l_max + model.r_max + float(d_off[-1])


def _construction(model: GaitModel, state: State, n_values: tuple[float, ...]) -> tuple[dict[str, np.ndarray], ag.Pieces]:
    """Regions A, B, the wedge and the boundary pieces of every level (numpy reference path)."""
    d_off, window = _offsets(model, n_values)
    w = model._wedge(state, window=window)
    delta = w["delta"]
    rho = np.concatenate([delta[:, None], delta[:, None] + d_off[None, :]], axis=1)  # level 0: region C
    poly = w["wedge"] - w["ankle"][:, None, :]
    radius = np.full(len(delta), model.l_max)
    p = ag.pieces(poly, rho, radius)
    data = dict(w)
    data["rho"] = rho
    return data, p


_FAST: Any = None


def _single_margins(model: GaitModel, state: State, n_values: tuple[float, ...]) -> np.ndarray | None:
    """Margins (L,) of one state by :func:`capturability._fast.single`, the lean path of a single call.

    What depends only on the model and the levels (the foot's vertices, the kernel's parameter
    vector, the offsets :math:`d_{N-1}`, the lunge radius) is looked up in one dictionary; the state
    was validated when it was made, and with no CoP and no lunge in progress
    :meth:`GaitModel.check_state` has nothing left to check. ``None`` (the general path answers) for
    such states, without numba, or while the kernel compiles.
    """
    if state.cop is not None:
        return None
    status = state.lunge.status
    if status == "in_progress":
        return None
    args = model.__dict__.get("_fast_region_single")
    if args is None:
        args = {}
        object.__setattr__(model, "_fast_region_single", args)
    got = args.get(n_values)
    if got is None:
        fast = _fast_kernel(1)
        if fast is None:
            return None
        from ._fast_capture import region_params

        data, offsets, q = region_params(model, n_values)
        got = args[n_values] = (fast, data.foot_local, float(data.radius_available), q, offsets)
    elif _FAST is not None or _compiled.no_numba():  # forced numpy path (tests, benchmarks), checked per call
        return None
    fast, foot_local, radius_available, q, offsets = got
    cx, cy = state.com.tolist()
    vx, vy = state.com_velocity.tolist()
    ax, ay = state.ankle.tolist()
    out, _ = fast.single(cx, cy, vx, vy, ax, ay, float(state.foot_yaw), float(state.time_since_step), foot_local,
                         radius_available if status == "available" else 0.0, 0.0, 0.0, q, offsets)
    return out  # type: ignore[no-any-return]


def _fast_kernel(size: int = 1) -> Any:
    """The compiled margin kernel (:mod:`capturability._fast`), or ``None`` (numpy path).

    ``None`` without numba, and while the kernel compiles in the background on a cold numba
    cache (:mod:`capturability._compiled`: one line on stderr says so; batches of ``size`` >=
    ``_compiled.WAIT_BATCH`` states wait for it). Set ``CAPTURABILITY_NO_NUMBA=1`` to force the
    numpy path (same results to 1e-12).
    """
    if _FAST is not None:
        return None if _compiled.no_numba() else (_FAST or None)  # a module set by hand (tests), or False for "never"
    return _compiled.get("_fast", size)

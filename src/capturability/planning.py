r"""Capture plans on stepping stones: the fewest steps, every one on a stone (Fig. 2c, Sec. 3).

:func:`plan_capture` finds the input sequence (footholds, step times, CoPs) that captures a
state in the fewest steps :math:`n \le n_{max}` with every foothold on one of the given convex
stones, and among those the one with the largest margin (every step at most
:math:`l_{max} - t` long, every foothold at least t inside its stone, t maximised).

**Method.** For n = 0, 1, ..., n_max: the certified *outer* stone-constrained capture regions
(:mod:`capturability._stone_regions`) tell which n can have a plan at all (an empty outer
region: none) and on which stones its first foothold can be; for each such first stone a
mixed-integer linear program (first stone fixed) finds the plan with the largest margin, and
the first n with a plan returns the best of them. The program
is the one documented in :mod:`capturability.verify_stones` (ICP dynamics eq. (22) written
exactly for the first stance through the perspective :math:`\mathbf u = (e^{T_1}-1)\mathbf c_0`,
a grid of durations (:data:`~capturability.verify_stones.TIME_GRID`) for the later stances with
an exact big-M, one binary per (step, stone), circles replaced by *inscribed* regular polygons
so that every plan found obeys the true limits). It is assembled here directly as sparse
matrices for :func:`scipy.optimize.milp` (HiGHS) — a second, independent implementation of
the cvxpy program of :mod:`capturability.verify_stones`, which the tests compare it with.

*What is exact and what is not.* A returned plan is a true capture plan (checked by replay in
:func:`capturability.simulate`). ``None`` means: no plan with the inscribed polygons
(radii :math:`\cos(\pi/32)` = 0.995 of the true ones) and the stance durations of the grid;
a plan that needs a step within 0.5 % of :math:`l_{max}` or a later stance duration off the
grid may be missed. The margin is maximised to a relative gap of :data:`MARGIN_REL_GAP`.
Unlike :mod:`capturability.verify_stones`, the planner also uses the closed-form limits
:math:`d_N` (eq. 16/26a): it skips an n for which the state is not n-step capturable without
stones, and cuts the ICP after step i to within :math:`d_{n-i}` of the ankle (both valid, since
stones only remove options).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from shapely.geometry import Polygon

from . import verify_stones as _vs
from ._stones import halfplanes
from .errors import InvalidParameterError, InvalidTypeError, SolverError
from .models import GaitModel
from .simulation import Action, Trajectory, simulate
from .state import State
from .verify_stones import _a0_max, _dist_to_origin, _start, _zero_margin

__all__ = ["CapturePlan", "PlanFollower", "PlanningTimeLimit", "plan_capture"]

#: Relative optimality gap of the margin search (the reported margin is within this factor of the best).
MARGIN_REL_GAP = 1e-4
#: Largest n_max accepted by :func:`plan_capture`.
N_MAX_PLAN = 8
#: Sides of the inscribed circle polygons and the stance-duration grid: the same as the program of
#: :mod:`capturability.verify_stones`, so that the two implementations answer the same question.
SIDES = _vs.SIDES
TIME_GRID: tuple[float, ...] = _vs.TIME_GRID


class PlanningTimeLimit(SolverError):
    """The planner's mixed-integer program hit ``time_limit`` before deciding."""


@dataclass(frozen=True)
class CapturePlan:
    """A capture plan on stones (SI units, world frame, simulation clock).

    Attributes
    ----------
    model : GaitModel
    state : State
    stones : tuple of ndarray
        The validated stones (CCW vertices, m).
    n_steps : int
        Number of steps (the fewest possible within n_max).
    margin : float
        Margin t (m): steps at most l_max - t, footholds at least t inside their stones.
    margin_optimal : bool
        Whether the margin was proven the largest (False if the time limit cut the search).
    footholds : ndarray (n, 2)
        Ankles of steps 1..n (m).
    stone_indices : tuple of int
        Stone under each step.
    step_times : ndarray (n,)
        Times of the steps (s, same clock as ``state.time``).
    cops : ndarray (n + 1, 2)
        Constant CoP of every stance (m); the last is the final ICP (held still).
    foot_yaws : ndarray (n,)
        Yaw of each new foot (rad): toe toward its CoP (footnote 6).
    icps : ndarray (n + 1, 2)
        ICP now and just before every step (m).
    """

    model: GaitModel
    state: State
    stones: tuple[np.ndarray, ...] = field(repr=False)
    n_steps: int
    margin: float
    margin_optimal: bool
    footholds: np.ndarray
    stone_indices: tuple[int, ...]
    step_times: np.ndarray
    cops: np.ndarray
    foot_yaws: np.ndarray
    icps: np.ndarray

    def controller(self) -> PlanFollower:
        """A controller for :func:`capturability.simulate` that executes the plan."""
        return PlanFollower(self)

    def simulate(self, duration: float | None = None, **kwargs: Any) -> Trajectory:
        """Replay the plan in :func:`capturability.simulate` (default: until 3/omega0 after the last step)."""
        last = float(self.step_times[-1]) if self.n_steps else float(self.state.time)
        if duration is None:
            duration = last - float(self.state.time) + 3.0 / self.model.omega0
        return simulate(self.model, self.state, self.controller(), duration, **kwargs)

    def icp_path(self, samples: int = 40) -> np.ndarray:
        """ICP at ``samples`` times per stance (m), from eq. (22) with the plan's constant CoPs."""
        w = self.model.omega0
        pts = [self.icps[0]]
        t_prev = float(self.state.time)
        for i in range(self.n_steps):
            h = float(self.step_times[i]) - t_prev
            tau = np.linspace(0.0, h, samples)[1:]
            pts.extend(np.exp(w * tau)[:, None] * (self.icps[i] - self.cops[i]) + self.cops[i])
            t_prev = float(self.step_times[i])
        return np.asarray(pts)

    def plot(self, ax: Any = None) -> Any:
        """Top view: stones, feet, footholds (numbered), ICP path, CoPs (matplotlib axes)."""
        from . import plotting

        ax = plotting.new_axes(ax)
        for k, poly in enumerate(self.stones):
            closed = np.vstack([poly, poly[:1]])
            ax.fill(closed[:, 0], closed[:, 1], color="tan", alpha=0.6, ec="saddlebrown", lw=0.8, label="stones" if k == 0 else None)
        foot = self.model.foot_or_none
        ankles = [np.asarray(self.state.ankle, dtype=float), *self.footholds]
        yaws = [float(self.state.foot_yaw), *self.foot_yaws]
        if foot is not None:
            for i, (a, yw) in enumerate(zip(ankles, yaws, strict=True)):
                plotting.draw_foot(ax, foot.placed(a, yw), label="feet" if i == 0 else None, alpha=0.35)
        arr = np.asarray(ankles)
        ax.plot(arr[:, 0], arr[:, 1], "k+--", ms=10, mew=1.5, lw=0.8, label="footholds", zorder=7)
        for i, p in enumerate(self.footholds):
            ax.annotate(f"{i + 1}", p, textcoords="offset points", xytext=(4, 4), fontsize=8)
        path = self.icp_path()
        ax.plot(path[:, 0], path[:, 1], "-", color="tab:red", lw=1.2, label="ICP", zorder=8)
        ax.plot(self.cops[:, 0], self.cops[:, 1], "o", color="tab:green", ms=4, label="CoP", zorder=9)
        ax.set_title(f"{self.model.name}: capture in {self.n_steps} step(s) on stones, margin {self.margin:.3g} m")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.legend(loc="best", fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        return ax


class PlanFollower:
    """Controller executing a :class:`CapturePlan`: CoP of each stance, steps at the planned times.

    After the last step the CoP is put on the ICP (inside the foot), which then stays still.
    """

    def __init__(self, plan: CapturePlan) -> None:
        if not isinstance(plan, CapturePlan):
            raise InvalidTypeError("plan", f"plan must be a CapturePlan (got {type(plan).__name__})")
        self.plan = plan
        self.k = 0

    def reset(self) -> None:
        self.k = 0

    def __repr__(self) -> str:
        return f"PlanFollower({self.plan.n_steps} steps)"

    def __call__(self, time: float, state: State, model: GaitModel) -> Action:
        p = self.plan
        tol = 1e-9 * model.z0
        while self.k < p.n_steps and np.linalg.norm(np.asarray(state.ankle) - p.footholds[self.k]) <= tol:
            self.k += 1
        k = self.k
        if k < p.n_steps:
            return Action(step=p.footholds[k], foot_yaw=float(p.foot_yaws[k]), step_time=float(p.step_times[k]),
                          cop=p.cops[k])
        xi = np.asarray(state.com) + np.asarray(state.com_velocity) / model.omega0
        return Action(cop=xi)


# --------------------------------------------------------------------------- the program
class _Rows:
    """Sparse constraint rows lo <= A x <= hi."""

    def __init__(self) -> None:
        self.r: list[int] = []
        self.c: list[int] = []
        self.v: list[float] = []
        self.lo: list[float] = []
        self.hi: list[float] = []

    def add(self, cols: Any, vals: Any, lo: float, hi: float) -> None:
        row = len(self.lo)
        for cc, vv in zip(cols, vals, strict=True):
            if vv != 0.0:
                self.r.append(row)
                self.c.append(int(cc))
                self.v.append(float(vv))
        self.lo.append(lo)
        self.hi.append(hi)


class _Layout:
    """Column indices of the program's variables."""

    def __init__(self, n: int, k: int, g: int) -> None:
        self.n, self.k, self.g = n, k, g
        nxt = 0

        def take(count: int) -> int:
            nonlocal nxt
            start, nxt = nxt, nxt + count
            return start

        self.s0 = take(2 * n)
        self.x0 = take(2 * (n + 1))
        self.t = take(1)
        self.a0 = take(1)
        self.u0 = take(2)
        self.w0 = take(2 * g * max(n - 1, 0))  # W_ij: ICP at the end of stance i minus its ankle, option j
        self.e0 = take(2 * g * max(n - 1, 0))  # E_ij: CoP minus ankle (scaled by z_ij)
        self.ss0 = take(2 * n * k)  # S_ik: foothold i on stone k (scaled by y_ik)
        self.tt0 = take(n * k)  # T_ik = t y_ik
        self.int0 = nxt
        self.y0 = take(n * k)
        self.z0 = take(max(n - 1, 0) * g)
        self.size = nxt

    def s(self, i: int, d: int) -> int:
        return self.s0 + 2 * i + d

    def x(self, i: int, d: int) -> int:
        return self.x0 + 2 * i + d

    def w(self, i: int, j: int, d: int) -> int:  # stance i >= 1
        return self.w0 + 2 * ((i - 1) * self.g + j) + d

    def e(self, i: int, j: int, d: int) -> int:
        return self.e0 + 2 * ((i - 1) * self.g + j) + d

    def ss(self, i: int, k: int, d: int) -> int:
        return self.ss0 + 2 * (i * self.k + k) + d

    def tt(self, i: int, k: int) -> int:
        return self.tt0 + i * self.k + k

    def y(self, i: int, k: int) -> int:
        return self.y0 + i * self.k + k

    def z(self, i: int, j: int) -> int:  # stance i >= 1
        return self.z0 + (i - 1) * self.g + j


@dataclass
class _Problem:
    xi0: np.ndarray
    foot0: np.ndarray | None
    t_rem: float
    r: float
    lmax: float
    dt: float
    stones: list[np.ndarray]
    d_free: list[float]  # unconstrained capture limits d_0..d_nmax (dimensionless): valid cuts


def _solve(pb: _Problem, n: int, maximize: bool, time_limit: float, first: set[int] | None = None
           ) -> tuple[np.ndarray, _Layout, list[int], bool] | None:
    r"""The program of the module docstring in hull (perspective) form for both disjunctions.

    Stance durations: with :math:`\mathbf v_i = \boldsymbol\xi_i - \mathbf s_i`,
    :math:`\mathbf w_i = \boldsymbol\xi_{i+1} - \mathbf s_i`, option j means
    :math:`\mathbf v_i = b_j\mathbf w_i + (1-b_j)\mathbf e`, :math:`\|\mathbf e\| \le r_{max}`;
    the disjunction over j is written with copies :math:`\mathbf W_{ij}, \mathbf E_{ij}` that vanish
    unless :math:`z_{ij} = 1` (the convex hull of the union, a much tighter relaxation than a
    big-M). Stones likewise: :math:`\mathbf s_i = \sum_k \mathbf S_{ik}`,
    :math:`A_k\mathbf S_{ik} \le \mathbf b_k y_{ik} - T_{ik}`, :math:`T_{ik} = t\,y_{ik}` (exact
    McCormick for a binary). Valid cuts: after step i with n - i steps left the ICP is within the
    unconstrained :math:`d_{n-i}` of the ankle (eq. 16/26a; stones only remove options).
    """
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix

    big_r = n * pb.lmax + pb.r + 1e-9
    if np.max(np.abs(pb.xi0)) > big_r:
        return None
    reach = [k for k, p in enumerate(pb.stones) if _dist_to_origin(p) <= n * pb.lmax + 1e-12]
    if not reach:
        return None
    grid = np.asarray(TIME_GRID)
    b_opts = np.exp(-(pb.dt + grid))
    g = len(grid)
    lay = _Layout(n, len(reach), g)
    rho = math.cos(math.pi / SIDES)
    ang = 2.0 * math.pi * (np.arange(SIDES) + 0.5) / SIDES
    dirs = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    lo = np.full(lay.size, -big_r)
    hi = np.full(lay.size, big_r)
    integrality = np.zeros(lay.size)
    lo[lay.x(0, 0):lay.x(0, 1) + 1] = hi[lay.x(0, 0):lay.x(0, 1) + 1] = pb.xi0
    lo[lay.t], hi[lay.t] = 0.0, (pb.lmax if maximize else 0.0)
    lo[lay.a0], hi[lay.a0] = math.exp(pb.t_rem), _a0_max(pb.xi0, pb.foot0, big_r, pb.t_rem)
    lo[lay.u0:lay.u0 + 2], hi[lay.u0:lay.u0 + 2] = -np.inf, np.inf
    lo[lay.w0:lay.ss0] = -2.0 * big_r
    hi[lay.w0:lay.ss0] = 2.0 * big_r
    lo[lay.tt0:lay.int0], hi[lay.tt0:lay.int0] = 0.0, (pb.lmax if maximize else 0.0)
    lo[lay.int0:], hi[lay.int0:] = 0.0, 1.0
    integrality[lay.int0:] = 1
    for kk, k in enumerate(reach):  # step i (0-based) lands within (i + 1) l_max of the ankle
        far = _dist_to_origin(pb.stones[k])
        for i in range(n):
            if far > (i + 1) * pb.lmax + 1e-12:
                hi[lay.y(i, kk)] = 0.0
        if first is not None and k not in first:  # no first foothold of an n-step plan on stone k
            hi[lay.y(0, kk)] = 0.0
    rows = _Rows()
    inf = np.inf
    # stance 0: x1 = a0 xi0 - u, u in (a0 - 1) F  (exact in the first step time)
    for d in range(2):
        rows.add([lay.x(1, d), lay.a0, lay.u0 + d], [1.0, -pb.xi0[d], 1.0], 0.0, 0.0)
    if pb.foot0 is None:
        lo[lay.u0:lay.u0 + 2] = hi[lay.u0:lay.u0 + 2] = 0.0
    else:
        a_f, b_f = halfplanes(pb.foot0)
        for q in range(len(b_f)):
            rows.add([lay.u0, lay.u0 + 1, lay.a0], [a_f[q, 0], a_f[q, 1], -b_f[q]], -inf, -b_f[q])
    # later stances: hull form of the duration options
    for i in range(1, n):
        rows.add([lay.z(i, j) for j in range(g)], np.ones(g), 1.0, 1.0)
        for d in range(2):
            cols = [lay.x(i, d), lay.s(i - 1, d)]
            vals = [1.0, -1.0]
            for j in range(g):
                cols += [lay.w(i, j, d), lay.e(i, j, d)]
                vals += [-b_opts[j], -(1.0 - b_opts[j])]
            rows.add(cols, vals, 0.0, 0.0)  # v_i = sum_j b_j W_ij + (1 - b_j) E_ij
            rows.add([lay.x(i + 1, d), lay.s(i - 1, d)] + [lay.w(i, j, d) for j in range(g)],
                     [1.0, -1.0] + [-1.0] * g, 0.0, 0.0)  # w_i = sum_j W_ij
        for j in range(g):
            zc = lay.z(i, j)
            for d in range(2):
                rows.add([lay.w(i, j, d), zc], [1.0, -2.0 * big_r], -inf, 0.0)
                rows.add([lay.w(i, j, d), zc], [-1.0, -2.0 * big_r], -inf, 0.0)
            if pb.r <= 0.0:
                lo[lay.e(i, j, 0):lay.e(i, j, 1) + 1] = hi[lay.e(i, j, 0):lay.e(i, j, 1) + 1] = 0.0
            else:
                for q in range(SIDES):
                    rows.add([lay.e(i, j, 0), lay.e(i, j, 1), zc], [dirs[q, 0], dirs[q, 1], -rho * pb.r], -inf, 0.0)
    # cuts: after step i the ICP is within d_{n-i} (unconstrained) of the ankle
    for i in range(1, n):
        d_left = pb.d_free[n - i]
        for q in range(SIDES):
            rows.add([lay.x(i, 0), lay.x(i, 1), lay.s(i - 1, 0), lay.s(i - 1, 1)],
                     [dirs[q, 0], dirs[q, 1], -dirs[q, 0], -dirs[q, 1]], -inf, d_left + 1e-9)
    # end: ICP in the last support
    if pb.r <= 0.0:
        for d in range(2):
            rows.add([lay.x(n, d), lay.s(n - 1, d)], [1.0, -1.0], 0.0, 0.0)
    else:
        for q in range(SIDES):
            rows.add([lay.x(n, 0), lay.x(n, 1), lay.s(n - 1, 0), lay.s(n - 1, 1)],
                     [dirs[q, 0], dirs[q, 1], -dirs[q, 0], -dirs[q, 1]], -inf, rho * pb.r)
    # steps
    for i in range(n):
        for q in range(SIDES):
            cols = [lay.s(i, 0), lay.s(i, 1), lay.t]
            vals = [dirs[q, 0], dirs[q, 1], 1.0]
            if i > 0:
                cols += [lay.s(i - 1, 0), lay.s(i - 1, 1)]
                vals += [-dirs[q, 0], -dirs[q, 1]]
            rows.add(cols, vals, -inf, rho * pb.lmax)
    # stones: hull form
    for i in range(n):
        rows.add([lay.y(i, kk) for kk in range(len(reach))], np.ones(len(reach)), 1.0, 1.0)
        for d in range(2):
            rows.add([lay.s(i, d)] + [lay.ss(i, kk, d) for kk in range(len(reach))],
                     [1.0] + [-1.0] * len(reach), 0.0, 0.0)
        for kk, k in enumerate(reach):
            a_k, b_k = halfplanes(pb.stones[k])
            yc, tc = lay.y(i, kk), lay.tt(i, kk)
            for q in range(len(b_k)):
                rows.add([lay.ss(i, kk, 0), lay.ss(i, kk, 1), yc, tc], [a_k[q, 0], a_k[q, 1], -b_k[q], 1.0], -inf, 0.0)
            for d in range(2):
                rows.add([lay.ss(i, kk, d), yc], [1.0, -big_r], -inf, 0.0)
                rows.add([lay.ss(i, kk, d), yc], [-1.0, -big_r], -inf, 0.0)
            if maximize:  # T_ik = t y_ik
                rows.add([tc, yc], [1.0, -pb.lmax], -inf, 0.0)
                rows.add([tc, lay.t], [1.0, -1.0], -inf, 0.0)
                rows.add([tc, lay.t, yc], [-1.0, 1.0, pb.lmax], -inf, pb.lmax)
    a_mat = coo_matrix((rows.v, (rows.r, rows.c)), shape=(len(rows.lo), lay.size)).tocsr()
    cost = np.zeros(lay.size)
    cost[lay.t] = -1.0 if maximize else 0.0
    start = _time.perf_counter()
    res = milp(cost, constraints=LinearConstraint(a_mat, rows.lo, rows.hi), integrality=integrality,
               bounds=Bounds(lo, hi), options={"time_limit": float(time_limit), "mip_rel_gap": MARGIN_REL_GAP})
    if res.status == 2:
        return None
    if res.status == 0:
        return np.asarray(res.x), lay, reach, True
    if res.status == 1 and res.x is not None:
        return np.asarray(res.x), lay, reach, False
    if res.status == 1 or _time.perf_counter() - start >= 0.95 * time_limit:
        raise PlanningTimeLimit(f"the planner's program (n = {n}) hit its time limit of {time_limit:g} s")
    raise SolverError(f"the planner's program (n = {n}) failed: {res.message}")


def plan_capture(model: GaitModel, state: State, stones: Any, n_max: int = 4, *,
                 time_limit: float = 10.0) -> CapturePlan | None:
    r"""The capture plan with the fewest steps (<= n_max), all on stones, ties broken by the largest margin.

    Parameters
    ----------
    model : GaitModel
        A model without reaction mass, or one whose lunge is used in ``state``.
    state : State
        A single state.
    stones : sequence of shapely Polygon or (m, 2) arrays
        Convex stones with positive area (m, world frame); overlapping stones are their union.
    n_max : int
        Largest number of steps, 0 <= n_max <= :data:`N_MAX_PLAN`.
    time_limit : float
        Seconds per mixed-integer program (s); :class:`PlanningTimeLimit` when a feasibility
        question is not decided in time (a margin search cut short keeps its best plan and sets
        ``margin_optimal=False``).

    Returns
    -------
    CapturePlan or None
        ``None`` when no plan with at most n_max steps exists (module docstring for the
        approximation).

    Examples
    --------
    >>> import capturability as cap
    >>> from shapely.geometry import box
    >>> m = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
    >>> s = cap.State(com=(0.0, 0.0), com_velocity=(0.45, 0.0))
    >>> plan = cap.plan_capture(m, s, [box(0.985, -0.005, 0.995, 0.005), box(1.975, -0.005, 1.985, 0.005)])
    >>> plan.n_steps, plan.stone_indices
    (2, (0, 1))
    """
    from .verify import _check_model, _check_n

    model = _check_model(model)
    if isinstance(n_max, bool) or not isinstance(n_max, (int, np.integer)):
        raise InvalidTypeError("n_max", f"n_max must be an integer (got {n_max!r})")
    n_max = _check_n(n_max, minimum=0)
    if n_max > N_MAX_PLAN:
        raise InvalidParameterError("n_max", f"n_max must be <= N_MAX_PLAN = {N_MAX_PLAN} (got {n_max})")
    polys, base, ankle, xi0, foot0, t_rem = _start(model, state, stones, time_limit, "plan_capture")
    z0, w = base.z0, base.omega0
    foot = base.foot_or_none
    pb = _Problem(xi0=xi0, foot0=foot0, t_rem=t_rem,
                  r=base.r_max / z0, lmax=base.l_max / z0, dt=base.dt_step * w,
                  stones=[(p - ankle) / z0 for p in polys],
                  d_free=[float(base.capture_limit(k)) / z0 for k in range(n_max + 1)])
    common = dict(model=model, state=state, stones=tuple(polys))
    # n = 0: the ICP is in the foot (Sec. 5.6.1, 6.5.1)
    zero = _zero_margin(xi0, foot0)
    if zero >= -1e-9:
        icp = xi0[None] * z0 + ankle
        return CapturePlan(n_steps=0, margin=max(zero, 0.0) * z0, margin_optimal=True, footholds=np.zeros((0, 2)),
                           stone_indices=(), step_times=np.zeros(0), cops=icp, foot_yaws=np.zeros(0), icps=icp,
                           **common)  # type: ignore[arg-type]
    # the certified outer stone-constrained regions (capturability._stone_regions): an n without
    # first footholds has no plan; the others restrict the first step to the stones they meet
    from ._stone_regions import _levels

    if n_max < 1 or not polys or not bool(base.is_capturable(state, n_max)):
        return None  # no stones, or not n_max-step capturable even without them (closed form)
    outer = _levels(base, base._tame_far_states(state), polys, n_max, True)[0]
    for n in range(1, n_max + 1):
        # stones only remove options: not n-step capturable without them (closed form) => no plan
        if not polys or outer[n - 1].is_empty or not bool(base.is_capturable(state, n)):
            continue
        first = [k for k, p in enumerate(polys) if outer[n - 1].distance(Polygon(p)) <= 1e-9 * z0]
        # one program per first stone (the first binaries fixed: far easier for HiGHS than the choice)
        out = None
        for k in first:
            got = _solve(pb, n, True, time_limit, {k})  # the largest margin; infeasible => None
            if got is not None and (out is None or got[0][got[1].t] > out[0][out[1].t]):
                out = got
        if out is None:
            continue
        xv, lay, reach, optimal = out
        s = np.array([[xv[lay.s(i, 0)], xv[lay.s(i, 1)]] for i in range(n)])
        x = np.array([[xv[lay.x(i, 0)], xv[lay.x(i, 1)]] for i in range(n + 1)])
        a0 = float(xv[lay.a0])
        times = [math.log(a0)]
        cops = [np.array([xv[lay.u0], xv[lay.u0 + 1]]) / (a0 - 1.0) if a0 > 1.0 + 1e-12 else np.zeros(2)]
        for i in range(1, n):
            j = int(np.argmax([xv[lay.z(i, jj)] for jj in range(lay.g)]))
            times.append(times[-1] + pb.dt + TIME_GRID[j])
            cops.append(s[i - 1] + np.array([sum(xv[lay.e(i, jj, d)] for jj in range(lay.g)) for d in range(2)]))
        cops.append(x[n])
        picked = tuple(int(reach[int(np.argmax([xv[lay.y(i, kk)] for kk in range(lay.k)]))]) for i in range(n))
        yaws = np.zeros(n)
        for i in range(n):
            rel = cops[i + 1] - s[i]
            direction = math.atan2(rel[1], rel[0]) if np.linalg.norm(rel) > 1e-12 else 0.0
            yaws[i] = 0.0 if foot is None else float(foot.optimal_yaw(direction))
        return CapturePlan(n_steps=n, margin=float(xv[lay.t]) * z0, margin_optimal=optimal,
                           footholds=s * z0 + ankle, stone_indices=picked,
                           step_times=float(state.time) + np.asarray(times) / w,
                           cops=np.asarray(cops) * z0 + ankle, foot_yaws=yaws, icps=x * z0 + ankle,
                           **common)  # type: ignore[arg-type]
    return None

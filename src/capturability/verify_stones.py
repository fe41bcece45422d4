r"""Capturability with every step on a stepping stone, decided from the definition by a MIP.

The independent check of the stone-constrained tools (:func:`capturability.plan_capture`,
``capture_regions(..., constrain="all")``). It imports nothing from the region construction
and uses no capture limit :math:`d_N`: only the ICP dynamics, eq. (12)/(21), integrated exactly
over intervals of constant CoP, eq. (22), the input limits of Sec. 5.2/6.2 (step length
:math:`l_{max}`, minimum step time :math:`\Delta t_s`, CoP in the foot) and Definition 1
(Sec. 3): capturable in :math:`\le n` steps iff some admissible input sequence with at most
n steps brings the state to one that is 0-step capturable (ICP in the support, Sec. 5.6.1,
6.5.1). Everything is dimensionless (lengths in :math:`z_0` about the stance ankle, times in
:math:`1/\omega_0`, Sec. 5.3).

**Program** (one per n; binaries :math:`y_{ik}`: step i on stone k, and :math:`z_{ij}`: time
option j of stance i). With :math:`\boldsymbol\xi_i` the ICP at step i
(:math:`\boldsymbol\xi_0` given), footholds :math:`\mathbf s_i`, equivalent constant CoPs
:math:`\mathbf c_i` (Theorem 2: a piecewise-constant CoP is no loss):

* stance 0 (the current foot F, world frame, t_r until a step is allowed), exact in the step
  time: with :math:`a_0 = e^{T_1} \ge e^{t_r}` and :math:`\mathbf u = (a_0 - 1)\mathbf c_0`,
  :math:`\boldsymbol\xi_1 = a_0\boldsymbol\xi_0 - \mathbf u` and :math:`\mathbf u \in (a_0-1)F` are
  linear (the perspective of the polygon F);
* stances :math:`1 \le i < n` (free yaw, CoP in the disk :math:`r_{max}` about the ankle, see
  :mod:`capturability.verify`): the exact backward map :math:`\boldsymbol\xi_i = b\,\boldsymbol\xi_{i+1}
  + (1-b)\mathbf c_i`, :math:`b = e^{-h}`, is bilinear in the stance time h, so h is chosen from a
  grid :math:`h = \Delta t_s + \delta_j` (:data:`TIME_GRID`), one binary per option, with a big-M
  :math:`M = 2R` that is exact: every ICP is a convex combination of later CoPs and the final ICP,
  so all of them lie in the box :math:`|x| \le R = n\,l_{max} + r_{max}` about the ankle;
* end: :math:`\boldsymbol\xi_n` within :math:`r_{max}` of :math:`\mathbf s_n` (a point foot:
  equal), i.e. 0-step capturable after the last step;
* steps: :math:`\|\mathbf s_1 - \mathbf r_{ankle}\|, \|\mathbf s_{i+1}-\mathbf s_i\| \le l_{max}`;
  stones: :math:`A_k\mathbf s_i \le \mathbf b_k + M_{ik}(1 - y_{ik})`, :math:`\sum_k y_{ik} = 1`
  (the *ankle* lands on a stone; the CoP may use the whole foot).

Circles (step circle, CoP disk, final support) are regular polygons with :data:`SIDES` sides:
inscribed for ``approximation="inner"`` (every solution is a true plan; radii shrink by the
factor :math:`\cos(\pi/m)`, 0.48 % for m = 32) or circumscribed for ``"outer"`` (infeasible
⇒ truly not capturable with the time grid). The objective maximises the margin t: every
step at most :math:`l_{max} - t` long (of the polygon) and every foothold at least t inside
its stone.

**Timing.** The first step time is exact (continuous). The later stance durations are the
grid, so an "infeasible" answer means "no plan with these durations"; a found plan is a plan.
Without stones (one stone covering every reachable foothold) earliest later steps are optimal
(Sec. 5.6, 6.5) and the grid loses nothing; with stones waiting can matter (it moves the ICP
along the line of sight, the region-C wedge), which is why the grid exists. The tests check that
refining the grid does not change the decisions on the hand-made cases.

Only models without reaction mass, or states whose lunge is used, are handled (an available
lunge or one in progress raises :class:`~capturability.errors.InvalidParameterError`).
"""

from __future__ import annotations

import math
import time as _time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._stones import as_stones, halfplanes
from .errors import InvalidParameterError, SolverError
from .models import GaitModel
from .state import State
from .verify import _check_model, _check_n, _cvxpy

__all__ = ["SIDES", "TIME_GRID", "StoneProgramTimeLimit", "StoneSolution", "N_STONES_MAX", "is_capturable_on_stones",
           "solve_on_stones"]

#: Sides of the regular polygons that replace circles.
SIDES = 32
#: Delays (units of 1/omega0) beyond dt_step of the stances after the first step.
TIME_GRID: tuple[float, ...] = (0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
#: Largest number of steps accepted (the program grows with n x (stones + time options); 12 for the checks of
#: the ∞ level of the stone regions, plans longer than their n_max).
N_STONES_MAX = 12
#: Default time limit of one program (s).
TIME_LIMIT = 20.0


class StoneProgramTimeLimit(SolverError):
    """The mixed-integer program hit its time limit before deciding (``time_limit`` seconds)."""


@dataclass(frozen=True)
class StoneSolution:
    """A capture plan on stones found by the program (SI units, world frame).

    Attributes
    ----------
    n : int
        Number of steps.
    margin : float
        Margin t (m): every step at most l_max - t long, every foothold at least t inside its stone.
    footholds : ndarray (n, 2)
        Ankles of steps 1..n (m).
    stones : tuple of int
        Index of the stone under each step.
    step_times : ndarray (n,)
        Time of each step after ``state.time`` (s).
    cops : ndarray (n, 2)
        Constant CoP of stances 0..n-1 (m); the CoP of the last stance is the final ICP.
    icps : ndarray (n + 1, 2)
        ICP now and at every step (m).
    """

    n: int
    margin: float
    footholds: np.ndarray
    stones: tuple[int, ...]
    step_times: np.ndarray
    cops: np.ndarray
    icps: np.ndarray


def _directions(sides: int) -> np.ndarray:
    ang = 2.0 * math.pi * (np.arange(sides) + 0.5) / sides
    return np.stack([np.cos(ang), np.sin(ang)], axis=1)


def _plain_model(model: GaitModel, state: State) -> GaitModel:
    if model.has_reaction_mass:
        if state.lunge.status != "used":
            raise InvalidParameterError("state", "stone-constrained capture handles the lunge only once it is used "
                                                 f"(got lunge status {state.lunge.status!r})")
        return model.without_reaction_mass()  # type: ignore[attr-defined, no-any-return]
    return model


def _start(model: GaitModel, state: State, stones: Any, time_limit: Any, who: str
           ) -> tuple[list[np.ndarray], GaitModel, np.ndarray, np.ndarray, np.ndarray | None, float]:
    """The stone programs' common start: validate ``time_limit`` (s), the stones and the single state,
    then (Sec. 5.3 units) the stones, the model without an available lunge, the stance ankle (m),
    the ICP about it (z0), the stance foot polygon about it at the state's yaw (z0; ``None`` for a
    point foot) and the time until a step is allowed (1/omega0). ``who`` names the caller in errors."""
    if not (isinstance(time_limit, (int, float)) and time_limit > 0 and math.isfinite(time_limit)):
        raise InvalidParameterError("time_limit", f"time_limit must be a positive number of seconds (got {time_limit!r})")
    polys = as_stones(stones)
    model.check_state(state)
    if state.shape != ():
        raise InvalidParameterError("state", f"{who} needs a single state (index the batch)")
    base = _plain_model(model, state)
    return (polys, base, *_state0(base, state))


def _state0(base: GaitModel, state: State) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, float]:
    """Stance ankle (m), ICP about it (z0), foot polygon about it (z0; ``None``: point foot), time to a step (1/omega0)."""
    z0, w = base.z0, base.omega0
    ankle = np.asarray(state.ankle, dtype=float)
    xi0 = (np.asarray(state.com) + np.asarray(state.com_velocity) / w - ankle) / z0
    foot = base.foot_or_none
    foot0 = None if foot is None else foot.placed(np.zeros(2), float(state.foot_yaw)) / z0
    return ankle, xi0, foot0, max(0.0, base.dt_step - float(state.time_since_step)) * w


def solve_on_stones(model: GaitModel, state: State, stones: Any, n: int, *, first_step: Any = None,
                    approximation: str = "inner", time_grid: tuple[float, ...] = TIME_GRID, sides: int = SIDES,
                    time_limit: float = TIME_LIMIT, maximize_margin: bool = True) -> StoneSolution | None:
    """The plan with exactly n steps (n >= 1) on the stones with the largest margin, or ``None``.

    Parameters
    ----------
    model : GaitModel
    state : State
        A single state.
    stones : sequence of shapely Polygon or (m, 2) arrays
        Convex stones (m, world frame).
    n : int
        Number of steps, 1 <= n <= :data:`N_STONES_MAX`.
    first_step : array_like (2,), optional
        Fix the first foothold (m).
    approximation : {"inner", "outer"}
        Inscribed or circumscribed polygons for the circles (module docstring).
    time_grid : tuple of float
        Delays beyond dt_step (units of 1/omega0, >= 0) of the stances after the first step.
    sides : int
        Sides of the circle polygons, >= 8.
    time_limit : float
        Seconds; :class:`StoneProgramTimeLimit` when hit.
    maximize_margin : bool
        Maximise the margin t (else any feasible plan, t = 0: a faster yes/no).
    """
    cp = _cvxpy()
    model = _check_model(model)
    n = _check_n(n, minimum=1)
    if n > N_STONES_MAX:
        raise InvalidParameterError("n", f"n must be <= N_STONES_MAX = {N_STONES_MAX} for the stone program (got {n})")
    if approximation not in ("inner", "outer"):
        raise InvalidParameterError("approximation", f"approximation must be 'inner' or 'outer' (got {approximation!r})")
    if not (isinstance(sides, int) and sides >= 8):
        raise InvalidParameterError("sides", f"sides must be an integer >= 8 (got {sides!r})")
    grid = np.asarray(time_grid, dtype=float)
    if grid.ndim != 1 or len(grid) == 0 or not np.all(np.isfinite(grid)) or np.any(grid < 0):
        raise InvalidParameterError("time_grid", "time_grid must be a non-empty sequence of finite delays >= 0")
    polys, base, ankle, xi0, foot0, t_rem = _start(model, state, stones, time_limit, "the stone program")
    z0, w = base.z0, base.omega0
    r, lmax = base.r_max / z0, base.l_max / z0
    big_r = n * lmax + r + 1e-9
    if np.max(np.abs(xi0)) > big_r:
        return None  # xi0 is a convex combination of points in the box: not capturable
    rel_stones = [(p - ankle) / z0 for p in polys]
    reach = [k for k, p in enumerate(rel_stones) if _dist_to_origin(p) <= n * lmax + 1e-12]
    if not reach:
        return None
    rho = math.cos(math.pi / sides) if approximation == "inner" else 1.0
    dirs = _directions(sides)
    dt = base.dt_step * w
    b_opts = np.exp(-(dt + grid))

    s = cp.Variable((n, 2))
    x = cp.Variable((n + 1, 2))
    t = cp.Variable()
    y = cp.Variable((n, len(reach)), boolean=True)
    a0 = cp.Variable()
    u = cp.Variable(2)
    cons: list[Any] = [x[0] == xi0, t >= 0, t <= lmax, cp.abs(x) <= big_r, cp.abs(s) <= big_r,
                       a0 >= math.exp(t_rem), a0 <= _a0_max(xi0, foot0, big_r, t_rem), cp.sum(y, axis=1) == 1]
    # stance 0 (exact in the first step time)
    cons.append(x[1] == a0 * xi0 - u)
    if foot0 is None:
        cons.append(u == 0)
    else:
        a_f, b_f = halfplanes(foot0)
        cons.append(a_f @ u <= (a0 - 1.0) * b_f)
    # later stances (time grid, big-M = 2R)
    c = cp.Variable((max(n - 1, 1), 2))
    if n > 1:
        z = cp.Variable((n - 1, len(b_opts)), boolean=True)
        cons.append(cp.sum(z, axis=1) == 1)
        big_m = 2.0 * big_r + 1.0
        col_g = np.ones((len(b_opts), 1))
        if r <= 0.0:
            cons.append(c[: n - 1] == s[: n - 1])
        else:
            cons.append(dirs @ (c[: n - 1] - s[: n - 1]).T <= rho * r)
        for i in range(1, n):
            res = (col_g @ x[i:i + 1] - b_opts[:, None] @ x[i + 1:i + 2]
                   - (1.0 - b_opts)[:, None] @ c[i - 1:i])  # (G, 2), eq. (22) backward per option
            slack = cp.reshape(big_m * (1 - z[i - 1]), (len(b_opts), 1), order="C") @ np.ones((1, 2))
            cons += [res <= slack, -res <= slack]
    # end
    if r <= 0.0:
        cons.append(x[n] == s[n - 1])
    else:
        cons.append(dirs @ (x[n] - s[n - 1]) <= rho * r)
    # steps
    prev = cp.vstack([np.zeros((1, 2)), s[:-1]]) if n > 1 else np.zeros((1, 2))
    cons.append(dirs @ (s - prev).T <= rho * lmax - t)
    if first_step is not None:
        p = (np.asarray(first_step, dtype=float) - ankle) / z0
        if p.shape != (2,) or not np.all(np.isfinite(p)):
            raise InvalidParameterError("first_step", f"first_step must be a finite point (x, y) in m (got {first_step!r})")
        cons.append(s[0] == p)
    # stones: all half-planes stacked, row q belongs to stone owner[q]
    rows_a, rows_b, rows_m, owner = [], [], [], []
    for col, k in enumerate(reach):
        a_k, b_k = halfplanes(rel_stones[k])
        rows_a.append(a_k)
        rows_b.append(b_k)
        rows_m.append(np.abs(a_k).sum(axis=1) * big_r + np.abs(b_k) + lmax + 1.0)
        owner += [col] * len(b_k)
    a_all, b_all, m_all = np.concatenate(rows_a), np.concatenate(rows_b), np.concatenate(rows_m)
    sel = np.zeros((len(owner), len(reach)))
    sel[np.arange(len(owner)), owner] = m_all
    cons.append(a_all @ s.T <= b_all[:, None] @ np.ones((1, n)) - t + sel @ (1 - y.T))
    prob = cp.Problem(cp.Maximize(t) if maximize_margin else cp.Minimize(0), cons + ([] if maximize_margin else [t == 0]))
    start = _time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # cvxpy's "may be inaccurate" at the time limit
        try:
            prob.solve(solver=cp.HIGHS, verbose=False, output_flag=False, time_limit=float(time_limit),
                       mip_feasibility_tolerance=1e-9, primal_feasibility_tolerance=1e-9,
                       dual_feasibility_tolerance=1e-9)
        except cp.error.SolverError as exc:
            if _time.perf_counter() - start >= 0.95 * time_limit:
                raise StoneProgramTimeLimit(f"the stone program (n = {n}) hit its time limit of {time_limit:g} s") from exc
            raise SolverError(f"the stone program (n = {n}) failed: {exc}") from exc
    status = prob.status
    if status in ("infeasible", "infeasible_inaccurate"):
        return None
    if status not in ("optimal", "optimal_inaccurate") or t.value is None:
        if _time.perf_counter() - start >= 0.95 * time_limit or status == "user_limit":
            raise StoneProgramTimeLimit(f"the stone program (n = {n}) hit its time limit of {time_limit:g} s "
                                        f"(status {status})")
        raise SolverError(f"the stone program (n = {n}) ended with status {status!r}")
    sv = np.asarray(s.value)
    yv = np.asarray(y.value)
    picked = tuple(int(reach[int(np.argmax(yv[i]))]) for i in range(n))
    a0v = float(a0.value)
    times = [math.log(a0v)]
    cops = []
    cops.append(np.asarray(u.value) / (a0v - 1.0) if a0v > 1.0 + 1e-12 else np.zeros(2))
    if n > 1:
        zv = np.asarray(z.value)
        for i in range(1, n):
            j = int(np.argmax(zv[i - 1]))
            times.append(times[-1] + dt + float(grid[j]))
            cops.append(np.asarray(c.value)[i - 1])
    return StoneSolution(n=n, margin=float(t.value) * z0, footholds=sv * z0 + ankle, stones=picked,
                         step_times=np.asarray(times) / w, cops=np.asarray(cops) * z0 + ankle,
                         icps=np.asarray(x.value) * z0 + ankle)


def _a0_max(xi0: np.ndarray, foot0: np.ndarray | None, big_r: float, t_rem: float) -> float:
    r"""Upper bound on :math:`a_0 = e^{T_1}`: the ICP at step 1 is in the box of half-width R and
    :math:`\|\boldsymbol\xi_1 - \mathbf c_0\| = a_0\|\boldsymbol\xi_0 - \mathbf c_0\| \ge a_0\,\mathrm{dist}(\boldsymbol\xi_0, F)`,
    so :math:`a_0 \le 2\sqrt2 R / \mathrm{dist}` (a lower bound on the distance: the largest half-plane violation)."""
    if foot0 is None:
        dist = float(np.linalg.norm(xi0))
    else:
        a_f, b_f = halfplanes(foot0)
        dist = float(np.max(a_f @ xi0 - b_f))
    lo = math.exp(t_rem)
    if dist <= 0.0:
        return lo * math.exp(40.0)
    return max(lo, 2.0 * math.sqrt(2.0) * big_r / dist) * (1.0 + 1e-9)


def _dist_to_origin(poly: np.ndarray) -> float:
    """Distance (same unit) from the origin to a CCW convex polygon (0 inside)."""
    a_k, b_k = halfplanes(poly)
    if np.all(b_k >= 0):
        return 0.0
    e0, e1 = poly, np.roll(poly, -1, axis=0)
    d = e1 - e0
    tt = np.clip(np.einsum("ij,ij->i", -e0, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
    return float(np.min(np.linalg.norm(e0 + tt[:, None] * d, axis=1)))


def zero_step_margin(model: GaitModel, state: State) -> float:
    """Signed distance (m) of the ICP inside the current foot (>= 0 iff 0-step capturable; point foot: -distance)."""
    base = _plain_model(_check_model(model), state)
    _ankle, xi0, foot0, _t_rem = _state0(base, state)
    return _zero_margin(xi0, foot0) * base.z0


def _zero_margin(xi0: np.ndarray, foot0: np.ndarray | None) -> float:
    """Signed distance (z0) of the ICP inside the foot polygon (a point foot: -distance to the ankle)."""
    if foot0 is None:
        return -float(np.linalg.norm(xi0))
    a_f, b_f = halfplanes(foot0)
    return float(np.min(b_f - a_f @ xi0))


def is_capturable_on_stones(model: GaitModel, state: State, stones: Any, n: int, *, first_step: Any = None,
                            approximation: str = "inner", time_grid: tuple[float, ...] = TIME_GRID,
                            time_limit: float = TIME_LIMIT, tol: float = 1e-9) -> bool:
    """Whether the state is capturable in <= n steps with every step on a stone (the program above).

    With ``first_step`` the first foothold is fixed (then n >= 1 and 0 steps do not count).
    ``tol`` (units of z0) is the 0-step tolerance.
    """
    n = _check_n(n, minimum=0)
    if first_step is None and zero_step_margin(model, state) >= -tol * model.z0:
        return True
    for k in range(1, n + 1):
        if solve_on_stones(model, state, stones, k, first_step=first_step, approximation=approximation,
                           time_grid=time_grid, time_limit=time_limit, maximize_margin=False) is not None:
            return True
    return False

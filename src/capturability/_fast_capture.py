r"""Compiled (numba) batch kernels for :meth:`GaitModel.steps_to_capture` and ``is_capturable``.

The numpy path in :mod:`capturability.models` is the reference; this module answers the
same question with one pass over the states and no temporary arrays. It uses the
criterion of the models module docstring,

.. math:: N = \min\{N : \mathrm{dist}(\mathbf r_{ankle}, C) \le l_{max} + d_{N-1}^{(26a)}\},

with two exact simplifications (no approximation is involved):

* Every threshold exceeds :math:`r_{max}`, and along a line of sight the distance to the
  ankle grows once it exceeds :math:`r_{max}`, so :math:`\mathrm{dist}(\mathbf r_{ankle}, C)`
  and :math:`\mathrm{dist}(\mathbf r_{ankle}, B)` decide every threshold alike; for
  :math:`\mathrm{dist}(\mathbf r_{ankle}, B) > r_{max}` they are equal. The kernel therefore
  needs only :math:`\mathrm{dist}(\mathbf r_{ankle}, B) = \max(0, \mathrm{dist}(\mathbf r_{ankle}, A) - \delta)`,
  region A of Fig. 8 (:math:`A = (1+k)\tilde{\boldsymbol\xi} - kF`, eq. 22 with Theorem 2) and the
  lunge reach :math:`\delta = (1+k)\|\Delta\mathbf r_{CMP*}\|_{max}` (eq. 46).
* In the foot frame (ankle at the origin, yaw removed) with :math:`\mathbf u` the effective
  ICP, :math:`\mathrm{dist}(\mathbf 0, A) = k\,\mathrm{dist}(\tfrac{1+k}{k}\mathbf u, F_{foot})`:
  one rotation of one point per state instead of rotating the foot's vertices.

The kernels work in chunks of :data:`CHUNK` states and in passes without a branch per state where
they can (a mispredicted branch on every other state cost more than the arithmetic): the ICP
offsets (and the yaws' cos/sin, :func:`_cos_sin`) as SIMD code, k once per run of equal
``time_since_step``, the decision by selects, and N (a logarithm) only for the states that need it;
``is_capturable(state, inf)`` stops at the decision.

N is then computed with the reference's own formula (the closed form of (26a) inverted by
a logarithm, with its rounding guards), with the table of :math:`d_m` made by the
reference's own :meth:`GaitModel._d_no_lunge`, so that integer results agree with the
numpy path; the tests check that on random states and on the edge classes (already
captured, on the foot's edge, exactly at a limit :math:`d_N`).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numba import njit

from .dynamics import lunge_remaining_effect

if TYPE_CHECKING:  # pragma: no cover
    from .models import GaitModel
    from .state import State

INFINITE_STEPS = np.iinfo(np.int64).max
NOT_CAPTURABLE = -1
#: least and largest length of the d_m table kept per model (beyond it d_m is computed in the kernel)
TABLE = 64
TABLE_MAX = 4096

# parameter vector layout
P_OMEGA, P_DT, P_LMAX, P_RMAX, P_Q, P_E, P_LOGE, P_TOL, P_RADIUS, P_RHOX, P_RHOY, P_DINF, P_RIN = range(13)
N_PARAMS = 13


def _jit(fn: Any = None, **kw: Any) -> Any:
    """``njit(cache=True, nogil=True)``, or without the cache when no cache folder is writable."""
    if fn is None:
        return lambda f: _jit(f, **kw)
    try:
        return njit(cache=True, nogil=True, **kw)(fn)
    except RuntimeError:  # pragma: no cover - "cannot cache function ...: no locator available"
        return njit(nogil=True, **kw)(fn)


@_jit(fastmath=True)
def _dist2_many(px: np.ndarray, py: np.ndarray, m: int, vx: np.ndarray, vy: np.ndarray, ex: np.ndarray, ey: np.ndarray,
                inv_ee: np.ndarray, d2: np.ndarray, cmin: np.ndarray) -> None:
    """For points i < m: squared distance ``d2[i]`` to the boundary of a convex CCW polygon and
    ``cmin[i]``, the least edge cross product (>= 0 iff inside). Edges outside, points inside:
    the inner loops run over many points with no branch, so that they compile to SIMD code."""
    for i in range(m):
        d2[i] = 1e300
        cmin[i] = 1e300
    for j in range(vx.shape[0]):
        ax = vx[j]
        ay = vy[j]
        bx = ex[j]
        by = ey[j]
        ie = inv_ee[j]
        for i in range(m):
            rx = px[i] - ax
            ry = py[i] - ay
            t = min(max((rx * bx + ry * by) * ie, 0.0), 1.0)
            dx = rx - t * bx
            dy = ry - t * by
            d2[i] = min(d2[i], dx * dx + dy * dy)
            cmin[i] = min(cmin[i], bx * ry - by * rx)


@_jit
def _n_from_dist(dist: float, p: np.ndarray, table: np.ndarray) -> int:
    """The reference's N (models.GaitModel._steps_flat) for a state that is not 0-step capturable.

    ``dist`` is dist(ankle, region A) minus the lunge reach (may be negative; NaN: not capturable).
    """
    l_max = p[P_LMAX]
    r_max = p[P_RMAX]
    q = p[P_Q]
    tol = p[P_TOL]
    gap = dist - l_max - p[P_DINF]
    if not gap <= tol:  # also NaN or inf (a state so far or so fast that its distance overflows): not capturable
        return NOT_CAPTURABLE
    dist = max(dist, 0.0)
    if gap >= -tol:
        return INFINITE_STEPS
    excess = dist - l_max - r_max
    if excess <= tol:
        m = 0.0
    else:
        frac = 1.0 - max(excess, 0.0) / q
        m = math.ceil(math.log(max(frac, 1e-300)) / p[P_LOGE] - 1e-9)
        m = min(max(m, 0.0), 2.0**62)
    for _ in range(2):
        d_m = table[int(m)] if m < table.shape[0] else r_max + q * -math.expm1(m * p[P_LOGE])
        if d_m < dist - l_max - tol and excess < q - tol:
            m += 1.0
    return int(m) + 1


CHUNK = 256
#: code of a state whose N is still to be computed (inside the kernels)
PENDING = -2


@_jit
def _strides(com: np.ndarray, vel: np.ndarray, ankle: np.ndarray, tss: np.ndarray) -> tuple[int, int, int, int]:
    """Row strides of the fields (0: a length-1 field broadcast over the batch)."""
    return (1 if com.shape[0] > 1 else 0, 1 if vel.shape[0] > 1 else 0, 1 if ankle.shape[0] > 1 else 0,
            1 if tss.shape[0] > 1 else 0)


@_jit
def _icp_offset(com: np.ndarray, vel: np.ndarray, ankle: np.ndarray, ic: int, iv: int, ia: int, omega0: float,
                rhox: float, rhoy: float) -> tuple[float, float]:
    """Effective ICP minus the ankle (world frame) of one state: com + vel / omega0 - rho - ankle."""
    return ((com[ic, 0] - ankle[ia, 0]) + vel[iv, 0] / omega0 - rhox,
            (com[ic, 1] - ankle[ia, 1]) + vel[iv, 1] / omega0 - rhoy)


@_jit
def _gap_code(gap: float, tol: float) -> int:
    """The decision of :func:`_n_from_dist` by ``gap`` = dist - l_max - d_inf (m), by selects (no branch):
    NOT_CAPTURABLE above ``tol`` (also NaN or inf: an overflow), INFINITE_STEPS within it, else PENDING."""
    code = PENDING
    code = INFINITE_STEPS if gap >= -tol else code
    return NOT_CAPTURABLE if not gap <= tol else code


# -- cos and sin of many yaws in a loop that compiles to SIMD code ---------------------------------
def _split_half_pi() -> tuple[float, float, float]:
    """pi/2 as P1 + P2 + P3 with P1, P2 of 33 significant bits (so that n * P1, n * P2 are exact for
    |n| < 2^20) and P3 the rounded rest (Cody & Waite's argument reduction)."""
    from decimal import Decimal, getcontext

    getcontext().prec = 60
    half_pi = Decimal("1.57079632679489661923132169163975144209858469968755291048747")
    parts = []
    rest = half_pi
    for _ in range(2):
        mant, exp = math.frexp(float(rest))
        part = math.ldexp(math.floor(math.ldexp(mant, 33)), exp - 33)  # the leading 33 bits of rest
        parts.append(part)
        rest -= Decimal(part)
    return parts[0], parts[1], float(rest)


_P1, _P2, _P3 = _split_half_pi()
#: largest |yaw| (rad) reduced by :func:`_cos_sin` (beyond, math.cos / math.sin)
YAW_REDUCED_MAX = 1e5


@_jit
def _cos_sin(a: float) -> tuple[float, float]:
    """cos(a), sin(a) for |a| <= :data:`YAW_REDUCED_MAX`, without a branch or a library call.

    a = n pi/2 + r with |r| <= pi/4 (Cody-Waite reduction, exact for this range up to the rounding of
    r); Taylor series of degree 17 (sin) and 18 (cos) on [-pi/4, pi/4], whose truncation errors
    (pi/4)^19/19! and (pi/4)^20/20! are below 1e-18; then the quadrant n mod 4. Agrees with the C
    library to about an ulp (the tests check 2.3e-16). Written here because numba compiles calls of
    math.cos / math.sin to SIMD code only with Intel's SVML, which the PyPI llvmlite lacks; a loop
    of the library calls costs about 30 ns per yaw, this one about 7 ns (measured on this machine).
    """
    n = math.floor(a * 0.6366197723675814 + 0.5)  # 2/pi
    r = ((a - n * _P1) - n * _P2) - n * _P3
    r2 = r * r
    # 1/k! as literals: the loop vectorizer sees constants
    ps = 7.647163731819816e-13 - r2 * 2.8114572543455206e-15
    ps = 1.6059043836821613e-10 - r2 * ps
    ps = 2.505210838544172e-08 - r2 * ps
    ps = 2.7557319223985893e-06 - r2 * ps
    ps = 0.0001984126984126984 - r2 * ps
    ps = 0.008333333333333333 - r2 * ps
    ps = 0.16666666666666666 - r2 * ps
    sn = r - r * r2 * ps
    pc = 4.779477332387385e-14 - r2 * 1.5619206968586225e-16
    pc = 1.1470745597729725e-11 - r2 * pc
    pc = 2.08767569878681e-09 - r2 * pc
    pc = 2.755731922398589e-07 - r2 * pc
    pc = 2.48015873015873e-05 - r2 * pc
    pc = 0.001388888888888889 - r2 * pc
    pc = 0.041666666666666664 - r2 * pc
    cs = 1.0 - (0.5 * r2 - r2 * r2 * pc)
    q = int(n) & 3  # cos, sin of a: (cs, sn), (-sn, cs), (-cs, -sn), (sn, -cs) for q = 0, 1, 2, 3
    swap = (q & 1) == 1
    sign_c = 1.0 - 2.0 * float(((q + 1) >> 1) & 1)
    sign_s = 1.0 - 2.0 * float(q >> 1)
    c = sign_c * (sn if swap else cs)
    s = sign_s * (cs if swap else sn)
    return c, s


@_jit
def _steps_foot(com: np.ndarray, vel: np.ndarray, ankle: np.ndarray, yaw: np.ndarray, tss: np.ndarray,
                vx: np.ndarray, vy: np.ndarray, ex: np.ndarray, ey: np.ndarray, inv_ee: np.ndarray,
                p: np.ndarray, table: np.ndarray, exact: bool, out: np.ndarray) -> None:
    """steps_to_capture of B states with a convex foot; fields of length 1 broadcast; ``exact`` as
    in :func:`_steps_point`.

    States are handled in chunks, in passes as in :func:`_steps_point`: the effective ICP in the
    foot frame (cos and sin of the yaws by :func:`_cos_sin`, SIMD code); k; the sorting (surely
    0-step capturable: inside the inscribed circle; surely not: outside the circle of radius
    r_max + lunge radius; near the foot: the others) into lists by index arithmetic; the foot
    distances of the near states (0-step test) and the distances to region A by
    :func:`_dist2_many`; the decision; N of the pending states.
    """
    B = out.shape[0]
    s_com, s_vel, s_ank, s_tss = _strides(com, vel, ankle, tss)
    omega0, dt, tol, radius, rhox, rhoy = p[P_OMEGA], p[P_DT], p[P_TOL], p[P_RADIUS], p[P_RHOX], p[P_RHOY]
    l_max, d_inf = p[P_LMAX], p[P_DINF]
    s_yaw = 1 if yaw.shape[0] > 1 else 0
    r_out = p[P_RMAX] + radius + tol
    r_out2 = r_out * r_out * (1.0 + 1e-9)
    r_in = p[P_RIN] - 1e-9 * p[P_RMAX]
    r_in2 = r_in * r_in if r_in > 0.0 else -1.0
    cb = np.full(CHUNK, math.cos(yaw[0]))
    sb = np.full(CHUNK, math.sin(yaw[0]))
    t_last = tss[0]
    k = math.expm1(omega0 * max(0.0, dt - t_last))
    ux = np.empty(CHUNK)
    uy = np.empty(CHUNK)
    uu = np.empty(CHUNK)
    kk = np.empty(CHUNK)
    dd = np.empty(CHUNK)  # |xi - ankle| for k = 0
    near = np.empty(CHUNK, dtype=np.int64)
    far = np.empty(CHUNK, dtype=np.int64)
    pending = np.empty(CHUNK, dtype=np.int64)
    px = np.empty(CHUNK)
    py = np.empty(CHUNK)
    d2 = np.empty(CHUNK)
    cmin = np.empty(CHUNK)
    dist_far = np.empty(CHUNK)
    for c0 in range(0, B, CHUNK):
        m = min(B, c0 + CHUNK) - c0
        if s_yaw:
            big = 0
            for j in range(m):
                a = yaw[c0 + j]
                cb[j], sb[j] = _cos_sin(a)
                big += int(abs(a) > YAW_REDUCED_MAX)
            if big:
                for j in range(m):
                    a = yaw[c0 + j]
                    if abs(a) > YAW_REDUCED_MAX:
                        cb[j] = math.cos(a)
                        sb[j] = math.sin(a)
        for j in range(m):
            i = c0 + j
            dx, dy = _icp_offset(com, vel, ankle, i * s_com, i * s_vel, i * s_ank, omega0, rhox, rhoy)
            c = cb[j]
            s = sb[j]
            x = c * dx + s * dy
            y = c * dy - s * dx
            ux[j] = x
            uy[j] = y
            uu[j] = x * x + y * y
            dd[j] = math.sqrt(dx * dx + dy * dy)
        for j in range(m):
            t = tss[(c0 + j) * s_tss]
            if t != t_last:  # one expm1 per distinct time_since_step in a row (once just after a step)
                t_last = t
                k = math.expm1(omega0 * max(0.0, dt - t)) if t < dt else 0.0
            kk[j] = k
        n_near = 0
        n_far = 0
        for j in range(m):
            u2 = uu[j]
            out[c0 + j] = 0  # inside the foot: 0-step capturable (Corollary 2); the others are overwritten
            near[n_near] = j
            n_near += int(r_in2 < u2 <= r_out2)
            far[n_far] = j
            n_far += int(not u2 <= r_out2)  # NaN (an overflow) too: not capturable below
        # 0-step test of the states near the foot: the effective-ICP disk meets the foot
        if n_near > 0:
            for t in range(n_near):
                px[t] = ux[near[t]]
                py[t] = uy[near[t]]
            _dist2_many(px, py, n_near, vx, vy, ex, ey, inv_ee, d2, cmin)
            for t in range(n_near):
                far[n_far] = near[t]
                n_far += int(not (cmin[t] >= 0.0 or math.sqrt(d2[t]) <= radius + tol))
        # distance from the ankle to region A, in the foot frame: k dist((1+k)/k u, F)
        for t in range(n_far):
            j = far[t]
            f = (1.0 + kk[j]) / kk[j] if kk[j] > 0.0 else 1.0
            px[t] = f * ux[j]
            py[t] = f * uy[j]
        _dist2_many(px, py, n_far, vx, vy, ex, ey, inv_ee, d2, cmin)
        n_pending = 0
        for t in range(n_far):
            j = far[t]
            kj = kk[j]
            d_a = kj * math.sqrt(d2[t]) if kj > 0.0 else dd[j]
            dist = d_a - radius * (1.0 + kj)  # clipped at 0 in _n_from_dist, after the NaN test
            dist_far[t] = dist
            code = _gap_code(dist - l_max - d_inf, tol)
            out[c0 + j] = code
            pending[n_pending] = t
            n_pending += int(code == PENDING)
        if exact:
            for t_ in range(n_pending):
                t = pending[t_]
                out[c0 + far[t]] = _n_from_dist(dist_far[t], p, table)
        else:
            for t_ in range(n_pending):
                out[c0 + far[pending[t_]]] = 1


@_jit
def _steps_point(com: np.ndarray, vel: np.ndarray, ankle: np.ndarray, tss: np.ndarray,
                 p: np.ndarray, table: np.ndarray, exact: bool, out: np.ndarray) -> None:
    """steps_to_capture of B states with a point foot; fields of length 1 broadcast.

    ``exact=False`` (``is_capturable(state, inf)``) stops at the decision: a state capturable in
    some finite N gets 1 instead of its N (no logarithm).

    In chunks of :data:`CHUNK` states, with no branch in the per-state passes but the last:
    |effective ICP - ankle| (a loop that compiles to SIMD code); k of each state (one expm1 per
    distinct time_since_step in a row: once for states just after a step); the decision
    (0-step capturable, not capturable, only with infinitely many steps, or pending) and the
    list of the pending states; their N by the reference's formula (:func:`_n_from_dist`).
    Branching per state on the outcome costed a mispredicted branch (the pipeline's work) on
    every other state, more than the arithmetic.
    """
    B = out.shape[0]
    s_com, s_vel, s_ank, s_tss = _strides(com, vel, ankle, tss)
    omega0, dt, tol, radius, rhox, rhoy = p[P_OMEGA], p[P_DT], p[P_TOL], p[P_RADIUS], p[P_RHOX], p[P_RHOY]
    l_max, d_inf = p[P_LMAX], p[P_DINF]
    dd = np.empty(CHUNK)
    kk = np.empty(CHUNK)
    pending = np.empty(CHUNK, dtype=np.int64)
    t_last = tss[0]
    k_last = math.expm1(omega0 * max(0.0, dt - t_last))
    for c0 in range(0, B, CHUNK):
        m = min(B, c0 + CHUNK) - c0
        for j in range(m):
            i = c0 + j
            dx, dy = _icp_offset(com, vel, ankle, i * s_com, i * s_vel, i * s_ank, omega0, rhox, rhoy)
            dd[j] = math.sqrt(dx * dx + dy * dy)
        for j in range(m):
            t = tss[(c0 + j) * s_tss]
            if t != t_last:
                t_last = t
                k_last = math.expm1(omega0 * max(0.0, dt - t)) if t < dt else 0.0
            kk[j] = k_last
        n_pending = 0
        for j in range(m):
            d = dd[j]
            k = kk[j]
            code = _gap_code((1.0 + k) * d - radius * (1.0 + k) - l_max - d_inf, tol)
            code = 0 if d <= radius + tol else code
            out[c0 + j] = code
            pending[n_pending] = j
            n_pending += int(code == PENDING)
        if exact:
            for t_ in range(n_pending):
                j = pending[t_]
                k = kk[j]
                out[c0 + j] = _n_from_dist((1.0 + k) * dd[j] - radius * (1.0 + k), p, table)
        else:
            for t_ in range(n_pending):
                out[c0 + pending[t_]] = 1


# -- model-only quantities, computed once per model ------------------------------------------
class _ModelData:
    __slots__ = ("foot", "params", "table", "radius_available", "region", "foot_local", "far_bound")

    def __init__(self, model: GaitModel) -> None:
        e = model.step_ratio
        # the reference's own constants where the model has them (q of the step series, log e = -omega0 dt_step)
        q = float(getattr(model, "_q", model.l_max * e / (1.0 - e)))
        log_e = -float(model._x) if hasattr(model, "_x") else math.log(e)
        p = np.zeros(N_PARAMS)
        p[P_OMEGA] = model.omega0
        p[P_DT] = model.dt_step
        p[P_LMAX] = model.l_max
        p[P_RMAX] = model.r_max
        p[P_Q] = q
        p[P_E] = e
        p[P_LOGE] = log_e
        p[P_TOL] = 1e-12 * model.z0
        p[P_DINF] = model.r_max + q
        self.params = p
        # d_m by the reference's own formula, up to where e^m < 1e-17 (d_m = d_inf to round-off) or TABLE_MAX
        size = int(min(max(TABLE, math.ceil(40.0 / -log_e) + 2), TABLE_MAX))
        self.table = np.ascontiguousarray(model._d_no_lunge(np.arange(size, dtype=float)), dtype=np.float64)
        self.radius_available = model.lunge_offset_max if model.has_reaction_mass else 0.0
        self.region: dict[tuple[float, ...], tuple[np.ndarray, np.ndarray]] = {}  # offsets, parameters of _fast
        foot = model.foot_or_none
        self.foot_local = np.zeros((1, 2)) if foot is None else np.ascontiguousarray(foot.vertices, dtype=np.float64)
        self.far_bound = float(model._far_bound())
        if foot is None:
            self.foot = None
        else:
            v = np.asarray(foot.vertices, dtype=np.float64)
            e_ = np.roll(v, -1, axis=0) - v
            ee = np.einsum("ij,ij->i", e_, e_)
            # inscribed radius about the ankle: inside for sure below it (the quick 0-step test)
            cr = e_[:, 0] * (-v[:, 1]) - e_[:, 1] * (-v[:, 0])
            p[P_RIN] = float(np.min(cr / np.sqrt(ee)))
            self.foot = tuple(np.ascontiguousarray(a) for a in (v[:, 0], v[:, 1], e_[:, 0], e_[:, 1],
                                                                 np.where(ee > 0, 1.0 / np.where(ee > 0, ee, 1.0), 0.0)))


def model_data(model: GaitModel) -> _ModelData:
    """The model-only constants of the kernels (cached on the frozen model instance)."""
    d = model.__dict__.get("_fast_capture_data")
    if d is None:
        d = _ModelData(model)
        object.__setattr__(model, "_fast_capture_data", d)
    return d  # type: ignore[no-any-return]


def region_params(model: GaitModel, n_values: tuple[float, ...]) -> tuple[_ModelData, np.ndarray, np.ndarray]:
    """The model data, the offsets d_{N-1} (L,) and the parameter vector of the raw kernels of
    :mod:`capturability._fast` for the levels ``n_values`` (cached on the model)."""
    data = model_data(model)
    got = data.region.get(n_values)
    if got is None:
        from . import _fast
        from .models import BOUNDARY_TOL
        from .regions import _offsets

        d, window = _offsets(model, n_values)
        q = np.zeros(_fast.N_QPARAMS)
        q[_fast.Q_OMEGA] = model.omega0
        q[_fast.Q_DT] = model.dt_step
        q[_fast.Q_LMAX] = model.l_max
        q[_fast.Q_Z0] = model.z0
        q[_fast.Q_WINDOW] = window
        q[_fast.Q_TOLB] = BOUNDARY_TOL * model.z0
        q[_fast.Q_FAR] = data.far_bound
        got = data.region[n_values] = (np.ascontiguousarray(d, dtype=np.float64), q)
    return data, got[0], got[1]


def region_margins(model: GaitModel, state: State, n_values: tuple[float, ...]) -> tuple[np.ndarray, bool]:
    """Margins (B, L) of ``state`` by the raw-field kernels of :mod:`capturability._fast`, and whether
    any state is far (never capturable: zero margins, as its stand-in's in the reference).

    Validation once here (:meth:`GaitModel.check_state`); a single state goes to
    :func:`capturability._fast.single` as plain floats.
    """
    from . import _fast

    model.check_state(state)
    data, offsets, q = region_params(model, n_values)
    shape = state.shape
    radius, rhox, rhoy = _lunge_args(model, state, data)
    if not shape:
        cx, cy = state.com.tolist()
        vx, vy = state.com_velocity.tolist()
        ax, ay = state.ankle.tolist()
        out, far = _fast.single(cx, cy, vx, vy, ax, ay, float(state.foot_yaw), float(state.time_since_step),
                                data.foot_local, radius, rhox, rhoy, q, offsets)
        return out[None, :], bool(far)
    n = math.prod(shape)
    out = np.empty((n, len(offsets)))
    far = _fast.batch(_field(state.com, shape, 1), _field(state.com_velocity, shape, 1), _field(state.ankle, shape, 1),
                      _field(np.asarray(state.foot_yaw), shape, 0), _field(np.asarray(state.time_since_step), shape, 0),
                      data.foot_local, radius, rhox, rhoy, q, offsets, out)
    return out, bool(far)


def _lunge_args(model: GaitModel, state: State, data: Any) -> tuple[float, float, float]:
    """The lunge inputs of the region kernels: the lunge disk radius (m) and the shift rho (m, x and y)
    of a lunge in progress; radius 0 without a lunge."""
    lunge = state.lunge
    if lunge.status == "in_progress":
        radius, rho = lunge_shift(model, state)
        return float(radius), float(rho[0]), float(rho[1])
    return (data.radius_available if lunge.status == "available" else 0.0), 0.0, 0.0


def region_points(model: GaitModel, state: State, n_values: tuple[float, ...], chord_tol: float) -> tuple[int, Any, Any, Any]:
    """Boundary points of the N-step regions of one state by :func:`capturability._fast.single_points`
    (relative to the ankle): status (0 points, 1 every region is the step disk, 2 every region is
    empty), the points, their count per level and the levels' offsets rho (m)."""
    from . import _fast

    data, offsets, q = region_params(model, n_values)
    radius, rhox, rhoy = _lunge_args(model, state, data)
    cx, cy = state.com.tolist()
    vx, vy = state.com_velocity.tolist()
    ax, ay = state.ankle.tolist()
    status, pts, counts, rhos = _fast.single_points(cx, cy, vx, vy, ax, ay, float(state.foot_yaw), float(state.time_since_step),
                                              data.foot_local, radius, rhox, rhoy, q, offsets, float(chord_tol))
    return int(status), pts, counts, rhos


def _field(arr: np.ndarray, shape: tuple[int, ...], core: int) -> np.ndarray:
    """``arr`` as a contiguous (B, ...) or (1, ...) float64 array (length 1 = broadcast)."""
    own = arr.shape[: arr.ndim - core]
    tail = arr.shape[arr.ndim - core:]
    if own != shape and math.prod(own) != 1:
        arr = np.broadcast_to(arr, shape + tail)
    elif not arr.flags.writeable and arr.flags.c_contiguous and arr.dtype == np.float64:
        return arr.reshape((-1,) + tail)  # a State's own fields: a read-only view as it is
    return _ro(np.ascontiguousarray(arr, dtype=np.float64).reshape((-1,) + tail))


def _ro(arr: np.ndarray) -> np.ndarray:
    """A read-only view (one compiled specialisation for read-only and writable inputs alike)."""
    view = arr.view()
    view.flags.writeable = False
    return view


def lunge_shift(model: GaitModel, state: State) -> tuple[float, np.ndarray]:
    """Lunge radius (m) and the remaining-effect shift rho (m) of ``state``'s lunge, as in the reference."""
    rho = np.zeros(2)
    radius = 0.0
    if model.has_reaction_mass:
        lunge = state.lunge
        if lunge.status == "available":
            radius = model_data(model).radius_available
        elif lunge.status == "in_progress":
            torque, duration = model._lunge_profile(lunge)
            assert lunge.direction is not None and lunge.start_time is not None
            off = torque / (model.mass_value * model.g) * np.array([math.cos(lunge.direction), math.sin(lunge.direction)])
            rho = np.asarray(lunge_remaining_effect(state.time - lunge.start_time, duration, off, model.omega0), dtype=float)
    return radius, rho


def steps_flat(model: GaitModel, state: State, exact: bool = True) -> np.ndarray:
    """Flattened int64 steps_to_capture of ``state``, validated by the caller (``model.check_state``,
    as :meth:`GaitModel._steps_flat` does: once, at the API edge).

    ``exact=False``: 1 in place of every finite N >= 1 (enough for ``is_capturable(state, inf)``).
    """
    radius, rho = lunge_shift(model, state)
    shape = state.shape
    return _run(model, _field(state.com, shape, 1), _field(state.com_velocity, shape, 1), _field(state.ankle, shape, 1),
                _field(np.asarray(state.foot_yaw), shape, 0), _field(np.asarray(state.time_since_step), shape, 0),
                radius, rho, math.prod(shape), exact)


def arrays_steps(model: GaitModel, com: np.ndarray, vel: np.ndarray, ankle: np.ndarray, yaw: np.ndarray,
                 tss: np.ndarray, radius: float, rho: np.ndarray, exact: bool = True) -> np.ndarray:
    """steps_to_capture for flat, already validated arrays ((B, 2) or (1, 2), (B,) or (1,))."""
    def c(a: np.ndarray) -> np.ndarray:
        return _ro(np.ascontiguousarray(a, dtype=np.float64))

    n = max(len(com), len(vel), len(ankle), len(yaw), len(tss))
    return _run(model, c(com), c(vel), c(ankle), c(yaw), c(tss), radius, rho, n, exact)


def _run(model: GaitModel, com: np.ndarray, vel: np.ndarray, ankle: np.ndarray, yaw: np.ndarray, tss: np.ndarray,
         radius: float, rho: np.ndarray, n: int, exact: bool) -> np.ndarray:
    """The kernel of ``model`` on contiguous read-only float64 fields; a new (n,) int64 result."""
    data = model_data(model)
    p = data.params.copy()
    p[P_RADIUS] = radius
    p[P_RHOX] = rho[0]
    p[P_RHOY] = rho[1]
    out = np.empty(n, dtype=np.int64)
    if data.foot is None:
        _steps_point(com, vel, ankle, tss, p, data.table, exact, out)
    else:
        _steps_foot(com, vel, ankle, yaw, tss, *data.foot, p, data.table, exact, out)
    return out


#: the entry points, compiled by :func:`warm` (their cache entries are probed by :mod:`capturability._compiled`)
KERNELS = (_steps_point, _steps_foot)


def warm() -> None:
    """Compile (or load from numba's cache) every kernel with the argument types the library uses."""
    from .foot import Foot
    from .models import LIPMFiniteFoot, LIPMPointFoot

    for model in (LIPMPointFoot(1.0, 1.0, 1.0), LIPMFiniteFoot(1.0, 1.0, 1.0, foot=Foot.rectangle(0.2, 0.05, 0.1))):
        z = np.zeros((1, 2))
        arrays_steps(model, z, z + 1.0, z, np.zeros(1), np.zeros(1), 0.0, np.zeros(2))


def warm_margins() -> None:
    """Compile (or load from numba's cache) the region-margin kernels, called as ``capture_regions`` calls them
    (a single state and a batch), and the kernel of the regions' display polygons."""
    from . import regions
    from .foot import Foot
    from .models import LIPMFiniteFoot
    from .state import State

    model = LIPMFiniteFoot(1.0, 1.0, 1.0, foot=Foot.rectangle(0.2, 0.05, 0.1))
    nv = regions._n_values(1)
    one = State(com=(0.0, 0.0), com_velocity=(1.0, 0.0))
    region_margins(model, one, nv)
    region_margins(model, State(com=[(0.0, 0.0)], com_velocity=(1.0, 0.0)), nv)
    region_points(model, one, nv, 1e-3)  # the display polygons' kernel (_fast.single_points)


def margin_kernels() -> tuple[Any, ...]:
    from . import _fast

    return (_fast.single, _fast.batch)

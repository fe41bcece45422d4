r"""Linear inverted pendulum and instantaneous capture point (ICP) dynamics, Sec. 5.1–7.4.

All functions are vectorized: positions and velocities are ``(..., 2)`` arrays in the
horizontal plane and broadcast against each other; times are ``(...)`` arrays. Physical
(SI) units throughout; the dimensionless forms of the paper follow by setting
``omega0 = 1`` and measuring lengths in units of :math:`z_0` (see :mod:`capturability.units`).

The central identity (eq. 12, 21, 35) is

.. math:: \dot{\mathbf r}_{ic} = \omega_0 (\mathbf r_{ic} - \mathbf r_{CMP}),

so that for a constant CMP (CoP, ankle) the ICP moves on a straight line away from it
(Theorem 1) and :math:`\mathbf r_{ic}(t) = (\mathbf r_{ic}(0) - \mathbf r_{CMP}) e^{\omega_0 t}
+ \mathbf r_{CMP}` (eq. 13, 22, 36).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from . import _validate as v
from .errors import InvalidParameterError, OutOfRangeError, ShapeError

__all__ = [
    "com_evolution",
    "equivalent_constant_cop",
    "equivalent_constant_cop_sampled",
    "icp_evolution",
    "instantaneous_capture_point",
    "lunge_duration_max",
    "lunge_effect",
    "lunge_cmp_offset",
    "lunge_remaining_effect",
    "orbital_energy",
]


def _omega(omega0: Any) -> float:
    return v.scalar("omega0", omega0, unit="1/s", positive=True)


def _finite(name: str, out: np.ndarray, what: str) -> np.ndarray:
    """``out`` if finite everywhere, else an :class:`OutOfRangeError` naming ``name``."""
    if not np.all(np.isfinite(out)):
        raise OutOfRangeError(name, f"{name}: {what} overflows the float range (|value| > 1.8e308)")
    return out


def instantaneous_capture_point(com: Any, com_velocity: Any, omega0: Any) -> np.ndarray:
    r"""Instantaneous capture point, eq. (8): :math:`\mathbf r_{ic} = \mathbf P\mathbf r + \dot{\mathbf r}/\omega_0`.

    Parameters
    ----------
    com : array_like, shape (..., 2)
        Horizontal CoM position :math:`\mathbf P\mathbf r` (m).
    com_velocity : array_like, shape (..., 2)
        Horizontal CoM velocity (m/s).
    omega0 : float
        :math:`\omega_0 = \sqrt{g/z_0}` (1/s), eq. (4).

    Returns
    -------
    ndarray, shape (..., 2)
        ICP (m). In dimensionless units (``omega0 = 1``) this is eq. (7).

    Examples
    --------
    >>> from capturability import instantaneous_capture_point
    >>> instantaneous_capture_point([-0.4, 0.4], [0.7, -0.3], 1.0)
    array([0.3, 0.1])
    """
    w = _omega(omega0)
    r = v.array("com", com, last=2, unit="m")
    rd = v.array("com_velocity", com_velocity, last=2, unit="m/s")
    _, b = v.broadcast(com=(r, 1), com_velocity=(rd, 1))
    with np.errstate(over="ignore"):
        out = b["com"] + b["com_velocity"] / w
    return _finite("com_velocity", out, "the ICP com + com_velocity/omega0")


def orbital_energy(com: Any, com_velocity: Any, pivot: Any, omega0: Any) -> np.ndarray:
    r"""Per-axis orbital energy per unit mass, eq. (6), in physical units (m²/s²).

    .. math:: E_{LIP,x} = \tfrac12 \dot x^2 - \tfrac12 \omega_0^2 (x - x_{ankle})^2

    Divide by :math:`(\omega_0 z_0)^2` for the paper's dimensionless :math:`E'_{LIP}`.
    Zero in both axes iff the pivot is at the ICP and the CoM moves toward it (Sec. 5.4).
    """
    w = _omega(omega0)
    r = v.array("com", com, last=2, unit="m")
    rd = v.array("com_velocity", com_velocity, last=2, unit="m/s")
    p = v.array("pivot", pivot, last=2, unit="m")
    _, b = v.broadcast(com=(r, 1), com_velocity=(rd, 1), pivot=(p, 1))
    r, rd, p = b["com"], b["com_velocity"], b["pivot"]
    with np.errstate(over="ignore", invalid="ignore"):
        kinetic = _finite("com_velocity", 0.5 * rd**2, "the kinetic term com_velocity^2/2 of the orbital energy")
        potential = _finite("pivot", 0.5 * (w * (r - p)) ** 2, "the potential term (omega0 (com - pivot))^2/2 of the orbital energy")
    return kinetic - potential


def icp_evolution(r_ic: Any, cmp: Any, dt: Any, omega0: Any) -> np.ndarray:
    r"""ICP after ``dt`` seconds with a constant CMP/CoP/ankle, eq. (13), (22), (36).

    .. math:: \mathbf r_{ic}(\Delta t) = [\mathbf r_{ic}(0) - \mathbf r_{CMP}] e^{\omega_0 \Delta t} + \mathbf r_{CMP}

    ``dt`` may be negative (backward in time). An ICP resting on the CMP stays there
    exactly, however long ``dt``.

    Parameters
    ----------
    r_ic : array_like, shape (..., 2)
        ICP at time 0 (m).
    cmp : array_like, shape (..., 2)
        The constant CMP (CoP plus lunge offset, m).
    dt : array_like, shape (...)
        Elapsed time (s).
    omega0 : float
        1/s.

    Returns
    -------
    ndarray, shape (..., 2)
        ICP after ``dt`` (m).

    Raises
    ------
    OutOfRangeError
        The result overflows the float range (the ICP has diverged beyond 1.8e308 m).

    Examples
    --------
    >>> from capturability.dynamics import icp_evolution
    >>> icp_evolution((0.1, 0.0), (0.0, 0.0), 1.0, 1.0).round(6)
    array([0.271828, 0.      ])
    """
    w = _omega(omega0)
    xi = v.array("r_ic", r_ic, last=2, unit="m")
    c = v.array("cmp", cmp, last=2, unit="m")
    t = v.array("dt", dt, unit="s")
    _, b = v.broadcast(r_ic=(xi, 1), cmp=(c, 1), dt=(t, 0))
    xi, c, t = b["r_ic"], b["cmp"], b["dt"]
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        diff = _finite("r_ic", xi - c, "r_ic - cmp")
        e = np.exp(w * t)[..., None]
        out = np.where(diff == 0.0, c, diff * e + c)  # 0 * inf: an ICP on the CMP stays there
    return _finite("dt", out, "the ICP (r_ic - cmp) e^{omega0 dt} + cmp (omega0 dt too large)")


def com_evolution(com: Any, com_velocity: Any, cmp: Any, dt: Any, omega0: Any) -> tuple[np.ndarray, np.ndarray]:
    r"""Closed-form solution of eq. (4)/(19)/(29a) for a constant CMP.

    .. math::
        \mathbf r(t) - \mathbf r_{CMP} = (\mathbf r_0 - \mathbf r_{CMP})\cosh\omega_0 t
            + \frac{\dot{\mathbf r}_0}{\omega_0}\sinh\omega_0 t

    Parameters
    ----------
    com : array_like, shape (..., 2)
        CoM at time 0 (m).
    com_velocity : array_like, shape (..., 2)
        CoM velocity at time 0 (m/s).
    cmp : array_like, shape (..., 2)
        The constant CMP (m).
    dt : array_like, shape (...)
        Elapsed time (s), may be negative.
    omega0 : float
        1/s.

    Returns
    -------
    com, com_velocity : ndarray, shape (..., 2)
        Position (m) and velocity (m/s) after ``dt`` seconds.

    Raises
    ------
    OutOfRangeError
        The result overflows the float range.
    """
    w = _omega(omega0)
    r = v.array("com", com, last=2, unit="m")
    rd = v.array("com_velocity", com_velocity, last=2, unit="m/s")
    c = v.array("cmp", cmp, last=2, unit="m")
    _, b = v.broadcast(com=(r, 1), com_velocity=(rd, 1), cmp=(c, 1), dt=(v.array("dt", dt, unit="s"), 0))
    r, rd, c = b["com"], b["com_velocity"], b["cmp"]
    t = b["dt"][..., None]
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        x0 = _finite("com", r - c, "com - cmp")
        ch, sh = np.cosh(w * t), np.sinh(w * t)
        v0 = rd / w
        # zero terms stay zero however large cosh and sinh are
        pos = c + np.where(x0 == 0.0, 0.0, x0 * ch) + np.where(v0 == 0.0, 0.0, v0 * sh)
        vel = np.where(x0 == 0.0, 0.0, x0 * w * sh) + np.where(rd == 0.0, 0.0, rd * ch)
    return (_finite("dt", pos, "the CoM after dt (omega0 dt too large)"),
            _finite("dt", vel, "the CoM velocity after dt (omega0 dt too large)"))


def equivalent_constant_cop(cops: Any, durations: Any, omega0: Any) -> np.ndarray:
    r"""Equivalent constant CoP of a piecewise-constant CoP trajectory, eq. (23)–(25).

    The CoP is held at ``cops[i]`` for ``durations[i]`` seconds, in order. The result is the
    constant CoP that moves the ICP between the same end points in the same total time. By
    Theorem 2 it is a weighted average of the CoPs; for two pieces the weights are
    :math:`1-w'` and :math:`w' = (e^{\Delta t_1'}-1)/(e^{\Delta t_0'+\Delta t_1'}-1)` (eq. 25).
    In general piece :math:`i` gets weight
    :math:`e^{-\omega_0 t_i}(1 - e^{-\omega_0 \Delta t_i}) / (1 - e^{-\omega_0 T})` with
    :math:`t_i` its start time and :math:`T` the total time.

    Parameters
    ----------
    cops : array_like, shape (..., k, 2)
        CoP locations (m).
    durations : array_like, shape (..., k)
        Non-negative hold times (s); their sum must be positive.
    omega0 : float
        1/s.
    """
    w = _omega(omega0)
    c = v.array("cops", cops, last=2, unit="m", ndim_min=2)
    d = v.array("durations", durations, unit="s", nonnegative=True, ndim_min=1)
    if c.shape[-2] == 0:
        raise ShapeError("cops", f"cops must hold at least one CoP (got shape {c.shape})")
    if d.shape[-1] != c.shape[-2]:
        raise ShapeError("durations", f"durations must have one entry per CoP in cops (got {d.shape[-1]} durations for "
                                      f"{c.shape[-2]} cops)")
    with np.errstate(over="ignore"):
        total = d.sum(-1)
        start = np.cumsum(d, -1) - d
    if np.any(total <= 0):
        raise InvalidParameterError("durations", "durations must sum to a positive time")
    if not np.all(np.isfinite(total)):
        raise OutOfRangeError("durations", "durations: their sum overflows the float range")
    # weight of piece i: (e^{-w t_start} - e^{-w t_end}) / (1 - e^{-w T})
    #                  = e^{-w t_start} (-expm1(-w d_i)) / (-expm1(-w T)), exact for tiny and huge times
    with np.errstate(over="ignore", under="ignore", invalid="ignore", divide="ignore"):
        num = np.exp(-w * start) * -np.expm1(-w * d)
        den = -np.expm1(-w * total)[..., None]
        # w T below the smallest float: the limit omega0 -> 0, weights d_i / T
        wt = np.where(den > 0, num / np.where(den > 0, den, 1.0), d / total[..., None])
    c, wt = np.broadcast_arrays(c, wt[..., None])
    return _finite("cops", np.einsum("...kj->...j", c * wt), "the equivalent CoP")


def equivalent_constant_cop_sampled(times: Any, cops: Any, omega0: Any) -> np.ndarray:
    r"""Equivalent constant CoP of a sampled CoP trajectory (Theorem 2, continuous form).

    The CoP is interpolated linearly between samples; the weighted average

    .. math:: \mathbf r_{CoP,eq} = \frac{\int_0^T \omega_0 e^{\omega_0 (T-s)} \mathbf r_{CoP}(s)\,ds}{e^{\omega_0 T}-1}

    is integrated exactly for the piecewise-linear interpolant.

    Parameters
    ----------
    times : array_like, shape (k,)
        Strictly increasing sample times (s), k >= 2.
    cops : array_like, shape (..., k, 2)
        CoP samples (m).
    """
    w = _omega(omega0)
    t = v.array("times", times, unit="s", ndim_min=1)
    c = v.array("cops", cops, last=2, unit="m", ndim_min=2)
    if t.ndim != 1 or len(t) < 2 or np.any(np.diff(t) <= 0):
        raise InvalidParameterError("times", "times must be a strictly increasing 1-D array with at least 2 samples")
    if c.shape[-2] != len(t):
        raise ShapeError("cops", f"cops must have one sample per time (got {c.shape[-2]} for {len(t)} times)")
    with np.errstate(over="ignore"):
        span = t[-1] - t
    if not np.all(np.isfinite(span)):
        raise OutOfRangeError("times", "times: the span times[-1] - times[0] overflows the float range")
    ca, cb = c[..., :-1, :], c[..., 1:, :]
    with np.errstate(over="ignore", under="ignore"):
        u = w * span  # remaining dimensionless time at each sample
    u0 = float(u[0])
    if not u0 > 1e-200:
        # omega0 * T (or a piece of it) underflows: the limit omega0 -> 0 is the time average (trapezoids)
        dtp = np.diff(t) / (t[-1] - t[0])
        num = np.einsum("k,...kj->...j", 0.5 * dtp, ca + cb)
        return _finite("cops", num, "the equivalent CoP")
    ua, ub = u[:-1], u[1:]  # ua > ub
    h = ua - ub
    # over a piece, c(s) = c_a + (c_b - c_a) (ua - u)/h; weights of c_a and c_b are the integrals of
    # e^u (u - ub)/h and e^u (ua - u)/h over [ub, ua], scaled by e^{-u0} so that nothing overflows:
    #   wb = e^{ub - u0} (expm1(h) - h)/h,   wa = e^{ub - u0} expm1(h) - wb
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        scale = np.exp(ub - u0)
        em1 = np.expm1(h)
        small = h < 1e-3
        hs = np.where(small, h, 0.0)
        ratio = np.where(small, hs / 2 + hs**2 / 6 + hs**3 / 24 + hs**4 / 120,
                         (em1 - h) / np.where(small, 1.0, h))
        # wb: weight of the later sample c_b of each piece, wa: of the earlier one c_a
        wb = scale * ratio
        wa = scale * em1 - wb
        # h so large that e^{h} overflows: e^{ub-u0} e^{h} = e^{ua-u0} <= 1 computed directly
        big = ~np.isfinite(scale * em1)
        wa = np.where(big, np.exp(ua - u0) * (1.0 - 1.0 / np.where(big, h, 1.0)), wa)
        wb = np.where(big, np.exp(ua - u0) / np.where(big, h, 1.0), wb)
    num = np.einsum("k,...kj->...j", wa, ca) + np.einsum("k,...kj->...j", wb, cb)
    return _finite("cops", num / -math.expm1(-u0), "the equivalent CoP")


# --------------------------------------------------------------------------- lunge
def lunge_duration_max(inertia: Any, theta_max: Any, torque: Any) -> float:
    r"""Longest bang of the bang-bang hip torque profile, eq. (32): :math:`\Delta t_{RM,max} = \sqrt{J\theta_{max}/\tau_{hip}}` (s)."""
    j = v.scalar("inertia", inertia, unit="kg m^2", positive=True)
    th = v.scalar("theta_max", theta_max, unit="rad", positive=True)
    tau = v.scalar("torque", torque, unit="N m", positive=True)
    out = math.sqrt(j * th / tau) if j * th / tau < math.inf else math.inf
    if not 0.0 < out < math.inf:
        raise OutOfRangeError("torque", f"sqrt(inertia*theta_max/torque) leaves the float range (inertia = {j} kg m^2, "
                                        f"theta_max = {th} rad, torque = {tau} N m)")
    return out


def lunge_cmp_offset(torque: Any, mass: Any, g: Any) -> float:
    r"""CMP displacement magnitude during one bang, eq. (30b): :math:`\tau_{hip}/(m g)` (m)."""
    tau = v.scalar("torque", torque, unit="N m", nonnegative=True)
    m = v.scalar("mass", mass, unit="kg", positive=True)
    gg = v.scalar("g", g, unit="m/s^2", positive=True)
    out = tau / (m * gg) if m * gg > 0 else math.inf
    if not out < math.inf:
        raise OutOfRangeError("torque", f"torque/(mass*g) overflows the float range (torque = {tau} N m, mass = {m} kg, g = {gg} m/s^2)")
    return out


def lunge_effect(torque: Any, duration: Any, mass: Any, g: Any, omega0: Any) -> float:
    r"""Magnitude of :math:`\Delta\mathbf r_{CMP*}`, eq. (39b)–(39d), in metres.

    .. math:: \|\Delta\mathbf r_{CMP*}\| = \frac{\tau_{hip}}{m g}\,(1 - e^{-\omega_0\Delta t_{RM}})^2

    A bang-bang lunge started at time 0 moves every later ICP by
    :math:`-\Delta\mathbf r_{CMP*}\,e^{\omega_0 t}` (eq. 38, 46). With ``torque = tau_hip_max``
    and ``duration = lunge_duration_max(...)`` this is the maximum, eq. (40).
    """
    w = _omega(omega0)
    d = v.scalar("duration", duration, unit="s", nonnegative=True)
    return lunge_cmp_offset(torque, mass, g) * math.expm1(-w * d) ** 2


def lunge_remaining_effect(elapsed: Any, duration: Any, offset: Any, omega0: Any) -> np.ndarray:
    r"""Remaining effect :math:`\boldsymbol\rho` of a bang-bang lunge in progress (m).

    A lunge whose first bang displaces the CMP by ``offset`` (vector, m) for ``duration`` s
    and whose second bang displaces it by ``-offset`` for another ``duration`` s changes the
    ICP dynamics to :math:`\dot{\boldsymbol\xi} = \omega_0(\boldsymbol\xi - \mathbf r_{CoP} - \Delta\mathbf r_{CMP}(t))`.
    With

    .. math:: \boldsymbol\rho(t) = \int_t^{t_{end}} \omega_0 e^{\omega_0 (t-s)}\,\Delta\mathbf r_{CMP}(s)\,ds

    the *effective ICP* :math:`\tilde{\boldsymbol\xi} = \boldsymbol\xi - \boldsymbol\rho` obeys
    :math:`\dot{\tilde{\boldsymbol\xi}} = \omega_0(\tilde{\boldsymbol\xi} - \mathbf r_{CoP})`: the lunge
    acts like a fixed shift of the ICP, whatever the CoP and the steps do afterwards.
    At the start (``elapsed = 0``) :math:`\boldsymbol\rho = \Delta\mathbf r_{CMP*}` of eq. (39b);
    after the lunge it is zero.

    Parameters
    ----------
    elapsed : array_like, shape (...)
        Time since the lunge started (s), >= 0.
    duration : float or array_like, shape (...)
        Duration of each bang, :math:`\Delta t_{RM}` (s), >= 0; an array (one lunge per
        element, e.g. a batch of simulations) broadcasts against ``elapsed``.
    offset : array_like, shape (..., 2)
        CMP displacement during the first bang, :math:`\tau_{hip}\hat{\mathbf e}_\tau\times\hat{\mathbf e}_z/(mg)` (m).
    """
    w = _omega(omega0)
    te = np.asarray(v.array("elapsed", elapsed, unit="s", nonnegative=True))
    d: Any
    if np.ndim(duration) == 0:
        d = v.scalar("duration", duration, unit="s", nonnegative=True)
    else:
        d = v.array("duration", duration, unit="s", nonnegative=True)
    off = v.array("offset", offset, last=2, unit="m")

    def seg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        # int_a^b w e^{w (t - s)} ds for the part of [a, b] after t, with t = te
        lo = np.maximum(a, te)
        hi = np.maximum(b, te)
        return np.exp(-w * (lo - te)) - np.exp(-w * (hi - te))

    z = np.zeros_like(te)
    with np.errstate(under="ignore"):
        factor = seg(z, z + d) - seg(z + d, z + 2 * d)
    return factor[..., None] * off

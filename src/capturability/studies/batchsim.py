r"""Many push-recovery simulations at once: :func:`capturability.simulate` with
:class:`~capturability.MinimumStepCapture`, vectorised over a batch of pushes.

The Monte Carlo study (:mod:`.kinds`) simulates one push per row. Its per-push simulation
through :func:`~capturability.simulate` costs tens of milliseconds, almost all of it spent
validating and building the single-state :class:`~capturability.State` objects that the
controller and the fall test (``model.is_capturable``) receive. :func:`simulate_pushes`
runs the *same* event-driven algorithm as :func:`~capturability.simulate` (its module
docstring; eq. 13, 22, 36 between events) on arrays, one array element per push, each push
on its own clock:

* the state starts at rest on a foot placed ``time_since_step`` s ago (ankle at the origin,
  the CoP on the ankle, the lunge available) and the push (impulse / mass) comes at t = 0;
* the controller is :class:`~capturability.MinimumStepCapture` (lunge at once toward the
  effective ICP, CoP at the point of the foot closest to it, a step as soon as allowed toward
  it, toe toward it; Sec. 5.6, 6.5.2, 7.5.2), called every ``control_dt`` s and at the
  events (the push, the earliest step time, the end of the lunge), and once more right
  after a step, as in :func:`~capturability.simulate`;
* the fall test (not capturable in any number of steps) is the model's own exact test
  (``model.is_capturable(states, math.inf)`` on the batch), run at the same instants as in
  :func:`~capturability.simulate` (after the push, every step, the end of the lunge and at
  least every ``fall_check_dt`` s); a lunge in progress enters it as its effective ICP
  :math:`\tilde{\boldsymbol\xi} = \mathbf r_{ic} - \boldsymbol\rho` (the model's own definition);
* the simulation of a push ends when it is captured (``stop_on_capture``), when it falls
  (``after_fall = 0``) or after ``duration`` s.

The outcome of each push is :func:`~capturability.simulate`'s with
``stop_on_capture=True, after_fall=0, dt_sample=duration``: the same number of steps,
captured and fell, and the same capture and fall times up to round-off (numpy's array
``exp`` may differ from :func:`math.exp` in the last bit). ``tests/test_studies_batchsim.py``
checks this push by push against :func:`~capturability.simulate` for the four model variants.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..dynamics import lunge_remaining_effect
from ..errors import InvalidParameterError, InvalidTypeError, ShapeError
from ..foot import rotation
from ..models import GaitModel
from ..simulation import DIVERGENCE_DISTANCE
from ..state import Lunge, State

__all__ = ["simulate_pushes"]

_AVAILABLE, _IN_PROGRESS, _USED = 0, 1, 2


def _closest(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Row-wise :func:`capturability.simulation.closest_point_in_polygon`: points (B, 2), convex CCW polygons (B, n, 2)."""
    if poly.shape[1] == 1:
        return poly[:, 0].copy()
    e = np.roll(poly, -1, axis=1) - poly
    rel = p[:, None, :] - poly
    inside = np.all(e[..., 0] * rel[..., 1] - e[..., 1] * rel[..., 0] >= 0.0, axis=1)
    ee = e[..., 0] * e[..., 0] + e[..., 1] * e[..., 1]
    t = np.clip((rel[..., 0] * e[..., 0] + rel[..., 1] * e[..., 1]) / np.where(ee > 0, ee, 1.0), 0.0, 1.0)
    cand = poly + t[..., None] * e
    d = cand - p[:, None, :]
    k = np.argmin(np.hypot(d[..., 0], d[..., 1]), axis=1)
    q = cand[np.arange(len(p)), k]
    return np.where(inside[:, None], p, q)


class _Batch:
    """The mutable state of every push (arrays), mirroring ``capturability.simulation._Sim``."""

    def __init__(self, model: GaitModel, velocity: np.ndarray, yaw: np.ndarray, tss: np.ndarray, tol: float) -> None:
        b = len(yaw)
        self.m = model
        self.w = model.omega0
        self.tol = tol
        self.t = np.zeros(b)
        self.com = np.zeros((b, 2))
        self.xi = self.com + velocity / self.w
        self.ankle = np.zeros((b, 2))
        self.yaw = yaw.astype(float).copy()
        self.t_last = self.t - tss
        self.cop = self.ankle.copy()
        self.lstat = np.full(b, _AVAILABLE, dtype=np.int8)
        self.lg_start = np.zeros(b)
        self.lg_dir = np.zeros(b)
        self.lg_torque = np.zeros(b)
        self.lg_dur = np.zeros(b)
        self.lg_off = np.zeros((b, 2))
        self.lg_rev = np.zeros(b, dtype=bool)
        self.n_steps = np.zeros(b, dtype=np.int64)
        foot = model.foot_or_none
        self.vertices = None if foot is None else np.asarray(foot.vertices, dtype=float)
        self.toe = 0.0 if foot is None else float(foot.toe_angle)
        self.feet = self.foot_polygons(np.arange(b))

    def foot_polygons(self, idx: np.ndarray) -> np.ndarray:
        """Stance feet (len(idx), n, 2) as ``_foot_polygon`` builds them (vertices @ R(yaw).T + ankle)."""
        if self.vertices is None:
            return self.ankle[idx][:, None, :].copy()
        rot = rotation(self.yaw[idx])  # (k, 2, 2)
        return np.matmul(self.vertices[None, :, :], np.swapaxes(rot, 1, 2)) + self.ankle[idx][:, None, :]

    def time_since_step(self, idx: np.ndarray) -> np.ndarray:
        dt = self.m.dt_step
        t = self.t[idx]
        tss = t - self.t_last[idx]
        allowed = t >= self.t_last[idx] + dt
        return np.where(allowed, np.maximum(tss, dt), np.maximum(0.0, np.minimum(tss, math.nextafter(dt, 0.0))))

    def cmp_offset(self, idx: np.ndarray, t: np.ndarray) -> np.ndarray:
        s = t - self.lg_start[idx]
        d = self.lg_dur[idx]
        off = self.lg_off[idx]
        prog = (self.lstat[idx] == _IN_PROGRESS)[:, None]
        out = np.where((s < d)[:, None], off, np.where((s < 2 * d)[:, None], -off, 0.0))
        return np.where(prog, out, 0.0)

    def effective_icp(self, idx: np.ndarray) -> np.ndarray:
        """The ICP that the controller and the fall test see: ``com + com_velocity / omega0`` of the
        state handed out (``com_velocity = omega0 (xi - com)``), minus the remaining lunge effect."""
        com = self.com[idx]
        vel = self.w * (self.xi[idx] - com)
        r = com + vel / self.w
        prog = self.lstat[idx] == _IN_PROGRESS
        if np.any(prog):
            j = idx[prog]
            r[prog] = r[prog] - lunge_remaining_effect(np.maximum(self.t[j] - self.lg_start[j], 0.0), self.lg_dur[j],
                                                        self.lg_off[j], self.w)
        return r


def simulate_pushes(model: GaitModel, impulse: Any, foot_yaw: Any, time_since_step: Any, duration: float, *,
                    control_dt: float = 0.1, fall_check_dt: float | None = None,
                    capture_tol: float | None = None) -> dict[str, np.ndarray]:
    """Simulate one push per element (module docstring), vectorised over the pushes.

    Element ``j`` is the outcome of ::

        simulate(model, State(com=(0, 0), com_velocity=(0, 0), foot_yaw=foot_yaw[j],
                              time_since_step=time_since_step[j]),
                 MinimumStepCapture(), duration, [Push(0.0, impulse=impulse[j])],
                 control_dt=control_dt, dt_sample=duration, fall_check_dt=fall_check_dt,
                 stop_on_capture=True, after_fall=0.0)

    Parameters
    ----------
    model : GaitModel
        The model (with a mass: the pushes are impulses).
    impulse : array_like, shape (B, 2)
        Horizontal impulses (N s).
    foot_yaw : array_like, shape (B,)
        Yaw of the stance foot (rad).
    time_since_step : array_like, shape (B,)
        Time since the stance foot was placed, at the push (s), >= 0.
    duration : float
        Simulated time after the push (s), > 0.
    control_dt : float
        Controller period (s), > 0.
    fall_check_dt : float, optional
        Longest time between two fall tests (s); default ``max(control_dt, 0.05)``.
    capture_tol : float, optional
        Distance (m) within which the ICP counts as in the foot; default ``1e-9 * z0``.

    Returns
    -------
    dict of ndarray (B,)
        ``steps`` (int), ``captured``, ``fell`` (bool), ``capture_time`` and ``fall_time`` (s,
        NaN when not captured / not fallen).
    """
    if not isinstance(model, GaitModel):
        raise InvalidTypeError("model", f"model must be a gait model (got {type(model).__name__})")
    imp = np.asarray(impulse, dtype=float)
    if imp.ndim != 2 or imp.shape[1] != 2:
        raise ShapeError("impulse", f"impulse must have shape (B, 2) in N s (got {imp.shape})")
    b = len(imp)
    yaw = np.broadcast_to(np.asarray(foot_yaw, dtype=float), (b,)).copy()
    tss0 = np.broadcast_to(np.asarray(time_since_step, dtype=float), (b,)).copy()
    if not (np.all(np.isfinite(imp)) and np.all(np.isfinite(yaw)) and np.all(np.isfinite(tss0)) and np.all(tss0 >= 0)):
        raise InvalidParameterError("impulse", "impulse, foot_yaw and time_since_step must be finite (time_since_step >= 0)")
    for name, val in (("duration", duration), ("control_dt", control_dt)):
        if not (isinstance(val, (int, float)) and math.isfinite(val) and val > 0):
            raise InvalidParameterError(name, f"{name} must be a positive number of seconds (got {val!r})")
    mass = getattr(model, "mass", None)
    if mass is None:
        raise InvalidParameterError("impulse", f"pushes given as impulses need the model's mass; {model.name} has mass=None")
    fcdt = max(control_dt, 0.05) if fall_check_dt is None else float(fall_check_dt)
    tol = 1e-9 * model.z0 if capture_tol is None else float(capture_tol)
    ctrl_tol = 1e-9 * model.z0  # MinimumStepCapture(tol=1e-9) in units of z0

    s = _Batch(model, np.zeros((b, 2)), yaw, tss0, tol)
    w = s.w
    dv = imp / float(mass)
    has_rm = bool(model.has_reaction_mass)
    has_foot = model.foot_or_none is not None
    dt_step = float(model.dt_step)
    l_max = float(model.l_max)
    if has_rm:
        tau_max = float(model.tau_hip_max)  # type: ignore[attr-defined]
        lom = float(model.lunge_offset_max)
        dt_rm_max = float(model.dt_rm_max)
        d_max = math.sqrt(float(model.inertia) * float(model.theta_max) / tau_max)  # type: ignore[attr-defined]
        long_ok = bool(model.allow_long_lunge)  # type: ignore[attr-defined]
        mg = model.mass_value * model.g

    t_end = np.full(b, float(duration))
    eps = 1e-12 * max(1.0, float(duration))  # simulate's eps, from the initial end time
    k_ctrl = np.zeros(b, dtype=np.int64)
    allowed_done = s.t >= s.t_last + dt_step
    captured_at = np.full(b, np.nan)
    fell_at = np.full(b, np.nan)
    last_check = np.full(b, -np.inf)
    active = np.ones(b, dtype=bool)
    first = True

    def check_fall(idx: np.ndarray, force: np.ndarray) -> None:
        if len(idx) == 0:
            return
        t = s.t[idx]
        skip = ~np.isnan(fell_at[idx]) | (~force & (t < last_check[idx] + fcdt - eps))
        idx = idx[~skip]
        if len(idx) == 0:
            return
        last_check[idx] = s.t[idx]
        ok = np.empty(len(idx), dtype=bool)
        lstat = s.lstat[idx]
        for group, status in (((lstat == _AVAILABLE), "available"), ((lstat != _AVAILABLE), "used")):
            if not np.any(group):
                continue
            j = idx[group]
            com = s.com[j]
            vel = w * (s.xi[j] - com)
            prog = s.lstat[j] == _IN_PROGRESS
            if np.any(prog):  # the effective ICP of the lunge in progress, at rest: the model's own reduction
                eff = s.effective_icp(j)
                com = np.where(prog[:, None], eff, com)
                vel = np.where(prog[:, None], 0.0, vel)
            st = State(com=com, com_velocity=vel, ankle=s.ankle[j], foot_yaw=s.yaw[j], time_since_step=s.time_since_step(j),
                       cop=s.cop[j], lunge=Lunge(status if has_rm else "available"))  # type: ignore[arg-type]
            ok[group] = np.asarray(model.is_capturable(st, math.inf), dtype=bool).reshape(-1)
        fallen = idx[~ok]
        fell_at[fallen] = s.t[fallen]
        t_end[fallen] = np.minimum(t_end[fallen], s.t[fallen])

    def controller(idx: np.ndarray) -> np.ndarray:
        """MinimumStepCapture at ``idx``, applied as simulate's ``apply`` does; the mask of pushes that stepped."""
        ankle = s.ankle[idx]
        feet = s.feet[idx]
        xi = s.effective_icp(idx)
        near = _closest(xi, feet)
        diff = xi - near
        gap = np.hypot(diff[:, 0], diff[:, 1])
        lunge = np.zeros(len(idx), dtype=bool)
        if has_rm:
            lunge = (s.lstat[idx] == _AVAILABLE) & (gap > ctrl_tol)
            if np.any(lunge):
                g = np.where(lunge, gap, 1.0)
                effect = np.minimum(gap, lom)
                u = diff / g[:, None]
                ratio = np.sqrt(np.maximum(effect, 0.0) * model.mass_value * model.g / tau_max)
                with np.errstate(divide="ignore", invalid="ignore"):
                    dur = np.where(effect >= lom, dt_rm_max, np.minimum(-np.log1p(-np.minimum(ratio, 1.0)) / w, dt_rm_max))
                direction = np.arctan2(u[:, 1], u[:, 0])
                xi = np.where(lunge[:, None], xi - effect[:, None] * u, xi)
                near = np.where(lunge[:, None], _closest(xi, feet), near)
                diff = xi - near
                gap = np.where(lunge, np.hypot(diff[:, 0], diff[:, 1]), gap)
        allowed = s.time_since_step(idx) >= dt_step
        step = allowed & (gap > ctrl_tol)
        if np.any(step):
            rel = xi - ankle
            dist = np.hypot(rel[:, 0], rel[:, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                pos = np.where((dist <= l_max)[:, None], xi, ankle + rel * (l_max / dist)[:, None])
            # simulate's own step-length clip (never active for these requests, kept for equality)
            prel = pos - ankle
            pd = np.hypot(prel[:, 0], prel[:, 1])
            with np.errstate(divide="ignore", invalid="ignore"):
                pos = np.where((pd > l_max * (1 + 1e-12))[:, None], ankle + prel * (l_max / pd)[:, None], pos)
            heading = np.where(dist > 0, np.arctan2(rel[:, 1], rel[:, 0]), s.yaw[idx])
            new_yaw = heading - s.toe if has_foot else s.yaw[idx]
            j = idx[step]
            s.ankle[j] = pos[step]
            s.yaw[j] = new_yaw[step]
            s.t_last[j] = s.t[j]
            s.feet[j] = s.foot_polygons(j)
            s.cop[j] = s.ankle[j]
            s.n_steps[j] += 1
        if has_foot:
            c = ~step
            if np.any(c):
                j = idx[c]
                s.cop[j] = _closest(near[c], s.feet[j])
        if has_rm and np.any(lunge):
            j = idx[lunge]
            torque = np.full(len(j), tau_max)
            dl = np.minimum(dur[lunge], d_max)
            if not long_ok:
                dl = np.where(2 * dl > dt_step, dt_step / 2, dl)
            s.lg_start[j] = s.t[j]
            s.lg_dir[j] = direction[lunge]
            s.lg_torque[j] = torque
            s.lg_dur[j] = dl
            s.lg_off[j] = (torque / mg)[:, None] * np.stack([np.cos(direction[lunge]), np.sin(direction[lunge])], axis=-1)
            s.lg_rev[j] = False
            s.lstat[j] = _IN_PROGRESS
        return step

    for _ in range(1_000_000):
        idx = np.flatnonzero(active)
        if len(idx) == 0:
            break
        t = s.t[idx]
        event = np.zeros(len(idx), dtype=bool)
        jumped = np.zeros(len(idx), dtype=bool)
        # ---- divergence (the ICP beyond DIVERGENCE_DISTANCE) and the push ------------------------------
        for stage in (0, 1):
            if stage == 1:
                if not first:
                    break
                s.xi[idx] = s.xi[idx] + dv[idx] / w
                jumped[:] = event[:] = True
            d = s.xi[idx] - s.ankle[idx]
            div = np.hypot(d[:, 0], d[:, 1]) > DIVERGENCE_DISTANCE
            if np.any(div):
                check_fall(idx[div], np.ones(int(div.sum()), dtype=bool))
                active[idx[div]] = False
                keep = ~div
                idx, t, event, jumped = idx[keep], t[keep], event[keep], jumped[keep]
        first = False
        if len(idx) == 0:
            continue
        # ---- the lunge's phases -----------------------------------------------------------------------
        if has_rm:
            prog = s.lstat[idx] == _IN_PROGRESS
            if np.any(prog):
                e1 = 1e-12 * np.maximum(1.0, np.abs(t))
                end = prog & (t >= s.lg_start[idx] + 2 * s.lg_dur[idx] - e1)
                rev = prog & ~end & ~s.lg_rev[idx] & (t >= s.lg_start[idx] + s.lg_dur[idx] - e1)
                s.lstat[idx[end]] = _USED
                s.lg_rev[idx[rev]] = True
                event |= end
        # ---- the earliest step time -------------------------------------------------------------------
        now_allowed = ~allowed_done[idx] & (t >= s.t_last[idx] + dt_step)
        allowed_done[idx[now_allowed]] = True
        event |= now_allowed
        # ---- the controller, the fall test --------------------------------------------------------------
        due = t >= k_ctrl[idx] * control_dt - eps
        call = due | event
        if np.any(call):
            ci = idx[call]
            stepped = controller(ci)
            if np.any(stepped):
                allowed_done[ci[stepped]] = False
                controller(ci[stepped])
            while True:
                more = k_ctrl[ci] * control_dt <= s.t[ci] + eps
                if not np.any(more):
                    break
                k_ctrl[ci[more]] += 1
            check_fall(ci, event[call])
        other = ~call & jumped
        if np.any(other):
            check_fall(idx[other], np.ones(int(other.sum()), dtype=bool))
        # ---- snap onto the CoP, captured ----------------------------------------------------------------
        free = s.lstat[idx] != _IN_PROGRESS
        d = s.xi[idx] - s.cop[idx]
        dn = np.hypot(d[:, 0], d[:, 1])
        snap = free & (dn > 0.0) & (dn <= tol)
        s.xi[idx[snap]] = s.cop[idx[snap]]
        q = _closest(s.xi[idx], s.feet[idx])
        d = q - s.xi[idx]
        cap = free & (np.hypot(d[:, 0], d[:, 1]) <= tol)
        ca = captured_at[idx]
        captured_at[idx] = np.where(cap, np.where(np.isnan(ca), t, ca), np.nan)
        stop = cap | (t >= t_end[idx] - eps)
        active[idx[stop]] = False
        idx = idx[~stop]
        if len(idx) == 0:
            continue
        t = s.t[idx]
        # ---- the next event -------------------------------------------------------------------------------
        nxt = np.minimum(t_end[idx], np.where(k_ctrl[idx] * control_dt > t, k_ctrl[idx] * control_dt, np.inf))
        nxt = np.where(nxt > t, nxt, np.inf)
        if has_rm:
            prog = s.lstat[idx] == _IN_PROGRESS
            for sw in (s.lg_start[idx] + s.lg_dur[idx], s.lg_start[idx] + 2 * s.lg_dur[idx]):
                nxt = np.where(prog & (sw > t) & (sw < nxt), sw, nxt)
        ta = s.t_last[idx] + dt_step
        nxt = np.where(~allowed_done[idx] & (ta > t) & (ta < nxt), ta, nxt)
        nxt = np.where(np.isinf(nxt), t_end[idx], nxt)
        target = np.minimum(nxt, t_end[idx])
        _propagate(s, idx, target)
    else:  # pragma: no cover - every push ends within duration / min(control_dt, ...) iterations
        raise RuntimeError("simulate_pushes did not finish")
    return {"steps": s.n_steps, "captured": ~np.isnan(captured_at), "fell": ~np.isnan(fell_at),
            "capture_time": captured_at, "fall_time": fell_at}


def _propagate(s: _Batch, idx: np.ndarray, target: np.ndarray) -> None:
    """``_Sim.safe_step_end`` then ``_Sim.propagate`` for every push in ``idx``."""
    w = s.w
    t = s.t[idx]
    h = target - t
    pos = h > 0
    mid = t + 0.5 * np.where(pos, h, 0.0)
    c = s.cop[idx] + s.cmp_offset(idx, mid)
    y = s.xi[idx] - c
    r = np.hypot(y[:, 0], y[:, 1])
    a = s.ankle[idx] - c
    room = DIVERGENCE_DISTANCE - np.hypot(a[:, 0], a[:, 1])
    h_max = np.full(len(idx), 600.0 / w)
    with np.errstate(divide="ignore", invalid="ignore"):
        lim = np.where(room > r, np.minimum(h_max, np.log(room / np.where(r > 0, r, 1.0)) / w * (1 + 1e-12) + 1e-300), 0.0)
    h_max = np.where(r > 0, lim, h_max)
    short = pos & (h > h_max)
    target = np.where(short, np.maximum(t + h_max, np.nextafter(t, np.inf)), target)
    h = target - t
    pos = h > 0
    mid = t + 0.5 * np.where(pos, h, 0.0)
    c = s.cop[idx] + s.cmp_offset(idx, mid)
    a = w * np.where(pos, h, 0.0)
    em = np.exp(-a)
    x0 = s.com[idx] - c
    y0 = s.xi[idx] - c
    rest = ~np.any(y0 != 0, axis=1)
    e = np.exp(np.minimum(a, 700.0))
    xi_new = np.where(rest[:, None], c, c + y0 * e[:, None])
    com_new = np.where(rest[:, None], c + x0 * em[:, None], c + x0 * em[:, None] + y0 * (0.5 * (e - em))[:, None])
    s.xi[idx] = np.where(pos[:, None], xi_new, s.xi[idx])
    s.com[idx] = np.where(pos[:, None], com_new, s.com[idx])
    s.t[idx] = target

r"""The four gait models on the 3D linear inverted pendulum (Sec. 5–7) and their capture limits.

======================================  =======  ===============  ==========================
model                                   foot     reaction mass    :math:`d_N` (metres)
======================================  =======  ===============  ==========================
:class:`LIPMPointFoot`                  point    no               eq. (16), (17)
:class:`LIPMFiniteFoot`                 convex   no               eq. (26a), (26b)
:class:`LIPMReactionMass`               convex   yes              eq. (41), (44), (45b), (47)
:class:`LIPMReactionMassPointFoot`      point    yes              the GUI's fourth model
======================================  =======  ===============  ==========================

**A trap in eq. (45a).** Read literally, (45a) adds the lunge margin
:math:`\|\Delta\mathbf r_{CMP*}\|_{max}` at every recursion level, so that it compounds to
:math:`\|\Delta\mathbf r_{CMP*}\|_{max}/(1-e^{-\Delta t_s'})` and its limit is *not* (45b).
The lunge can be used once (Sec. 7), so the margin is gained once: the correct recursion
puts the finite-foot limit :math:`d_{N-1}'` of (26a) on the right-hand side,

.. math:: d_N' = (l_{max}' - r_{max}' + d_{N-1}'^{(26a)})e^{-\Delta t_s'} + r_{max}' + \|\Delta\mathbf r_{CMP*}'\|_{max},

which gives (41) for N = 0, (44) for N = 1, converges to (45b) and reproduces the
paper's :math:`d_\infty = 0.664` m (Sec. 8). The numerical check in
:mod:`capturability.verify` decides between the two readings.

**General states.** The paper's limits are for states just after a step with the foot
optimally oriented. :meth:`GaitModel.steps_to_capture` handles every state as follows.
Let :math:`t_r = \max(0, \Delta t_s - t_{since\,step})` be the time until a step is
allowed. A lunge in progress with remaining effect :math:`\boldsymbol\rho` (see
:func:`~capturability.dynamics.lunge_remaining_effect`) is a fixed shift: the *effective
ICP* :math:`\tilde{\boldsymbol\xi} = \mathbf r_{ic} - \boldsymbol\rho` moves exactly like
the ICP of the model without reaction mass, whatever the CoP does and whenever steps
happen. An available lunge is best used at once (a later start only shrinks its effect
by :math:`e^{-\omega_0 t}`), so it lets :math:`\tilde{\boldsymbol\xi}` be anywhere in the
disk of radius :math:`\|\Delta\mathbf r_{CMP*}\|_{max}` about :math:`\mathbf r_{ic}`. This
holds even when the lunge outlasts the earliest step (:math:`2\Delta t_{RM} > \Delta t_s`),
which the paper excludes by assumption but its Appendix B parameters need.

With the stance foot :math:`F` (world frame) the state is 0-step capturable iff some
:math:`\tilde{\boldsymbol\xi}` lies in :math:`F` (Corollary 2, Sec. 7.5.1). Otherwise, by
Theorem 2, the effective ICPs reachable at the earliest step time form
:math:`B = (1+k)\tilde{\boldsymbol\xi} - kF` (:math:`k = e^{\omega_0 t_r}-1`, region A of
Fig. 8, widened by the lunge disk to region B of Fig. 11) and all later ones the convex
wedge :math:`C = B \oplus \mathrm{cone}(B - F)` (region C). After a step to
:math:`\mathbf s` (yaw chosen optimally) the state is :math:`(N-1)`-step capturable iff
:math:`\|\tilde{\boldsymbol\xi} - \mathbf s\| \le d_{N-1}` of the model without reaction mass
(Sec. 7.6.3). Hence the state is N-step capturable (N >= 1) iff

.. math:: \mathrm{dist}(\mathbf r_{ankle}, C) \le l_{max} + d_{N-1}^{(26a)}.

For a state just after a step, ICP at distance D along the toe direction, this reduces
to :math:`D \le d_N` of the paper. Along a line of sight
:math:`\mathbf p + \lambda(\mathbf p - \mathbf c)` the distance to the ankle grows once it exceeds
:math:`r_{max}` (its derivative is :math:`2\langle\mathbf p-\mathbf r_{ankle}, \mathbf p-\mathbf c\rangle \ge
2\|\mathbf p-\mathbf r_{ankle}\|(\|\mathbf p-\mathbf r_{ankle}\| - r_{max})`), and every threshold
exceeds :math:`r_{max}`, so waiting never decides capturability (:math:`\mathrm{dist}(\mathbf r_{ankle}, C)`
and :math:`\mathrm{dist}(\mathbf r_{ankle}, B)` give the same answer); it does enlarge the capture
regions, which use the whole wedge.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _compiled
from . import _geometry as geo
from . import _validate as v
from .dynamics import lunge_remaining_effect
from .errors import InvalidParameterError, InvalidTypeError, LungeConstraintError, OutOfRangeError
from .foot import Foot, rotation
from .state import State

if TYPE_CHECKING:  # pragma: no cover
    from .regions import CaptureRegions

__all__ = [
    "INFINITE_STEPS",
    "N_MAX_LIMIT",
    "NOT_CAPTURABLE",
    "SCALE_MAX",
    "STEP_TIME_DIMLESS_MIN",
    "CaptureLimits",
    "GaitModel",
    "LIPMFiniteFoot",
    "LIPMPointFoot",
    "LIPMReactionMass",
    "LIPMReactionMassPointFoot",
]

#: Value used in integer arrays returned by :meth:`GaitModel.steps_to_capture` for batch
#: entries that are not capturable in any number of steps.
NOT_CAPTURABLE = -1
#: ... and for entries that are only capturable with infinitely many steps (distance = d_inf).
INFINITE_STEPS = np.iinfo(np.int64).max

G_DEFAULT = 9.81
#: Distance (in units of z0) within which an effective ICP inside the foot counts as on its
#: edge when the capture regions of a 0-step capturable state are built (see ``_wedge``).
BOUNDARY_TOL = 1e-9

#: Numerical range of the models (m). A model is refused (:class:`~capturability.errors.OutOfRangeError`)
#: when :math:`e^{\omega_0\Delta t_s}(z_0 + l_{max} + 3 r_{max} + d_\infty + \rho_{max})` (:math:`\rho_{max}` the largest
#: shift of the effective ICP by a lunge), the
#: largest length that the general-state analysis forms, exceeds it: the geometry squares lengths,
#: and 1e100² stays far inside the float range. Physical models are some 100 orders of magnitude below.
SCALE_MAX = 1e100
#: Smallest dimensionless minimum step time :math:`\omega_0\Delta t_s`: below it the number of
#: steps to capture (about :math:`\ln(\cdot)/(\omega_0\Delta t_s)`) could exceed the int64 range of
#: :meth:`GaitModel.steps_to_capture` (for a human, 1e-12 corresponds to 3e-13 s).
STEP_TIME_DIMLESS_MIN = 1e-12
#: Largest ``n_max`` of :meth:`GaitModel.capture_limits` and ``n`` of :meth:`GaitModel.paper_recursion`.
N_MAX_LIMIT = 100_000


@dataclass(frozen=True)
class CaptureLimits:
    """Capture limits :math:`d_0 \\ldots d_{n_{max}}` and :math:`d_\\infty` of one model (m).

    Attributes
    ----------
    model : GaitModel
        The model the limits belong to.
    d_n : tuple of float
        ``d_n[i]`` is :math:`d_i` (m), i = 0 … n_max.
    d_inf : float
        :math:`d_\\infty` (m).
    """

    model: GaitModel
    d_n: tuple[float, ...]
    d_inf: float

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary: model name, ``d_n`` (list, m), ``d_inf`` (m) and ``"unit": "m"``."""
        return {"model": self.model.name, "d_n": list(self.d_n), "d_inf": self.d_inf, "unit": "m"}

    def plot(self, ax: Any = None) -> Any:
        """Bar-and-line plot of :math:`d_N` against N with :math:`d_\\infty` (matplotlib axes)."""
        from .plotting import plot_capture_limits

        return plot_capture_limits(self, ax=ax)


@dataclass(frozen=True)
class GaitModel:
    """Common base of the gait models; use one of the four concrete classes.

    Parameters
    ----------
    z0 : float
        CoM height :math:`z_0` (m), > 0.
    l_max : float
        Maximum step length :math:`l_{max}` between consecutive ankles (m), > 0 (Sec. 5.2).
    dt_step : float
        Minimum step time :math:`\\Delta t_s` (s), > 0 (Sec. 5.2).
    g : float
        Gravitational acceleration (m/s²), > 0.
    """

    z0: float
    l_max: float
    dt_step: float
    g: float = G_DEFAULT

    name = "base"
    has_foot = False
    has_reaction_mass = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "z0", v.scalar("z0", self.z0, unit="m", positive=True))
        object.__setattr__(self, "l_max", v.scalar("l_max", self.l_max, unit="m", positive=True))
        object.__setattr__(self, "dt_step", v.scalar("dt_step", self.dt_step, unit="s", positive=True))
        object.__setattr__(self, "g", v.scalar("g", self.g, unit="m/s^2", positive=True))

    # -- derived parameters -----------------------------------------------------------
    @property
    def omega0(self) -> float:
        """:math:`\\omega_0 = \\sqrt{g/z_0}` (1/s), eq. (4)."""
        return math.sqrt(self.g / self.z0)

    @property
    def r_max(self) -> float:
        """:math:`r_{max}`, largest ankle-to-foot-edge distance (m); 0 for a point foot."""
        return 0.0

    @property
    def dt_rm_max(self) -> float:
        """:math:`\\Delta t_{RM,max}` at :math:`\\tau_{hip,max}` (s), eq. (32); 0 without reaction mass."""
        return 0.0

    @property
    def lunge_offset_max(self) -> float:
        """:math:`\\|\\Delta\\mathbf r_{CMP*}\\|_{max}` (m), eq. (39)–(40); 0 without reaction mass."""
        return 0.0

    @property
    def step_ratio(self) -> float:
        """:math:`e^{-\\omega_0\\Delta t_s}` (dimensionless), the ratio of the geometric series of :math:`d_N` (Sec. 5.6.2)."""
        return math.exp(-self.omega0 * self.dt_step)

    @property
    def _x(self) -> float:
        """Dimensionless minimum step time :math:`\\Delta t_s' = \\omega_0\\Delta t_s`."""
        return self.omega0 * self.dt_step

    @property
    def _q(self) -> float:
        """:math:`l_{max} e^{-x}/(1 - e^{-x})` (m), the sum of the step series; exact for tiny and huge x (expm1)."""
        x = self._x
        return self.l_max * math.exp(-x) / -math.expm1(-x)

    @property
    def foot_or_none(self) -> Foot | None:
        """The stance foot polygon (:class:`Foot`, m) of finite-foot models; ``None`` for a point foot."""
        return None

    def _check_range(self) -> None:
        """Refuse parameters whose derived quantities leave the numerical range (:data:`SCALE_MAX`)."""
        params = {k: getattr(self, k) for k in ("z0", "l_max", "dt_step", "g", "mass", "inertia", "theta_max", "tau_hip_max")
                  if isinstance(getattr(self, k, None), float)}
        culprit = max(params, key=lambda k: abs(math.log10(params[k])))
        desc = ", ".join(f"{k} = {val:.4g}" for k, val in params.items())
        ratio = self.g / self.z0
        if not 0.0 < ratio < math.inf or not 0.0 < self._x < math.inf:
            raise OutOfRangeError(
                culprit, f"{culprit}: omega0 = sqrt(g/z0) and omega0*dt_step must be positive finite numbers ({desc})")
        if self._x < STEP_TIME_DIMLESS_MIN:
            raise OutOfRangeError(
                culprit, f"{culprit}: omega0*dt_step = {self._x:.4g} must be >= STEP_TIME_DIMLESS_MIN = {STEP_TIME_DIMLESS_MIN:g} "
                         f"(dt_step >= {STEP_TIME_DIMLESS_MIN / math.sqrt(ratio):.4g} s here; {desc})")
        lunge = 0.0
        if self.has_reaction_mass:
            if not 0.0 < self.dt_rm_max < math.inf:
                raise OutOfRangeError(culprit, f"{culprit}: dt_rm_max = sqrt(inertia*theta_max/tau_hip_max) must be a positive "
                                               f"finite time ({desc})")
            lunge = self._lunge_bound() if self.mass_value * self.g > 0 else math.inf
        with np.errstate(over="ignore"):
            size = self.z0 + self.l_max + 3.0 * self.r_max + self._q + lunge
            growth = math.exp(self._x) if self._x < 700.0 else math.inf
            value = growth * size
        if not value <= SCALE_MAX:
            raise OutOfRangeError(
                culprit, f"{culprit}: the parameters leave the numerical range of capturability: "
                         f"e^(omega0*dt_step) * (z0 + l_max + 3 r_max + d_∞ + largest lunge shift) = "
                         f"{f'{value:.4g} m' if math.isfinite(value) else 'more than 1e308 m (overflow)'} must be "
                         f"<= SCALE_MAX = {SCALE_MAX:g} m ({desc})")

    # -- capture limits ---------------------------------------------------------------
    def _d_no_lunge(self, n: Any) -> Any:
        """Closed form of recursion (16)/(26a): :math:`d_n = r + l e (1 - e^n)/(1 - e)`."""
        x, q = self._x, self._q
        n = np.asarray(n, dtype=float)
        with np.errstate(over="ignore"):
            out = self.r_max + q * -np.expm1(-x * n)
        return float(out) if out.ndim == 0 else out

    def capture_limit(self, n: Any) -> float:
        """Capture limit :math:`d_n` (m) for n = 0, 1, 2, … or ``math.inf``.

        The largest distance between the ICP and the ankle, just after a step with the foot
        optimally oriented, for which the state is n-step capturable: eq. (16)–(17) for the
        point foot, (26a)–(26b) for the finite foot, (41), (44), (45b) for the reaction mass
        (see the module docstring on (45a)).

        Examples
        --------
        >>> import math
        >>> from capturability import LIPMPointFoot
        >>> m = LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
        >>> [round(m.capture_limit(n), 4) for n in (1, 2, 3, 4)]
        [0.3679, 0.5032, 0.553, 0.5713]
        >>> round(m.capture_limit(math.inf), 4)
        0.582
        """
        if isinstance(n, (bool, np.bool_)) or not isinstance(n, (int, float, np.integer, np.floating)):
            raise InvalidTypeError("n", f"n must be a non-negative integer or math.inf (got {n!r})")
        if isinstance(n, (float, np.floating)):
            if math.isinf(n) and n > 0:
                return self.capture_limit_inf()
            if not float(n).is_integer():
                raise InvalidParameterError("n", f"n must be a non-negative integer or math.inf (got {n})")
        if n < 0:
            raise InvalidParameterError("n", f"n must be >= 0 (got {n})")
        nf = math.inf if n > 10**300 else float(n)  # beyond, e^{-x n} is 0 anyway
        return float(self._d_no_lunge(nf)) + self.lunge_offset_max

    def capture_limit_inf(self) -> float:
        """:math:`d_\\infty` (m), eq. (17b), (26b), (45b), (47)."""
        return self._q + self.r_max + self.lunge_offset_max

    def capture_limits(self, n_max: int = 4) -> CaptureLimits:
        """:math:`d_0 \\ldots d_{n_{max}}` and :math:`d_\\infty` (m) as a :class:`CaptureLimits` result.

        Parameters
        ----------
        n_max : int
            Largest N, 0 <= n_max <= :data:`N_MAX_LIMIT`.

        Raises
        ------
        LimitError
            ``n_max`` above :data:`N_MAX_LIMIT`.
        """
        n = v.integer("n_max", n_max, maximum=N_MAX_LIMIT, what="(N_MAX_LIMIT)")
        d = np.atleast_1d(self._d_no_lunge(np.arange(n + 1))) + self.lunge_offset_max
        return CaptureLimits(self, tuple(float(x) for x in d), self.capture_limit_inf())

    def paper_recursion(self, n: int, *, literal_45a: bool = False) -> float:
        """:math:`d_n` by iterating the paper's recursion (16), (26a) or (45a) from :math:`d_0`.

        ``literal_45a=True`` iterates (45a) exactly as printed, compounding the lunge margin
        at every level (see the module docstring); it is there to expose that trap.
        """
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise InvalidTypeError("n", f"n must be a non-negative integer (got {n!r})")
        n = v.integer("n", n, maximum=N_MAX_LIMIT, what="(N_MAX_LIMIT)")
        e, lm, r, dl = self.step_ratio, self.l_max, self.r_max, self.lunge_offset_max
        d_ff = r
        d = r + dl
        for _ in range(int(n)):
            d_prev = d if literal_45a else d_ff
            d = (lm - r + d_prev) * e + r + dl
            d_ff = (lm - r + d_ff) * e + r
        return d

    # -- state handling ----------------------------------------------------------------
    def _foot_world(self, ankle: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """Stance foot polygons ``(B, n, 2)``; a point foot is a single vertex."""
        foot = self.foot_or_none
        if foot is None:
            return ankle[:, None, :]
        return np.einsum("bij,nj->bni", rotation(yaw), foot.vertices) + ankle[:, None, :]

    def check_state(self, state: State) -> None:
        """Raise a typed error if ``state`` is not a valid state of this model."""
        if not isinstance(state, State):
            raise InvalidTypeError("state", f"state must be a capturability.State (got {type(state).__name__})")
        if state.lunge.status == "in_progress":
            if not self.has_reaction_mass:
                raise InvalidParameterError("lunge", f"a lunge in progress needs a reaction-mass model (got {self.name})")
            self._lunge_profile(state.lunge)
        foot = self.foot_or_none
        if state.cop is not None:
            b = state.broadcast()
            with np.errstate(over="ignore", invalid="ignore"):
                rel = b["cop"] - b["ankle"]
            if foot is None:
                with np.errstate(over="ignore"):
                    ok = np.hypot(rel[..., 0], rel[..., 1]) <= 1e-9 * self.z0
            else:
                if not np.all(np.isfinite(rel)) or float(np.max(np.abs(rel), initial=0.0)) > 2.0 * self.r_max + self.z0:
                    ok = np.zeros(rel.shape[:-1], dtype=bool)  # far outside the foot
                else:
                    local = np.einsum("...ji,...j->...i", rotation(b["foot_yaw"]), rel)
                    ok = np.asarray(foot.contains(local, tol=1e-9))
            if not np.all(ok):
                raise InvalidParameterError("cop", "cop must lie inside the stance foot (Sec. 6.2)"
                                            + (" (a point foot: cop = ankle)" if foot is None else ""))

    def _lunge_profile(self, lunge: Any) -> tuple[float, float]:
        """(torque, duration) of a lunge, validated against the limits (Sec. 7.2)."""
        raise InvalidParameterError("lunge", f"{self.name} has no reaction mass")

    def _effective_icp(self, state: State) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
        """Flattened (B, 2) centre and (B,) radius of the effective-ICP disk, and the fields."""
        self.check_state(state)
        b = {k: np.ascontiguousarray(a).reshape((-1,) + a.shape[len(state.shape):]) for k, a in state.broadcast().items()}
        r_ic = b["com"] + b["com_velocity"] / self.omega0
        radius = np.zeros(len(r_ic))
        if self.has_reaction_mass:
            lunge = state.lunge
            if lunge.status == "available":
                radius = radius + self.lunge_offset_max
            elif lunge.status == "in_progress":
                torque, duration = self._lunge_profile(lunge)
                assert lunge.direction is not None and lunge.start_time is not None
                off = torque / (self.mass_value * self.g) * np.array([math.cos(lunge.direction), math.sin(lunge.direction)])
                rho = lunge_remaining_effect(state.time - lunge.start_time, duration, off, self.omega0)
                r_ic = r_ic - rho
        return r_ic, radius, b

    @property
    def mass_value(self) -> float:
        """Body mass (kg) used to convert impulses (N s) to velocity changes; 1 when no mass is set."""
        return 1.0

    def _wedge(self, state: State, window: float) -> dict[str, np.ndarray]:
        r"""Geometry of the reachable effective-ICP sets for a batch of states.

        Returns flattened arrays: ``xi`` (B, 2) effective ICP centre, ``radius`` (B,),
        ``foot`` (B, n, 2), ``ankle`` (B, 2), ``k`` (B,), ``captured`` (B,) 0-step capturable,
        ``plane`` (B,) region C is the whole plane, ``region_a`` (B, n, 2) region A polygon,
        ``delta`` (B,) its offset (region B = region_a ⊕ disk(delta)), and ``wedge`` (B, m, 2):
        a polygon W with region C = W ⊕ disk(delta) inside the disk of radius ``window``
        about the ankle.

        A 0-step capturable state (:math:`\tilde{\boldsymbol\xi}` within the lunge disk of F)
        has region C :math:`= \bigcup_{t \ge t_r} \{\tilde{\boldsymbol\xi}' + k(t)(\tilde{\boldsymbol\xi}' - F)\}`
        over the possible effective ICPs :math:`\tilde{\boldsymbol\xi}'`; for
        :math:`\tilde{\boldsymbol\xi}' \in F` the sets grow with k (F is convex), so their union
        is :math:`\tilde{\boldsymbol\xi}' + \mathrm{cone}(\tilde{\boldsymbol\xi}' - F)`. Hence: an ICP
        (or lunge disk) reaching into the interior of F gives the whole plane; an ICP on an edge
        the outer half-plane, on a vertex the wedge between the continued edges (Fig. 8's lines
        of sight at zero distance), at a point foot the single point; a lunge disk touching F
        the half-plane beyond the tangent. ICPs within :data:`BOUNDARY_TOL` z0 of the edge count
        as on it (the round-off of controllers that put the ICP there).
        """
        xi, radius, b = self._effective_icp(state)
        ankle = b["ankle"]
        foot = self._foot_world(ankle, b["foot_yaw"])
        t_rem = np.maximum(0.0, self.dt_step - b["time_since_step"])
        k = np.expm1(self.omega0 * t_rem)
        tol = 1e-12 * self.z0
        tol_b = BOUNDARY_TOL * self.z0
        polygon_foot = foot.shape[1] > 1
        d_foot = geo.point_polygon_distance(xi, foot) if polygon_foot else np.linalg.norm(xi - ankle, axis=-1)
        captured = d_foot <= radius + tol
        if polygon_foot:
            q_edge, j_edge, s_edge, l_edge = geo.nearest_boundary_point(xi, foot)
            depth = np.where(d_foot > 0, 0.0, np.linalg.norm(xi - q_edge, axis=-1))  # inside: distance to the edge
        else:
            q_edge = ankle
            depth = np.zeros(len(xi))
        plane = captured & ((d_foot < radius - tol_b) | (depth > tol_b))
        boundary = captured & ~plane
        half_plane = boundary & (radius > 0) & (d_foot > 0.5 * radius)  # the lunge disk touches F
        on_edge = boundary & ~half_plane  # the effective ICP on F's boundary (snapped to it)
        centre = np.where(on_edge[:, None], q_edge, xi)
        region_a = (1.0 + k)[:, None, None] * centre[:, None, :] - k[:, None, None] * foot
        delta = radius * (1.0 + k)
        reach = np.linalg.norm(region_a - ankle[:, None, :], axis=-1).max(axis=-1) + delta
        length = window + 2.0 * reach + self.z0
        # the cone of lines of sight is only defined where not 0-step capturable; use a harmless centre elsewhere
        safe_xi = np.where(captured[:, None], foot.mean(axis=1) + 10.0 * (radius[:, None] + self.z0), xi)
        fan = geo.cone_fan(safe_xi, foot, radius, length)
        if np.any(boundary):
            if fan.shape[1] == 2:  # point foot, no lunge disk: the cone of a point is the point
                fan[boundary] = 0.0
            else:
                if polygon_foot:
                    a0, phi = geo.boundary_cone(foot, j_edge, s_edge, l_edge, tol_b)
                else:
                    a0, phi = np.zeros(len(xi)), np.zeros(len(xi))
                # tangent lunge disk: the half-plane beyond the tangent at the touching point
                nearest = geo.nearest_point_in_polygon(xi, foot) if polygon_foot else ankle
                nrm = xi - nearest
                a0 = np.where(half_plane, np.arctan2(nrm[:, 1], nrm[:, 0]) - 0.5 * math.pi, a0)
                phi = np.where(half_plane, math.pi, phi)
                fan[boundary] = geo.fan_from_angles(a0, phi, length)[boundary]
        wedge = geo.minkowski_sum(region_a, fan)
        return {"xi": xi, "radius": radius, "foot": foot, "ankle": ankle, "k": k, "captured": captured,
                "plane": plane, "region_a": region_a, "delta": delta, "wedge": wedge, "t_rem": t_rem}

    def _distance_to_wedge(self, state: State) -> tuple[np.ndarray, np.ndarray]:
        w = self._wedge(state, window=0.0)
        d = geo.point_polygon_distance(w["ankle"], w["wedge"]) - w["delta"]
        return np.maximum(d, 0.0), w["captured"]

    def steps_to_capture(self, state: State) -> Any:
        """Smallest N for which ``state`` is N-step capturable (Definition 1).

        Returns ``None`` when no number of steps suffices and ``math.inf`` in the limiting
        case that only infinitely many steps do. For an array of states, returns an integer
        array with :data:`NOT_CAPTURABLE` (-1) and :data:`INFINITE_STEPS` for those cases.
        The derivation for general states is in the module docstring.
        """
        n = self._steps_flat(state)
        if state.shape == ():
            val = int(n[0])
            if val == NOT_CAPTURABLE:
                return None
            if val == INFINITE_STEPS:
                return math.inf
            return val
        return n.reshape(state.shape)

    def _lunge_bound(self) -> float:
        """Largest shift (m) of the effective ICP by any lunge of the model, available or in progress.

        A lunge of torque τ and bangs of d shifts the effective ICP by at most
        :math:`\\tau/(mg)\\,(1-e^{-\\omega_0 d})`, increasing in τ and d, so τ = τ_hip,max and
        d = Δt_RM,max bound every lunge (eq. 32).
        """
        if not self.has_reaction_mass:
            return 0.0
        tau = float(self.tau_hip_max)  # type: ignore[attr-defined]
        with np.errstate(over="ignore"):
            return tau / (self.mass_value * self.g) * -math.expm1(-self.omega0 * self.dt_rm_max)

    def _far_bound(self) -> float:
        """A distance (m) from the ankle beyond which no ICP is capturable in any number of steps.

        Capturable needs, at some step time, an effective ICP within :math:`l_{max} + d_\\infty^{(26b)}`
        of the ankle; with the equivalent constant CoP c in the foot (Theorem 2) the effective ICP
        only moves away from c, so :math:`\\|\\tilde\\xi_0 - \\mathbf r_{ankle}\\| \\le l_{max} + d_\\infty^{(26b)} + 2 r_{max}`,
        and a lunge (available or in progress) shifts it by at most :math:`\\tau_{hip,max}/(mg)`.
        """
        lunge = self._lunge_bound()
        return (self.l_max + 3.0 * self.r_max + self._q + lunge) * (1.0 + 1e-6) + 1e-9 * self.z0

    def _far_screen(self, state: State) -> tuple[dict[str, np.ndarray], np.ndarray, float, np.ndarray]:
        """Flattened broadcast fields, the scaled ICP offset from the ankle, its scale and the mask of
        states whose ICP is farther from the ankle than :meth:`_far_bound` (not capturable in any
        number of steps, however large their values: computed without overflow)."""
        b = {k: np.ascontiguousarray(a).reshape((-1,) + a.shape[len(state.shape):]) for k, a in state.broadcast().items()}
        s = 0.0625  # scaled so that com - ankle cannot overflow; only the velocity term can, and then it is far
        with np.errstate(over="ignore", invalid="ignore"):
            rel = (b["com"] * s - b["ankle"] * s) + b["com_velocity"] * (s / self.omega0)
            dist = np.hypot(rel[:, 0], rel[:, 1])
        far = ~(dist <= self._far_bound() * s)
        return b, rel, s, far

    def _tame_far_states(self, state: State) -> State:
        """``state`` with every entry that :meth:`_far_screen` finds far replaced by a finite stand-in
        that is not capturable either (CoM at rest at twice the far bound from the ankle), so that
        region constructions see no overflow; the other entries are unchanged."""
        self.check_state(state)
        b, _, _, far = self._far_screen(state)
        if not np.any(far):
            return state
        com, vel = b["com"].copy(), b["com_velocity"].copy()
        com[far] = b["ankle"][far] + np.array([2.0 * self._far_bound(), 0.0])
        vel[far] = 0.0
        return state.replace(com=com.reshape(state.shape + (2,)), com_velocity=vel.reshape(state.shape + (2,)))

    def _steps_flat(self, state: State, exact: bool = True) -> np.ndarray:
        """Flattened int64 array of :meth:`steps_to_capture` results (-1 / INFINITE_STEPS coded).

        ``exact=False`` allows 1 in place of any finite N >= 1 (the compiled path then skips N's
        logarithm; enough for ``is_capturable(state, inf)``).

        States whose ICP is farther from the ankle than :meth:`_far_bound` are not capturable
        (however large: a 1e300 m/s push simply falls); the others are decided by the exact
        analysis, on a copy translated to the ankle when their coordinates are huge, so that
        nothing overflows.
        """
        self.check_state(state)
        fast = _compiled.get("_fast_capture", math.prod(state.shape))
        if fast is not None:
            # the compiled kernel forms com - ankle first (translation-safe) and takes an overflow (inf, NaN)
            # as not capturable, as the screen below would: no screen needed (it cost 3x the kernel)
            return fast.steps_flat(self, state, exact)  # type: ignore[no-any-return]
        b, rel, s, far = self._far_screen(state)
        with np.errstate(over="ignore", invalid="ignore"):
            vel = np.abs(b["com_velocity"] / self.omega0)
        if len(far) == 0:
            return self._steps_core(state)
        tame = (not np.any(far) and float(np.max(np.abs(b["com"]))) <= SCALE_MAX and float(np.max(np.abs(b["ankle"]))) <= SCALE_MAX
                and float(np.max(vel)) <= SCALE_MAX)
        if tame:
            return self._steps_core(state)
        out = np.full(len(far), NOT_CAPTURABLE, dtype=np.int64)
        near = ~far
        if np.any(near):
            sub = State(com=rel[near] / s, com_velocity=np.zeros((int(near.sum()), 2)), ankle=np.zeros((int(near.sum()), 2)),
                        foot_yaw=b["foot_yaw"][near], time_since_step=b["time_since_step"][near],
                        cop=None if state.cop is None else b["cop"][near] - b["ankle"][near], lunge=state.lunge, time=state.time)
            out[near] = self._steps_core(sub)
        return out

    def _steps_core(self, state: State) -> np.ndarray:
        """:meth:`_steps_flat` by the exact analysis (module docstring), for states of moderate size."""
        fast = _compiled.get("_fast_capture", math.prod(getattr(state, "shape", ())))
        if fast is not None:  # compiled kernel, same results (capturability._fast_capture); below: the reference
            return fast.steps_flat(self, state)  # type: ignore[no-any-return]
        dist, captured = self._distance_to_wedge(state)
        x, q = self._x, self._q
        tol = 1e-12 * self.z0
        excess = dist - self.l_max - self.r_max  # needs d_{N-1}^{ff} - r >= excess
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            frac = 1.0 - np.maximum(excess, 0.0) / q
            n_minus_1 = np.where(excess <= tol, 0.0, np.ceil(np.log(np.clip(frac, 1e-300, None)) / -x - 1e-9))
        n_minus_1 = np.clip(np.nan_to_num(n_minus_1, nan=0.0), 0.0, 2.0**62)
        # guard the rounding: make sure d_{N-1} >= excess + r, and d_{N-2} is not
        for _ in range(2):
            short = (self._d_no_lunge(n_minus_1) < dist - self.l_max - tol) & (excess < q - tol)
            n_minus_1 = np.where(short, n_minus_1 + 1, n_minus_1)
        d_inf_ff = self.r_max + q
        gap = dist - self.l_max - d_inf_ff
        gap = np.where(np.isnan(gap), math.inf, gap)
        n = (n_minus_1 + 1).astype(np.int64)
        n = np.where(gap > tol, NOT_CAPTURABLE, n)
        n = np.where((gap >= -tol) & (gap <= tol), INFINITE_STEPS, n)
        return np.where(captured, 0, n)

    def is_capturable(self, state: State, n: Any = math.inf) -> Any:
        """Whether ``state`` is n-step capturable, n = 0, 1, … or ``math.inf`` (Definition 1)."""
        if isinstance(n, bool) or not isinstance(n, (int, float, np.integer, np.floating)):
            raise InvalidTypeError("n", f"n must be a non-negative integer or math.inf (got {n!r})")
        if not n >= 0 or (not math.isinf(n) and not float(n).is_integer()):
            raise InvalidParameterError("n", f"n must be a non-negative integer or math.inf (got {n!r})")
        # decided from steps_to_capture, so that the two always agree (also within round-off of a threshold)
        steps = self._steps_flat(state, exact=not math.isinf(n))
        if math.isinf(n):
            res = steps != NOT_CAPTURABLE
        else:
            res = (steps >= 0) & (steps <= min(int(n), INFINITE_STEPS - 1))
        if state.shape == ():
            return bool(res[0])
        return res.reshape(state.shape)

    def icp(self, state: State) -> np.ndarray:
        """Instantaneous capture point of ``state`` (m), eq. (8), shape ``state.shape + (2,)``."""
        if not isinstance(state, State):
            raise InvalidTypeError("state", f"state must be a capturability.State (got {type(state).__name__})")
        from .dynamics import instantaneous_capture_point

        return instantaneous_capture_point(state.com, state.com_velocity, self.omega0)

    def capture_regions(self, state: State, n_max: int = 4, *, footholds: Any = None,
                        chord_tol: float | None = None, constrain: str = "next") -> CaptureRegions:
        """N-step capture regions of ``state``, see :func:`capturability.regions.capture_regions`."""
        return _capture_regions()(self, state, n_max=n_max, footholds=footholds, chord_tol=chord_tol,
                                  constrain=constrain)

    # -- conversions -----------------------------------------------------------------------
    def dimensionless(self) -> GaitModel:
        """The same model in the paper's dimensionless units (Sec. 5.3, 6.3, 7.3): z0 = g = m = 1."""
        return replace(self, z0=1.0, l_max=self.l_max / self.z0, dt_step=self.dt_step * self.omega0, g=1.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters: the model name and every parameter in SI units (m, s, m/s², kg, kg m², rad, N m)."""
        d: dict[str, Any] = {"model": self.name, "z0": self.z0, "l_max": self.l_max, "dt_step": self.dt_step, "g": self.g}
        return d


@functools.cache
def _capture_regions() -> Any:
    """:func:`capturability.regions.capture_regions`, imported on first use (the region layer sits above the
    models) and kept: an import statement in the method cost ~2 us of a ~20 us single-state call."""
    from .regions import capture_regions

    return capture_regions


def _foot_param(foot: Any) -> Foot:
    if isinstance(foot, Foot):
        return foot
    if foot is None:
        raise InvalidParameterError("foot", "foot is required for a finite-foot model (a Foot or (n, 2) vertices in m)")
    try:
        return Foot(foot)
    except (InvalidParameterError, InvalidTypeError) as exc:  # same error type, named after the model parameter
        raise type(exc)("foot", f"foot: {exc}") from exc


class _ConvexFoot(GaitModel):
    """The finite convex foot of :class:`LIPMFiniteFoot` and :class:`LIPMReactionMass` (Sec. 6.2):
    the ``foot`` parameter's validation and the quantities the foot gives the model."""

    foot: Foot

    def _set_foot(self) -> None:
        object.__setattr__(self, "foot", _foot_param(self.foot))

    @property
    def r_max(self) -> float:
        """:math:`r_{max}` (m), the largest ankle-to-foot-edge distance of ``foot`` (Sec. 6.5.2)."""
        return self.foot.r_max

    @property
    def foot_or_none(self) -> Foot:
        """The stance foot polygon (:class:`Foot`, m, foot frame)."""
        return self.foot


class _OptionalMass(GaitModel):
    """The optional body mass of the models without reaction mass (only used to convert impulses)."""

    mass: float | None

    def _check_mass(self) -> None:
        if self.mass is not None:
            object.__setattr__(self, "mass", v.scalar("mass", self.mass, unit="kg", positive=True))

    @property
    def mass_value(self) -> float:
        """Body mass (kg) used to convert impulses (N s) to velocity changes; 1 when no mass is set."""
        return 1.0 if self.mass is None else float(self.mass)


@dataclass(frozen=True)
class LIPMPointFoot(_OptionalMass, GaitModel):
    """3D-LIPM with point foot (Sec. 5): stepping is the only balance mechanism.

    Examples
    --------
    >>> import math
    >>> from capturability import LIPMPointFoot
    >>> m = LIPMPointFoot(z0=0.95, l_max=0.7, dt_step=0.3)
    >>> round(m.capture_limit(math.inf), 3)
    0.431
    """

    mass: float | None = None

    name = "point_foot"

    def __post_init__(self) -> None:
        super().__post_init__()
        self._check_mass()
        self._check_range()

    def dimensionless(self) -> LIPMPointFoot:
        """The same model in the paper's dimensionless units (Sec. 5.3, 6.3, 7.3): z0 = g = 1 (m = 1).

        Lengths are divided by z0 (l_max' = l_max/z0, foot / z0), times multiplied by
        :math:`\\omega_0` (:math:`\\Delta t_s' = \\omega_0\\Delta t_s`), torques divided by m g z0 and inertias by
        m z0²; every dimensionless quantity keeps its value, e.g. :math:`d_N' = d_N/z_0`.
        """
        return replace(self, z0=1.0, l_max=self.l_max / self.z0, dt_step=self.dt_step * self.omega0, g=1.0,
                       mass=None if self.mass is None else 1.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters: the model name and every parameter in SI units (m, s, m/s², kg, kg m², rad, N m)."""
        return {**super().to_dict(), "mass": self.mass}


@dataclass(frozen=True)
class LIPMFiniteFoot(_ConvexFoot, _OptionalMass, GaitModel):
    """3D-LIPM with a finite convex foot (Sec. 6): the CoP may be anywhere in the foot.

    Parameters
    ----------
    foot : Foot or array_like, shape (n, 2)
        The foot polygon in the foot frame (m), ankle at the origin.
    mass : float, optional
        Body mass (kg); only needed to convert impulses (N s) to velocity changes.
    """

    foot: Foot = field(default=None)  # type: ignore[assignment]
    mass: float | None = None

    name = "finite_foot"
    has_foot = True

    def __post_init__(self) -> None:
        super().__post_init__()
        self._set_foot()
        self._check_mass()
        self._check_range()

    def point_foot(self) -> LIPMPointFoot:
        """The 3D-LIPM with point foot (Sec. 5) with the same z0 (m), l_max (m), dt_step (s), g (m/s²) and mass (kg)."""
        return LIPMPointFoot(self.z0, self.l_max, self.dt_step, self.g, mass=self.mass)

    def dimensionless(self) -> LIPMFiniteFoot:
        """The same model in the paper's dimensionless units (Sec. 5.3, 6.3, 7.3): z0 = g = 1 (m = 1).

        Lengths are divided by z0 (l_max' = l_max/z0, foot / z0), times multiplied by
        :math:`\\omega_0` (:math:`\\Delta t_s' = \\omega_0\\Delta t_s`), torques divided by m g z0 and inertias by
        m z0²; every dimensionless quantity keeps its value, e.g. :math:`d_N' = d_N/z_0`.
        """
        return replace(self, z0=1.0, l_max=self.l_max / self.z0, dt_step=self.dt_step * self.omega0, g=1.0,
                       foot=self.foot.scaled(1.0 / self.z0), mass=None if self.mass is None else 1.0)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters: the model name and every parameter in SI units (m, s, m/s², kg, kg m², rad, N m)."""
        return {**super().to_dict(), "foot": self.foot.vertices.tolist(), "mass": self.mass}


@dataclass(frozen=True)
class _ReactionMassMixin(GaitModel):
    """Reaction-mass parameters (Sec. 7): mass, inertia, angle and torque limits."""

    mass: float = 70.0
    inertia: float = 8.0
    theta_max: float = 0.5
    tau_hip_max: float = 100.0
    allow_long_lunge: bool = False

    has_reaction_mass = True

    def _check_rm(self) -> None:
        object.__setattr__(self, "mass", v.scalar("mass", self.mass, unit="kg", positive=True))
        object.__setattr__(self, "inertia", v.scalar("inertia", self.inertia, unit="kg m^2", positive=True))
        object.__setattr__(self, "theta_max", v.scalar("theta_max", self.theta_max, unit="rad", positive=True))
        object.__setattr__(self, "tau_hip_max", v.scalar("tau_hip_max", self.tau_hip_max, unit="N m", positive=True))
        if not isinstance(self.allow_long_lunge, bool):
            raise InvalidTypeError("allow_long_lunge", f"allow_long_lunge must be True or False (got {self.allow_long_lunge!r})")
        self._check_range()
        total = 2.0 * self.dt_rm_max
        if total > self.dt_step * (1 + 1e-12) and not self.allow_long_lunge:
            ds = self.dt_step
            raise LungeConstraintError(
                "tau_hip_max",
                f"the lunge 2*dt_rm_max = 2*sqrt(inertia*theta_max/tau_hip_max) = {total:.6g} s must not exceed "
                f"dt_step = {ds:.6g} s (Sec. 7: the torque profile ends before the earliest step). It holds for "
                f"tau_hip_max >= {4 * self.inertia * self.theta_max / ds**2:.6g} N m, or inertia <= "
                f"{self.tau_hip_max * ds**2 / (4 * self.theta_max):.6g} kg m^2, or theta_max <= "
                f"{self.tau_hip_max * ds**2 / (4 * self.inertia):.6g} rad, or dt_step >= {total:.6g} s. "
                "Or pass allow_long_lunge=True: the analysis here stays exact when the lunge outlasts the step "
                "(Appendix B's parameters need it).")

    @property
    def dt_rm_max(self) -> float:
        """:math:`\\Delta t_{RM,max} = \\sqrt{J\\theta_{max}/\\tau_{hip,max}}` (s), the longest bang of the lunge, eq. (32)."""
        return math.sqrt(self.inertia * self.theta_max / self.tau_hip_max)

    @property
    def lunge_offset_max(self) -> float:
        """:math:`\\|\\Delta\\mathbf r_{CMP*}\\|_{max} = \\tau_{hip,max}/(mg)\\,(1-e^{-\\omega_0\\Delta t_{RM,max}})^2` (m), eq. (40)."""
        return self.tau_hip_max / (self.mass * self.g) * math.expm1(-self.omega0 * self.dt_rm_max) ** 2

    @property
    def lunge_total_time(self) -> float:
        """:math:`2\\Delta t_{RM,max}` (s)."""
        return 2.0 * self.dt_rm_max

    @property
    def mass_value(self) -> float:
        """Body mass (kg) used to convert impulses (N s) to velocity changes; 1 when no mass is set."""
        return float(self.mass)

    def _lunge_profile(self, lunge: Any) -> tuple[float, float]:
        torque = self.tau_hip_max if lunge.torque is None else float(lunge.torque)
        if torque > self.tau_hip_max * (1 + 1e-12):
            raise InvalidParameterError("lunge.torque", f"lunge.torque must be <= tau_hip_max = {self.tau_hip_max} N m (got {torque})")
        dmax = math.sqrt(self.inertia * self.theta_max / torque)
        duration = dmax if lunge.duration is None else float(lunge.duration)
        if duration > dmax * (1 + 1e-12):
            raise InvalidParameterError(
                "lunge.duration", f"lunge.duration must be <= sqrt(inertia*theta_max/torque) = {dmax:.6g} s (angle limit, eq. 32; got {duration})")
        return torque, duration

    def _rm_dict(self) -> dict[str, Any]:
        return {"mass": self.mass, "inertia": self.inertia, "theta_max": self.theta_max,
                "tau_hip_max": self.tau_hip_max, "allow_long_lunge": self.allow_long_lunge}

    def _dimless_rm(self) -> dict[str, Any]:
        return {"mass": 1.0, "inertia": self.inertia / (self.mass * self.z0**2),
                "tau_hip_max": self.tau_hip_max / (self.mass * self.g * self.z0)}


@dataclass(frozen=True)
class LIPMReactionMassPointFoot(_ReactionMassMixin):
    """3D-LIPM with point foot and reaction mass: the fourth model of the authors' GUI.

    Stepping plus one bang-bang lunge (Sec. 7 with :math:`r_{max} = 0`).
    """

    name = "reaction_mass_point_foot"

    def __post_init__(self) -> None:
        GaitModel.__post_init__(self)
        self._check_rm()

    def point_foot(self) -> LIPMPointFoot:
        """The 3D-LIPM with point foot (Sec. 5) with the same z0 (m), l_max (m), dt_step (s), g (m/s²) and mass (kg)."""
        return LIPMPointFoot(self.z0, self.l_max, self.dt_step, self.g, mass=self.mass)

    def without_reaction_mass(self) -> LIPMPointFoot:
        """The same model without the reaction mass (no lunge), same foot (m), z0 (m), l_max (m), dt_step (s), g (m/s²), mass (kg)."""
        return self.point_foot()

    def dimensionless(self) -> LIPMReactionMassPointFoot:
        """The same model in the paper's dimensionless units (Sec. 5.3, 6.3, 7.3): z0 = g = 1 (m = 1).

        Lengths are divided by z0 (l_max' = l_max/z0, foot / z0), times multiplied by
        :math:`\\omega_0` (:math:`\\Delta t_s' = \\omega_0\\Delta t_s`), torques divided by m g z0 and inertias by
        m z0²; every dimensionless quantity keeps its value, e.g. :math:`d_N' = d_N/z_0`.
        """
        return replace(self, z0=1.0, l_max=self.l_max / self.z0, dt_step=self.dt_step * self.omega0, g=1.0,
                       **self._dimless_rm())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters: the model name and every parameter in SI units (m, s, m/s², kg, kg m², rad, N m)."""
        return {**super().to_dict(), **self._rm_dict()}


@dataclass(frozen=True)
class LIPMReactionMass(_ConvexFoot, _ReactionMassMixin):
    """3D-LIPM with finite foot and reaction mass (Sec. 7).

    Parameters
    ----------
    foot : Foot or array_like
        Foot polygon (m), ankle at the origin.
    mass : float
        Body mass m (kg).
    inertia : float
        Scalar moment of inertia J of the reaction mass about its CoM (kg m²), Sec. 7.2.
    theta_max : float
        Angle limit of the reaction mass (rad).
    tau_hip_max : float
        Hip torque limit (N m).
    allow_long_lunge : bool
        Accept :math:`2\\Delta t_{RM,max} > \\Delta t_s` (see the module docstring).
    """

    foot: Foot = field(default=None)  # type: ignore[assignment]

    name = "reaction_mass"
    has_foot = True

    def __post_init__(self) -> None:
        GaitModel.__post_init__(self)
        self._set_foot()
        self._check_rm()

    def without_reaction_mass(self) -> LIPMFiniteFoot:
        """The same model without the reaction mass (no lunge), same foot (m), z0 (m), l_max (m), dt_step (s), g (m/s²), mass (kg)."""
        return LIPMFiniteFoot(self.z0, self.l_max, self.dt_step, self.g, foot=self.foot, mass=self.mass)

    def point_foot(self) -> LIPMPointFoot:
        """The 3D-LIPM with point foot (Sec. 5) with the same z0 (m), l_max (m), dt_step (s), g (m/s²) and mass (kg)."""
        return LIPMPointFoot(self.z0, self.l_max, self.dt_step, self.g, mass=self.mass)

    def reaction_mass_point_foot(self) -> LIPMReactionMassPointFoot:
        """The reaction-mass model with a point foot (the GUI's fourth model), all other parameters equal (SI units)."""
        return LIPMReactionMassPointFoot(self.z0, self.l_max, self.dt_step, self.g, mass=self.mass,
                                         inertia=self.inertia, theta_max=self.theta_max,
                                         tau_hip_max=self.tau_hip_max, allow_long_lunge=self.allow_long_lunge)

    def variant(self, name: str) -> GaitModel:
        """The model called ``name`` ("point_foot", "finite_foot", "reaction_mass" or
        "reaction_mass_point_foot") with this model's parameters (SI units); any other name raises
        :class:`~capturability.errors.InvalidParameterError`.

        Examples
        --------
        >>> from capturability import presets
        >>> presets.anthropomorphic().variant("point_foot").name
        'point_foot'
        """
        makers = {"point_foot": self.point_foot, "finite_foot": self.without_reaction_mass,
                  "reaction_mass_point_foot": self.reaction_mass_point_foot, "reaction_mass": lambda: self}
        if not isinstance(name, str) or name not in makers:
            raise InvalidParameterError("name", f"name must be one of {sorted(makers)} (got {name!r})")
        return makers[name]()

    def dimensionless(self) -> LIPMReactionMass:
        """The same model in the paper's dimensionless units (Sec. 5.3, 6.3, 7.3): z0 = g = 1 (m = 1).

        Lengths are divided by z0 (l_max' = l_max/z0, foot / z0), times multiplied by
        :math:`\\omega_0` (:math:`\\Delta t_s' = \\omega_0\\Delta t_s`), torques divided by m g z0 and inertias by
        m z0²; every dimensionless quantity keeps its value, e.g. :math:`d_N' = d_N/z_0`.
        """
        return replace(self, z0=1.0, l_max=self.l_max / self.z0, dt_step=self.dt_step * self.omega0, g=1.0,
                       foot=self.foot.scaled(1.0 / self.z0), **self._dimless_rm())

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready parameters: the model name and every parameter in SI units (m, s, m/s², kg, kg m², rad, N m)."""
        return {**super().to_dict(), "foot": self.foot.vertices.tolist(), **self._rm_dict()}

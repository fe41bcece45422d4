r"""The explorer's model: parameters, the live hybrid simulation and what the view shows.

Nothing here imports Panel or Bokeh, so the logic of the GUI is testable without a
browser. One :class:`Explorer` holds one browser session's state.

Simulation (exact, Sec. 5.1–7.4). Between events the CMP is constant, so the CoM follows
the closed form of eq. (4)/(19)/(29a) (:func:`capturability.dynamics.com_evolution`) and the
ICP moves on a straight line away from the CMP (Theorem 1, eq. 13). The events are: the
earliest step time :math:`t_{step} + \Delta t_s` when a step is pending, the two switch
times of a bang-bang lunge (Sec. 7.2: CMP = CoP + Δ for :math:`\Delta t_{RM}`, then
CoP − Δ for another :math:`\Delta t_{RM}`), pushes, and the user's inputs. The optimal CoP
(the point of the foot nearest to the effective ICP, Sec. 6.5.1, 7.5.1) is constant between
events: the effective ICP :math:`\tilde{\boldsymbol\xi}` moves along the outward normal
cone of that point (:math:`\dot{\tilde{\boldsymbol\xi}} = \omega_0(\tilde{\boldsymbol\xi} - \mathbf r_{CoP})`),
so its projection on the convex foot does not move.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

import numpy as np

from .. import presets
from ..dynamics import com_evolution, lunge_remaining_effect
from ..errors import CapturabilityError, InvalidParameterError, InvalidTypeError
from ..foot import Foot
from ..models import GaitModel, LIPMFiniteFoot, LIPMPointFoot, LIPMReactionMass, LIPMReactionMassPointFoot
from ..simulation import closest_point_in_polygon
from ..state import Lunge, State
from .regions_layer import RegionView, compute_regions

__all__ = ["MODEL_KINDS", "MODEL_LABELS", "PRESETS", "Explorer", "Parameters", "kind_from_flags", "flags_of_kind"]

#: The four models of the authors' GUI: kind -> (enable foot, enable reaction mass).
MODEL_KINDS: dict[str, tuple[bool, bool]] = {
    "point_foot": (False, False),
    "finite_foot": (True, False),
    "reaction_mass": (True, True),
    "reaction_mass_point_foot": (False, True),
}
MODEL_LABELS = {"point_foot": "point foot (Sec. 5)", "finite_foot": "finite foot (Sec. 6)",
                "reaction_mass": "finite foot + reaction mass (Sec. 7)",
                "reaction_mass_point_foot": "point foot + reaction mass"}
PRESETS = ("paper_figures", "anthropomorphic")
TRAIL_MAX = 4000
EPS_T = 1e-9


def kind_from_flags(foot: bool, reaction_mass: bool) -> str:
    """Model kind for the GUI's two switches "enable foot" and "enable reaction mass"."""
    for k, f in MODEL_KINDS.items():
        if f == (bool(foot), bool(reaction_mass)):
            return k
    raise AssertionError("unreachable")


def flags_of_kind(kind: str) -> tuple[bool, bool]:
    if kind not in MODEL_KINDS:
        raise InvalidParameterError("model", f"model must be one of {sorted(MODEL_KINDS)} (got {kind!r})")
    return MODEL_KINDS[kind]


_PARAM_UNITS = {"z0": "m", "l_max": "m", "dt_step": "s", "g": "m/s^2", "r_max": "m", "mass": "kg",
                "inertia": "kg m^2", "theta_max": "rad", "tau_hip_max": "N m"}


@dataclass(frozen=True)
class Parameters:
    """Model parameters in physical units, as edited in the page.

    Parameters
    ----------
    preset : {"paper_figures", "anthropomorphic"}
        Parameter set the foot shape comes from (Appendix B or the figures' unit set).
    z0, l_max : float
        CoM height and maximum step length (m).
    dt_step : float
        Minimum step time (s).
    g : float
        Gravity (m/s²).
    r_max : float
        Foot size: ankle-to-toe distance (m); the preset's foot outline is scaled to it.
    mass, inertia, theta_max, tau_hip_max : float
        Body mass (kg), reaction-mass inertia (kg m²), angle limit (rad), hip torque limit (N m).
    allow_long_lunge : bool
        Accept a lunge longer than the minimum step time (see :mod:`capturability.models`).
    """

    preset: str = "paper_figures"
    z0: float = 1.0
    l_max: float = 1.0
    dt_step: float = 1.0
    g: float = 1.0
    r_max: float = 0.209
    mass: float = 1.0
    inertia: float = 1.0
    theta_max: float = 0.125
    tau_hip_max: float = 0.5
    allow_long_lunge: bool = False

    @classmethod
    def from_preset(cls, name: str) -> Parameters:
        """The parameters of a preset of :mod:`capturability.presets`."""
        base = _preset_model(name)
        return cls(preset=name, z0=base.z0, l_max=base.l_max, dt_step=base.dt_step, g=base.g, r_max=base.foot.r_max,
                   mass=base.mass, inertia=base.inertia, theta_max=base.theta_max, tau_hip_max=base.tau_hip_max,
                   allow_long_lunge=base.allow_long_lunge)

    def foot(self) -> Foot:
        """The preset's foot outline scaled to :attr:`r_max` (m)."""
        base = _preset_model(self.preset).foot
        return base.scaled(self.r_max / base.r_max)

    def build(self, kind: str) -> GaitModel:
        """The gait model of ``kind``; raises the library's typed errors on bad values."""
        flags_of_kind(kind)
        common: dict[str, Any] = {"z0": self.z0, "l_max": self.l_max, "dt_step": self.dt_step, "g": self.g}
        if not math.isfinite(self.r_max) or self.r_max <= 0:
            raise InvalidParameterError("r_max", f"r_max (foot size) must be > 0 (got {self.r_max} m)")
        rm: dict[str, Any] = {"mass": self.mass, "inertia": self.inertia, "theta_max": self.theta_max, "tau_hip_max": self.tau_hip_max,
              "allow_long_lunge": self.allow_long_lunge}
        if kind == "point_foot":
            return LIPMPointFoot(**common, mass=self.mass)
        if kind == "finite_foot":
            return LIPMFiniteFoot(**common, foot=self.foot(), mass=self.mass)
        if kind == "reaction_mass_point_foot":
            return LIPMReactionMassPointFoot(**common, **rm)
        return LIPMReactionMass(**common, foot=self.foot(), **rm)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base: Parameters | None = None) -> Parameters:
        """Parameters from a mapping of (possibly string) values; unknown keys are errors."""
        if not isinstance(data, Mapping):
            raise InvalidTypeError("params", f"params must be an object (got {type(data).__name__})")
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise InvalidParameterError("params", f"unknown parameters {sorted(unknown)}; allowed: {sorted(names)}")
        out = base if base is not None else None
        preset = str(data.get("preset", out.preset if out else "paper_figures"))
        if preset not in PRESETS:
            raise InvalidParameterError("preset", f"preset must be one of {PRESETS} (got {preset!r})")
        if out is None or out.preset != preset:
            out = cls.from_preset(preset)
        changes: dict[str, Any] = {}
        for k, val in data.items():
            if k == "preset":
                continue
            if k == "allow_long_lunge":
                if isinstance(val, bool):
                    changes[k] = val
                elif str(val).lower() in ("1", "true", "yes", "on"):
                    changes[k] = True
                elif str(val).lower() in ("0", "false", "no", "off"):
                    changes[k] = False
                else:
                    raise InvalidParameterError(k, f"allow_long_lunge must be true or false (got {val!r})")
                continue
            try:
                x = float(val)
            except (TypeError, ValueError):
                raise InvalidParameterError(k, f"{k} must be a number in {_PARAM_UNITS[k]} (got {val!r})") from None
            if not math.isfinite(x) or x <= 0:
                raise InvalidParameterError(k, f"{k} must be a finite number > 0, in {_PARAM_UNITS[k]} (got {val!r})")
            changes[k] = x
        return replace(out, **changes)


_PRESET_CACHE: dict[str, LIPMReactionMass] = {}


def _preset_model(name: str) -> LIPMReactionMass:
    if name not in PRESETS:
        raise InvalidParameterError("preset", f"preset must be one of {PRESETS} (got {name!r})")
    if name not in _PRESET_CACHE:
        if name == "anthropomorphic":
            _PRESET_CACHE[name] = presets.anthropomorphic()
        else:
            try:
                _PRESET_CACHE[name] = presets.paper_figures()
            except CapturabilityError:
                # the GUI foot outline is third-party data; without it use a rectangle of the same r_max
                _PRESET_CACHE[name] = presets.paper_figures(foot=presets.anthropomorphic_foot(r_max=0.20903, heel=0.06, width=0.12))
    return _PRESET_CACHE[name]


def initial_state(params: Parameters) -> State:
    """The figures' example state (Figures 4–11) in the units of ``params``.

    In the figures' unit set this is :func:`capturability.presets.figure_state`; for other
    parameters, lengths scale with z0 and velocities with :math:`\\omega_0 z_0`.
    """
    s = presets.figure_state()
    w = math.sqrt(params.g / params.z0)
    return State(com=s.com * params.z0, com_velocity=s.com_velocity * params.z0 * w, ankle=(0.0, 0.0),
                 foot_yaw=float(s.foot_yaw) if params.preset == "paper_figures" else _optimal_yaw_for(params, s), time_since_step=0.0)


def _optimal_yaw_for(params: Parameters, s: State) -> float:
    icp = s.com + s.com_velocity  # dimensionless ICP of the figure state
    return float(params.foot().optimal_yaw(math.atan2(icp[1], icp[0])))


def _project_onto_polygon(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Nearest point of the convex CCW polygon ``poly`` (n, 2) to ``p`` (2,)."""
    return closest_point_in_polygon(p, poly)


@dataclass
class Options:
    """The GUI's switches (Sec. 5.6, 6.5, 7.5 strategies)."""

    optimal_cop: bool = False
    optimal_yaw: bool = True
    auto_capture: bool = False
    optimal_lunge: bool = True
    lunge_angle: float = 0.0
    speed: float = 1.0
    use_footholds: bool = True


@dataclass
class Sim:
    """Mutable state of the live simulation (SI units)."""

    t: float
    com: np.ndarray
    vel: np.ndarray
    ankle: np.ndarray
    yaw: float
    t_step: float
    cop: np.ndarray
    lunge: Lunge = field(default_factory=Lunge)
    stance: int = 1
    pending: np.ndarray | None = None
    pending_yaw: float | None = None
    footprints: list[tuple[np.ndarray, float]] = field(default_factory=list)
    trail: list[tuple[float, float]] = field(default_factory=list)
    fell: bool = False


class Explorer:
    """One session of the capture-region explorer.

    Parameters
    ----------
    params : Parameters, optional
        Model parameters (default: the figures' unit set).
    kind : str
        One of :data:`MODEL_KINDS`.
    state : State, optional
        Initial state (default: the figures' example state).
    """

    def __init__(self, params: Parameters | None = None, kind: str = "reaction_mass", state: State | None = None) -> None:
        self.params = params or Parameters.from_preset("paper_figures")
        flags_of_kind(kind)
        self.kind = kind
        self.model = self.params.build(kind)
        self.options = Options()
        self.footholds: list[np.ndarray] = []
        self.message = ""  # last hint shown to the user
        self.initial = self._sanitize(state if state is not None else initial_state(self.params))
        self.model.check_state(self.initial)
        self._regions_key: Any = None
        self._regions: RegionView | None = None
        self.reset()

    # ------------------------------------------------------------------ state
    def _sanitize(self, s: State) -> State:
        """Adapt a state to the current model: a point foot has CoP = ankle, no lunge without reaction mass."""
        if s.shape != ():
            raise InvalidParameterError("state", "the explorer shows a single state (got a batch)")
        changes: dict[str, Any] = {}
        if not self.model.has_reaction_mass and s.lunge.status == "in_progress":
            changes["lunge"] = Lunge.used()
        if not self.model.has_foot and s.cop is not None:
            changes["cop"] = None
        return s.replace(**changes) if changes else s

    def reset(self) -> None:
        """Back to the initial state; clears the trail and the footprints."""
        s = self.initial
        cop = np.array(s.ankle if s.cop is None else s.cop, dtype=float)
        self.sim = Sim(t=float(s.time), com=np.array(s.com, dtype=float), vel=np.array(s.com_velocity, dtype=float),
                       ankle=np.array(s.ankle, dtype=float), yaw=float(s.foot_yaw), t_step=float(s.time) - float(s.time_since_step),
                       cop=cop, lunge=s.lunge)
        self.sim.trail.append((float(s.com[0]), float(s.com[1])))
        self.message = ""
        self._apply_optimal_cop()

    def state(self) -> State:
        """The current state as a :class:`capturability.State`."""
        s = self.sim
        return State(com=s.com.copy(), com_velocity=s.vel.copy(), ankle=s.ankle.copy(), foot_yaw=s.yaw,
                     time_since_step=max(0.0, s.t - s.t_step), cop=s.cop.copy() if self.model.has_foot else None,
                     lunge=s.lunge, time=s.t)

    def set_state(self, state: State, *, as_initial: bool = True) -> None:
        """Replace the current (and by default the initial) state; validated against the model."""
        st = self._sanitize(state)
        self.model.check_state(st)
        if as_initial:
            self.initial = st
        self.reset() if as_initial else self._load_sim(st)

    def _load_sim(self, st: State) -> None:
        trail, fp, stance = self.sim.trail, self.sim.footprints, self.sim.stance
        self.initial, old = st, self.initial
        self.reset()
        self.initial = old
        self.sim.trail, self.sim.footprints, self.sim.stance = trail + self.sim.trail, fp, stance

    def set_model(self, kind: str) -> None:
        """Switch model (keeps the state where it makes sense)."""
        model = self.params.build(kind)
        st = self.state()
        self.kind, self.model = kind, model
        st = self._sanitize(st)
        self.initial = self._sanitize(self.initial)
        self._load_sim(st)
        self._regions_key = None

    def set_params(self, params: Parameters) -> None:
        """New parameters (raises typed errors, e.g. :class:`~capturability.errors.LungeConstraintError`)."""
        model = params.build(self.kind)
        self.params, self.model = params, model
        self.initial = self._sanitize(self.initial)
        st = self._sanitize(self.state())
        self.model.check_state(st)
        self._load_sim(st)
        self._regions_key = None

    # ------------------------------------------------------------------ derived quantities
    @property
    def omega0(self) -> float:
        return self.model.omega0

    def foot_world(self, ankle: np.ndarray | None = None, yaw: float | None = None) -> np.ndarray:
        """Stance foot polygon (n, 2) in the world frame; a single point for a point foot."""
        a = self.sim.ankle if ankle is None else ankle
        y = self.sim.yaw if yaw is None else yaw
        foot = self.model.foot_or_none
        if foot is None:
            return a[None, :].copy()
        return np.asarray(foot.placed(a, y))

    def icp(self) -> np.ndarray:
        """ICP, eq. (8) (m)."""
        return self.sim.com + self.sim.vel / self.omega0

    def lunge_offset(self, t: float | None = None) -> np.ndarray:
        """Current CMP displacement of the lunge (m): +Δ in the first bang, −Δ in the second (Sec. 7.2)."""
        lg = self.sim.lunge
        t = self.sim.t if t is None else t
        if lg.status != "in_progress" or not self.model.has_reaction_mass:
            return np.zeros(2)
        torque, dur = self.model._lunge_profile(lg)
        assert lg.start_time is not None and lg.direction is not None
        u = np.array([math.cos(lg.direction), math.sin(lg.direction)]) * torque / (self.model.mass_value * self.model.g)
        el = t - lg.start_time
        if el < dur - EPS_T:
            return u
        if el < 2 * dur - EPS_T:
            return -u
        return np.zeros(2)

    def cmp(self) -> np.ndarray:
        """Centroidal moment pivot (m): CoP plus the lunge's displacement (eq. 30)."""
        return self.sim.cop + self.lunge_offset()

    def effective_icp(self) -> np.ndarray:
        """ICP minus the remaining lunge effect (see :mod:`capturability.models`)."""
        lg = self.sim.lunge
        xi = self.icp()
        if lg.status == "in_progress" and self.model.has_reaction_mass:
            torque, dur = self.model._lunge_profile(lg)
            assert lg.start_time is not None and lg.direction is not None
            off = np.array([math.cos(lg.direction), math.sin(lg.direction)]) * torque / (self.model.mass_value * self.model.g)
            xi = xi - lunge_remaining_effect(max(0.0, self.sim.t - lg.start_time), dur, off, self.omega0)
        return xi

    def step_allowed(self) -> bool:
        return self.sim.t - self.sim.t_step >= self.model.dt_step - EPS_T

    def regions(self) -> RegionView:
        """N-step capture regions of the current state (cached per state)."""
        st = self.state()
        key = (self.kind, self.params, st.com.tobytes(), st.com_velocity.tobytes(), st.ankle.tobytes(), float(st.foot_yaw),
               float(st.time_since_step), st.lunge, st.time if st.lunge.status == "in_progress" else 0.0,
               self._footholds_key())
        if key != self._regions_key or self._regions is None:
            self._regions = compute_regions(self.model, st, self.active_footholds())
            self._regions_key = key
        return self._regions

    def _footholds_key(self) -> Any:
        return tuple(p.tobytes() for p in self.footholds) if self.options.use_footholds else ()

    def active_footholds(self) -> list[np.ndarray] | None:
        return list(self.footholds) if (self.options.use_footholds and self.footholds) else None

    def steps_needed(self) -> Any:
        """Smallest N for which the state is N-step capturable, ``None`` if none (Definition 1)."""
        return self.model.steps_to_capture(self.state())

    def limits(self) -> tuple[tuple[float, ...], float]:
        cl = self.model.capture_limits(4)
        return cl.d_n, cl.d_inf

    # ------------------------------------------------------------------ inputs
    def request_step(self, point: Any) -> bool:
        """Choose the next step location; refused (with :attr:`message`) outside the reachable disk or footholds."""
        p = np.asarray(point, dtype=float)
        dist = float(np.linalg.norm(p - self.sim.ankle))
        if dist > self.model.l_max * (1 + 1e-9):
            self.message = (f"Step refused: ({p[0]:.3f}, {p[1]:.3f}) is {dist:.3f} m from the ankle, "
                            f"beyond the reachable disk l_max = {self.model.l_max:.3f} m.")
            return False
        fh = self.active_footholds()
        if fh is not None and not any(_in_polygon(p, poly) for poly in fh):
            self.message = f"Step refused: ({p[0]:.3f}, {p[1]:.3f}) is not on a stepping stone."
            return False
        self.sim.pending = p
        wait = max(0.0, self.model.dt_step - (self.sim.t - self.sim.t_step))
        self.message = (f"Next step at ({p[0]:.3f}, {p[1]:.3f})" + (f", taken in {wait:.3f} s." if wait > 0 else ", taken now."))
        if wait <= EPS_T:
            self._take_step()
        return True

    def set_cop(self, point: Any) -> bool:
        """Place the CoP (world frame, m); refused outside the foot or while "optimal CoP" is on."""
        p = np.asarray(point, dtype=float)
        if not self.model.has_foot:
            self.message = "CoP refused: a point foot has its CoP at the ankle."
            return False
        if self.options.optimal_cop or self.options.auto_capture:
            self.message = "CoP refused: switch off “optimal CoP placement” / “automatic capture” to place it by hand."
            return False
        foot = self.model.foot_or_none
        assert foot is not None
        c, s = math.cos(self.sim.yaw), math.sin(self.sim.yaw)
        rel = p - self.sim.ankle
        local = np.array([c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]])
        if not foot.contains(local, tol=1e-9):
            self.message = f"CoP refused: ({p[0]:.3f}, {p[1]:.3f}) is outside the stance foot."
            return False
        self.sim.cop = p
        self.message = f"CoP set to ({p[0]:.3f}, {p[1]:.3f})."
        return True

    def lunge_direction(self) -> float:
        """Direction of the lunge's first CMP displacement (rad): the slider, or toward the effective ICP."""
        if self.options.optimal_lunge:
            d = self.effective_icp() - self.sim.cop
            if float(np.linalg.norm(d)) > 1e-12:
                return float(math.atan2(d[1], d[0])) % (2 * math.pi)
        return float(self.options.lunge_angle) % (2 * math.pi)

    def start_lunge(self) -> bool:
        """Start the single bang-bang lunge at once, at full torque and duration (eq. 32, 40)."""
        if not self.model.has_reaction_mass:
            self.message = "Lunge refused: this model has no reaction mass."
            return False
        if self.sim.lunge.status != "available":
            self.message = "Lunge refused: the lunge can be used only once."
            return False
        direction = self.lunge_direction()
        self.sim.lunge = Lunge.in_progress(self.sim.t, direction)
        self.message = f"Lunge started toward {direction:.3f} rad."
        self._apply_optimal_cop()
        return True

    def push(self, direction: float, impulse: float) -> None:
        """Velocity impulse: ``impulse`` N s along ``direction`` (rad), Δv = impulse / mass."""
        d = float(direction)
        j = float(impulse)
        if not (math.isfinite(d) and math.isfinite(j)) or j < 0:
            raise InvalidParameterError("push", f"push needs a finite direction (rad) and impulse >= 0 N s (got {direction}, {impulse})")
        dv = j / self.model.mass_value
        self.sim.vel = self.sim.vel + dv * np.array([math.cos(d), math.sin(d)])
        self.message = f"Push of {j:.3g} N s toward {d:.3f} rad (Δv = {dv:.3g} m/s)."
        self._apply_optimal_cop()

    def set_com(self, com: Any, velocity: Any | None = None) -> None:
        """Set the CoM (m) and optionally its velocity (m/s), as when dragging them."""
        self.sim.com = np.asarray(com, dtype=float).copy()
        if velocity is not None:
            self.sim.vel = np.asarray(velocity, dtype=float).copy()
        self.sim.fell = False
        self.sim.trail.append((float(self.sim.com[0]), float(self.sim.com[1])))
        self._apply_optimal_cop()

    def add_foothold(self, poly: Any) -> None:
        """Add a convex stepping stone (n, 2) in m."""
        self.footholds.append(stone_polygon(poly))

    # ------------------------------------------------------------------ simulation
    def _apply_optimal_cop(self) -> None:
        if not self.model.has_foot:
            self.sim.cop = self.sim.ankle.copy()
            return
        if self.options.optimal_cop or self.options.auto_capture:
            self.sim.cop = _project_onto_polygon(self.effective_icp(), self.foot_world())

    def _controller(self) -> None:
        """Automatic capture: :class:`capturability.MinimumStepCapture` (Sec. 5.6, 6.5.2, 7.5.2) drives the model.

        Its action is applied as :func:`capturability.simulate` would: a lunge starts now, the
        CoP is clipped to the foot, a step is taken as soon as it is allowed.
        """
        from ..controllers import MinimumStepCapture

        st = self.state()
        if self.step_allowed():  # the event time t_step + dt_step, up to rounding
            st = st.replace(time_since_step=max(float(st.time_since_step), self.model.dt_step))
        act = MinimumStepCapture(tol=1e-6)(self.sim.t, st, self.model)
        if act is None:
            return
        if act.lunge is not None and self.model.has_reaction_mass and self.sim.lunge.status == "available":
            self.sim.lunge = Lunge.in_progress(self.sim.t, float(act.lunge), act.lunge_torque, act.lunge_duration)
        if act.cop is not None and self.model.has_foot:
            self.sim.cop = _project_onto_polygon(np.asarray(act.cop, dtype=float), self.foot_world())
        if act.step is not None and self.sim.pending is None:
            p = np.asarray(act.step, dtype=float)
            d = p - self.sim.ankle
            n = float(np.linalg.norm(d))
            self.sim.pending = p if n <= self.model.l_max else self.sim.ankle + d * (self.model.l_max / n)
            self.sim.pending_yaw = None if act.foot_yaw is None else float(act.foot_yaw)

    def _snap_captured(self) -> None:
        r"""Put an ICP resting on the CMP exactly onto it (within 1e-9 z0, no lunge in progress).

        The rest state is an unstable equilibrium: without this, round-off of 1e-16 m grows
        like :math:`e^{\omega_0 t}` and a captured model would eventually walk away.
        """
        s = self.sim
        if s.lunge.status == "in_progress":
            return
        if float(np.linalg.norm(self.icp() - s.cop)) <= 1e-9 * self.model.z0:
            s.vel = (s.cop - s.com) * self.omega0

    def _zero_step_capturable(self, tol: float = 1e-6) -> bool:
        r"""Whether the effective ICP can be kept in the foot (Corollary 2), within ``tol`` z0.

        The tolerance keeps the controller from stepping on rounding noise: an ICP at the
        edge of the foot is an unstable equilibrium that rounding errors leave at a rate
        :math:`e^{\omega_0 t}`.
        """
        xi = self.effective_icp()
        r = self.model.lunge_offset_max if (self.model.has_reaction_mass and self.sim.lunge.status == "available") else 0.0
        foot = self.foot_world()
        if len(foot) == 1:
            return float(np.linalg.norm(xi - foot[0])) <= r + tol * self.model.z0
        return float(np.linalg.norm(_project_onto_polygon(xi, foot) - xi)) <= r + tol * self.model.z0

    def _take_step(self) -> None:
        s = self.sim
        assert s.pending is not None
        s.footprints.append((s.ankle.copy(), s.yaw))
        s.footprints = s.footprints[-12:]
        s.ankle = s.pending
        s.pending = None
        yaw_request, s.pending_yaw = s.pending_yaw, None
        s.t_step = s.t
        s.stance += 1
        foot = self.model.foot_or_none
        if yaw_request is not None and foot is not None:
            s.yaw = yaw_request
        elif foot is not None and self.options.optimal_yaw:
            d = self.effective_icp() - s.ankle
            if float(np.linalg.norm(d)) > 1e-12:
                s.yaw = float(foot.optimal_yaw(math.atan2(d[1], d[0])))
        s.cop = s.ankle.copy()
        self.message = f"Step {s.stance - 1} taken at ({s.ankle[0]:.3f}, {s.ankle[1]:.3f}), t = {s.t:.3f} s."
        self._apply_optimal_cop()

    def advance(self, dt: float) -> None:
        """Advance the simulation by ``dt`` seconds of model time, exactly (events in order)."""
        if dt < 0 or not math.isfinite(dt):
            raise InvalidParameterError("dt", f"dt must be a finite time >= 0 s (got {dt})")
        s = self.sim
        t_end = s.t + dt
        for _ in range(64):  # events per frame are few (a step, two lunge switches)
            if self.options.auto_capture:
                self._controller()
                self._snap_captured()
            if s.pending is not None and self.step_allowed():
                self._take_step()
                continue
            events = [t_end]
            if s.pending is not None:
                events.append(s.t_step + self.model.dt_step)
            if self.options.auto_capture:
                events.append(s.t_step + self.model.dt_step)
            lg = s.lunge
            if lg.status == "in_progress":
                _, dur = self.model._lunge_profile(lg)
                assert lg.start_time is not None
                events += [lg.start_time + dur, lg.start_time + 2 * dur]
            te = min(e for e in events if e > s.t + EPS_T) if any(e > s.t + EPS_T for e in events) else t_end
            te = min(te, t_end)
            cmp = self.cmp()
            if te > s.t:
                com, vel = com_evolution(s.com, s.vel, cmp, te - s.t, self.omega0)
                s.com, s.vel = np.asarray(com), np.asarray(vel)
                s.t = te
            if lg.status == "in_progress":
                _, dur = self.model._lunge_profile(lg)
                assert lg.start_time is not None
                if s.t >= lg.start_time + 2 * dur - EPS_T:
                    s.lunge = Lunge.used()
            if s.t >= t_end - EPS_T:
                break
        s.t = max(s.t, t_end)
        s.trail.append((float(s.com[0]), float(s.com[1])))
        if len(s.trail) > TRAIL_MAX:
            del s.trail[: len(s.trail) - TRAIL_MAX]
        if float(np.linalg.norm(s.com - s.ankle)) > 3.0 * (self.model.l_max + self.model.z0):
            s.fell = True

    # ------------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """Model, parameters, state, footholds and options as JSON-ready data."""
        return {"model": self.kind, "params": self.params.to_dict(), "state": self.state().to_dict(),
                "footholds": [p.tolist() for p in self.footholds],
                "options": {k: v for k, v in asdict(self.options).items()}}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2)

    def load_dict(self, data: Any) -> None:
        """Load what :meth:`to_dict` wrote (or just a state); raises typed errors, leaves self unchanged on error."""
        if not isinstance(data, dict):
            raise InvalidTypeError("state file", f"a state file must hold a JSON object (got {type(data).__name__})")
        if "state" not in data and "com" in data:
            data = {"state": data}
        unknown = set(data) - {"model", "params", "state", "footholds", "options"}
        if unknown:
            raise InvalidParameterError("state file", f"unknown keys {sorted(unknown)}; allowed: model, params, state, footholds, options")
        kind = data.get("model", self.kind)
        flags_of_kind(kind)
        params = Parameters.from_dict(data["params"], base=self.params) if "params" in data else self.params
        model = params.build(kind)
        st = State.from_dict(data["state"]) if "state" in data else self.state()
        stones = [stone_polygon(p) for p in data.get("footholds", [])] if "footholds" in data else self.footholds
        opts = self.options
        if "options" in data:
            o = data["options"]
            if not isinstance(o, dict):
                raise InvalidTypeError("options", "options must be an object")
            names = {f.name for f in fields(Options)}
            bad = set(o) - names
            if bad:
                raise InvalidParameterError("options", f"unknown options {sorted(bad)}; allowed: {sorted(names)}")
            opts = replace(opts, **o)
        old = (self.kind, self.params, self.model)
        self.kind, self.params, self.model = kind, params, model
        try:
            st = self._sanitize(st)
            model.check_state(st)
        except Exception:
            self.kind, self.params, self.model = old
            raise
        self.footholds, self.options = stones, opts
        self.initial = st
        self._regions_key = None
        self.reset()

    def to_query(self) -> dict[str, str]:
        """URL query parameters that reproduce this view (model, parameters, state, footholds)."""
        q: dict[str, str] = {"model": self.kind, "preset": self.params.preset}
        ref = Parameters.from_preset(self.params.preset)
        for f in fields(Parameters):
            if f.name == "preset":
                continue
            val = getattr(self.params, f.name)
            if val != getattr(ref, f.name):
                q[f.name] = str(val).lower() if isinstance(val, bool) else repr(float(val))
        q["state"] = json.dumps(_compact_state(self.state()), separators=(",", ":"))
        if self.footholds:
            q["footholds"] = json.dumps([np.round(p, 6).tolist() for p in self.footholds], separators=(",", ":"))
        return q

    @classmethod
    def from_query(cls, query: Mapping[str, Any]) -> Explorer:
        """Explorer from URL query parameters; raises typed errors naming the bad parameter."""
        q = {k: (v[0] if isinstance(v, (list, tuple)) and v else v) for k, v in query.items()}
        q = {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in q.items()}
        allowed = {"model", "state", "footholds"} | {f.name for f in fields(Parameters)}
        unknown = set(q) - allowed
        if unknown:
            raise InvalidParameterError("url", f"unknown URL parameters {sorted(unknown)}; allowed: {sorted(allowed)}")
        kind = q.pop("model", "reaction_mass")
        flags_of_kind(kind)
        state_txt = q.pop("state", None)
        stones_txt = q.pop("footholds", None)
        params = Parameters.from_dict(q)
        state = None
        if state_txt is not None:
            try:
                data = json.loads(state_txt)
            except json.JSONDecodeError as exc:
                raise InvalidParameterError("state", f"URL parameter 'state' is not valid JSON ({exc.msg} at position {exc.pos})") from None
            state = State.from_dict(data)
        ex = cls(params, kind, state)
        if stones_txt is not None:
            try:
                stones = json.loads(stones_txt)
            except json.JSONDecodeError as exc:
                raise InvalidParameterError("footholds", f"URL parameter 'footholds' is not valid JSON ({exc.msg})") from None
            if not isinstance(stones, list):
                raise InvalidTypeError("footholds", "footholds must be a list of polygons [[x, y], ...] in m")
            for p in stones:
                ex.add_foothold(p)
        return ex


def stone_polygon(points: Any) -> np.ndarray:
    """A stepping stone: the convex hull (CCW, (n, 2), m) of ``points``; typed errors on bad input."""
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameterError("footholds", "a stepping stone must be a list of [x, y] vertices in m") from None
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise InvalidParameterError("footholds", f"a stepping stone needs at least 3 vertices [x, y] in m (got shape {pts.shape})")
    if not np.all(np.isfinite(pts)):
        raise InvalidParameterError("footholds", "stepping-stone vertices must be finite numbers (m)")
    from shapely.geometry import MultiPoint

    hull = MultiPoint([tuple(p) for p in pts]).convex_hull
    if hull.geom_type != "Polygon" or hull.area <= 0:
        raise InvalidParameterError("footholds", "a stepping stone must have a non-zero area")
    ring = np.asarray(hull.exterior.coords)[:-1]
    if hull.exterior.is_ccw is False:
        ring = ring[::-1]
    return np.ascontiguousarray(ring)


def _compact_state(s: State) -> dict[str, Any]:
    d = s.to_dict()
    out: dict[str, Any] = {k: d[k] for k in ("com", "com_velocity", "ankle", "foot_yaw", "time_since_step")}
    out = {k: (np.round(np.asarray(v), 9).tolist()) for k, v in out.items()}
    if d["cop"] is not None:
        out["cop"] = np.round(np.asarray(d["cop"]), 9).tolist()
    if s.lunge.status != "available":
        out["lunge"] = {k: v for k, v in s.lunge.to_dict().items() if v is not None}
        out["time"] = round(float(s.time), 9)
    return out


def _in_polygon(p: np.ndarray, poly: np.ndarray) -> bool:
    e = np.roll(poly, -1, axis=0) - poly
    rel = p - poly
    return bool(np.all(e[:, 0] * rel[:, 1] - e[:, 1] * rel[:, 0] >= -1e-12))

"""Bad input raises typed errors naming the parameter and the constraint (developer guide; errors.py).

One test per bad-input case. Each asserts the exact exception class, that it is a
``CapturabilityError`` and a ``ValueError`` or ``TypeError``, the ``parameter`` attribute, and
that the message names the parameter and the broken constraint.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import capturability as cap
from capturability import dynamics as dyn
from capturability import presets
from capturability.errors import (
    CapturabilityError,
    InvalidParameterError,
    InvalidTypeError,
    LungeConstraintError,
    NonConvexFootError,
    NonFiniteError,
    ShapeError,
)

FOOT = presets.anthropomorphic_foot()
RM_KW: dict[str, Any] = dict(z0=0.95, l_max=0.7, dt_step=0.3, foot=FOOT, mass=70.0, inertia=8.0, theta_max=0.5,
                             tau_hip_max=100.0, allow_long_lunge=True)
SQUARE = [(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)]
RM = presets.anthropomorphic()
STILL = dict(com=(0.0, 0.0), com_velocity=(0.0, 0.0))


def check(fn: Callable[[], Any], cls: type[Exception], parameter: str, *fragments: str) -> str:
    """Call ``fn``; assert it raises exactly ``cls`` (a CapturabilityError and ValueError/TypeError) whose
    ``parameter`` is ``parameter`` and whose message names it and contains every fragment."""
    with pytest.raises(CapturabilityError) as info:
        fn()
    exc = info.value
    assert type(exc) is cls, f"expected {cls.__name__}, got {type(exc).__name__}: {exc}"
    assert isinstance(exc, (ValueError, TypeError))
    base = TypeError if issubclass(cls, InvalidTypeError) else ValueError
    assert isinstance(exc, base)
    assert getattr(exc, "parameter", None) == parameter
    msg = str(exc)
    assert parameter in msg, msg
    for frag in fragments:
        assert frag in msg, f"{frag!r} not in {msg!r}"
    return msg


# ---------------------------------------------------------------------------- NaN / inf

RM_SCALARS = ("z0", "l_max", "dt_step", "g", "mass", "inertia", "theta_max", "tau_hip_max")


@pytest.mark.parametrize("name", RM_SCALARS)
def test_nan_model_scalar(name: str) -> None:
    check(lambda: cap.LIPMReactionMass(**{**RM_KW, name: float("nan")}), NonFiniteError, name, "must be finite", "nan")


@pytest.mark.parametrize("name", RM_SCALARS)
def test_inf_model_scalar(name: str) -> None:
    check(lambda: cap.LIPMReactionMass(**{**RM_KW, name: math.inf}), NonFiniteError, name, "must be finite", "inf")


@pytest.mark.parametrize("name", ("z0", "l_max", "dt_step", "g", "mass"))
def test_nan_point_foot_scalar(name: str) -> None:
    kw: dict[str, Any] = {"z0": 1.0, "l_max": 1.0, "dt_step": 1.0, name: float("nan")}
    check(lambda: cap.LIPMPointFoot(**kw), NonFiniteError, name, "must be finite")


@pytest.mark.parametrize("field", ("com", "com_velocity", "ankle", "cop"))
def test_nan_in_state_vector(field: str) -> None:
    check(lambda: cap.State(**{**STILL, field: (0.0, float("nan"))}), NonFiniteError, field, "must be finite")


@pytest.mark.parametrize("field", ("com", "com_velocity", "ankle", "cop"))
def test_inf_in_state_vector(field: str) -> None:
    check(lambda: cap.State(**{**STILL, field: (-math.inf, 0.0)}), NonFiniteError, field, "must be finite")


def test_nan_in_state_batch() -> None:
    com = np.zeros((5, 2))
    com[3, 1] = np.nan
    check(lambda: cap.State(com=com, com_velocity=(0.0, 0.0)), NonFiniteError, "com", "must be finite")


@pytest.mark.parametrize("field", ("foot_yaw", "time_since_step"))
def test_nan_in_state_scalar_field(field: str) -> None:
    check(lambda: cap.State(**STILL, **{field: float("nan")}), NonFiniteError, field, "must be finite")


def test_inf_state_time() -> None:
    check(lambda: cap.State(**STILL, time=math.inf), NonFiniteError, "time", "must be finite")


def test_nan_foot_vertex() -> None:
    verts = [list(p) for p in SQUARE]
    verts[2][0] = float("nan")
    check(lambda: cap.Foot(verts), NonFiniteError, "vertices", "must be finite")


def test_inf_foot_vertex() -> None:
    verts = [list(p) for p in SQUARE]
    verts[1][1] = -math.inf
    check(lambda: cap.Foot(verts), NonFiniteError, "vertices", "must be finite")


def test_nan_foot_vertex_through_model() -> None:
    verts = [list(p) for p in SQUARE]
    verts[0][0] = float("nan")
    check(lambda: cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0, foot=verts), NonFiniteError, "foot", "vertices must be finite")


def test_nan_lunge_start_time() -> None:
    check(lambda: cap.Lunge.in_progress(float("nan"), 0.0), NonFiniteError, "lunge.start_time", "must be finite")


def test_inf_lunge_direction() -> None:
    check(lambda: cap.Lunge.in_progress(0.0, math.inf), NonFiniteError, "lunge.direction", "must be finite")


def test_nan_omega0_in_dynamics() -> None:
    check(lambda: cap.instantaneous_capture_point((0, 0), (1, 0), float("nan")), NonFiniteError, "omega0", "must be finite")


# ---------------------------------------------------------------------------- non-positive parameters

@pytest.mark.parametrize("name", RM_SCALARS)
@pytest.mark.parametrize("bad", [0.0, -0.5])
def test_non_positive_model_scalar(name: str, bad: float) -> None:
    check(lambda: cap.LIPMReactionMass(**{**RM_KW, name: bad}), InvalidParameterError, name, "must be > 0", str(bad))


@pytest.mark.parametrize("name", ("z0", "l_max", "dt_step", "g"))
def test_non_positive_point_foot_scalar(name: str) -> None:
    kw: dict[str, Any] = {"z0": 1.0, "l_max": 1.0, "dt_step": 1.0, name: -1.0}
    check(lambda: cap.LIPMPointFoot(**kw), InvalidParameterError, name, "must be > 0")


def test_non_positive_point_foot_mass() -> None:
    check(lambda: cap.LIPMPointFoot(1.0, 1.0, 1.0, mass=0.0), InvalidParameterError, "mass", "must be > 0")


def test_non_positive_reaction_mass_point_foot_inertia() -> None:
    check(lambda: cap.LIPMReactionMassPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, inertia=-1.0), InvalidParameterError,
          "inertia", "must be > 0")


def test_non_positive_scales() -> None:
    check(lambda: cap.units.Scales(z0=0.0), InvalidParameterError, "z0", "must be > 0")


def test_non_positive_omega0() -> None:
    check(lambda: cap.icp_evolution((0, 0), (0, 0), 1.0, 0.0), InvalidParameterError, "omega0", "must be > 0")


# ---------------------------------------------------------------------------- shapes

def test_com_of_shape_3() -> None:
    check(lambda: cap.State(com=(0.0, 0.0, 0.95), com_velocity=(0.0, 0.0)), ShapeError, "com", "shape (..., 2)", "(3,)")


def test_com_velocity_scalar() -> None:
    check(lambda: cap.State(com=(0.0, 0.0), com_velocity=1.0), ShapeError, "com_velocity", "shape (..., 2)")


def test_non_broadcasting_batches() -> None:
    msg = check(lambda: cap.State(com=np.zeros((3, 2)), com_velocity=np.zeros((4, 2))), ShapeError, "com", "do not broadcast")
    assert "com_velocity(4,)" in msg and "com(3,)" in msg


def test_non_broadcasting_yaw_batch() -> None:
    check(lambda: cap.State(com=np.zeros((3, 2)), com_velocity=(0, 0), foot_yaw=np.zeros(4)), ShapeError, "com",
          "do not broadcast", "foot_yaw(4,)")


def test_foot_vertices_of_shape_3() -> None:
    check(lambda: cap.Foot([(0, 0, 0), (1, 0, 0), (0, 1, 0)]), ShapeError, "vertices", "shape (..., 2)")


def test_icp_non_broadcasting() -> None:
    check(lambda: cap.instantaneous_capture_point(np.zeros((3, 2)), np.zeros((4, 2)), 1.0), ShapeError, "com", "do not broadcast")


def test_icp_evolution_non_broadcasting() -> None:
    check(lambda: cap.icp_evolution(np.zeros((3, 2)), (0, 0), np.zeros(4), 1.0), ShapeError, "r_ic", "do not broadcast", "dt(4,)")


def test_com_evolution_non_broadcasting() -> None:
    check(lambda: cap.com_evolution(np.zeros((3, 2)), np.zeros((3, 2)), (0, 0), np.zeros(4), 1.0), ShapeError, "com",
          "do not broadcast", "dt(4,)")


def test_orbital_energy_non_broadcasting() -> None:
    check(lambda: cap.orbital_energy(np.zeros((3, 2)), np.zeros((4, 2)), (0, 0), 1.0), ShapeError, "com", "do not broadcast")


def test_equivalent_cop_durations_mismatch() -> None:
    check(lambda: cap.equivalent_constant_cop([(0, 0), (1, 0)], [1.0, 2.0, 3.0], 1.0), ShapeError, "durations", "one entry per CoP")


def test_equivalent_cop_zero_total_time() -> None:
    check(lambda: cap.equivalent_constant_cop([(0, 0), (1, 0)], [0.0, 0.0], 1.0), InvalidParameterError, "durations", "positive")


def test_sampled_cop_times_not_increasing() -> None:
    check(lambda: cap.equivalent_constant_cop_sampled([0.0, 1.0, 1.0], [(0, 0), (1, 0), (1, 1)], 1.0), InvalidParameterError,
          "times", "strictly increasing")


# ---------------------------------------------------------------------------- feet

def test_non_convex_foot() -> None:
    """An arrow-shaped (concave) outline."""
    check(lambda: cap.Foot([(-0.1, -0.1), (0.2, -0.1), (0.0, 0.0), (0.2, 0.1), (-0.1, 0.1)]), NonConvexFootError,
          "vertices", "convex polygon", "reflex")


def test_bow_tie_foot() -> None:
    """Symmetric bow-tie: its signed area is zero but the points are not collinear."""
    check(lambda: cap.Foot([(-0.1, -0.1), (0.1, 0.1), (0.1, -0.1), (-0.1, 0.1)]), NonConvexFootError, "vertices",
          "non-self-intersecting")


def test_asymmetric_bow_tie_foot() -> None:
    check(lambda: cap.Foot([(-0.1, -0.1), (0.3, 0.1), (0.3, -0.1), (-0.1, 0.05)]), NonConvexFootError, "vertices", "convex")


def test_pentagram_foot() -> None:
    """Five-pointed star drawn in one stroke: every turn is convex but the edges wind twice."""
    star = [(math.cos(a), math.sin(a)) for a in np.arange(5) * 4 * math.pi / 5]
    check(lambda: cap.Foot(star), NonConvexFootError, "vertices", "non-self-intersecting", "2 times")


def test_collinear_foot() -> None:
    check(lambda: cap.Foot([(-0.1, 0.0), (0.0, 0.0), (0.2, 0.0)]), NonConvexFootError, "vertices", "non-zero area", "collinear")


def test_repeated_vertices_foot() -> None:
    check(lambda: cap.Foot([(0.1, 0.0), (0.1, 0.0), (0.1, 0.0), (-0.1, 0.1)]), NonConvexFootError, "vertices",
          "fewer than 3 distinct points")


def test_two_point_foot() -> None:
    check(lambda: cap.Foot([(-0.1, 0.0), (0.1, 0.0)]), NonConvexFootError, "vertices", "n >= 3")


def test_ankle_outside_its_foot() -> None:
    check(lambda: cap.Foot([(0.1, -0.1), (0.3, -0.1), (0.3, 0.1), (0.1, 0.1)]), NonConvexFootError, "vertices",
          "enclose the ankle")


def test_ankle_outside_foot_through_model() -> None:
    check(lambda: cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0, foot=[(0.1, -0.1), (0.3, -0.1), (0.3, 0.1), (0.1, 0.1)]),
          NonConvexFootError, "foot", "enclose the ankle")


def test_missing_foot() -> None:
    check(lambda: cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0), InvalidParameterError, "foot", "required")


def test_negative_rectangle_front() -> None:
    check(lambda: cap.Foot.rectangle(-0.1, 0.05, 0.1), InvalidParameterError, "front", "must be > 0")


# ---------------------------------------------------------------------------- lunge time constraint

def test_lunge_longer_than_step_time() -> None:
    """2 dt_rm_max = 0.4 s > dt_step = 0.3 s without allow_long_lunge; the message gives the parameter values that
    would satisfy it, and each of them does (checked by building the model)."""
    kw = {**RM_KW, "allow_long_lunge": False}
    msg = check(lambda: cap.LIPMReactionMass(**kw), LungeConstraintError, "tau_hip_max", "dt_step", "0.4 s", "0.3 s",
                "allow_long_lunge")
    fixes = {name: float(val) for name, val in re.findall(r"(tau_hip_max|inertia|theta_max|dt_step) [<>]= ([0-9.]+)", msg)}
    assert set(fixes) == {"tau_hip_max", "inertia", "theta_max", "dt_step"}
    # by hand: 2 sqrt(J theta / tau) <= dt  <=>  tau >= 4 J theta / dt^2, J <= tau dt^2 / (4 theta), ...
    assert fixes["tau_hip_max"] == pytest.approx(4 * 8.0 * 0.5 / 0.3**2, rel=1e-5)
    assert fixes["inertia"] == pytest.approx(100.0 * 0.3**2 / (4 * 0.5), rel=1e-5)
    assert fixes["theta_max"] == pytest.approx(100.0 * 0.3**2 / (4 * 8.0), rel=1e-5)
    assert fixes["dt_step"] == pytest.approx(0.4, rel=1e-5)
    for name, val in fixes.items():
        bump = 1e-5 if name in ("tau_hip_max", "dt_step") else -1e-5  # step past the printed rounding
        m = cap.LIPMReactionMass(**{**kw, name: val * (1 + bump)})
        assert 2 * m.dt_rm_max <= m.dt_step


def test_lunge_longer_than_step_time_point_foot() -> None:
    check(lambda: cap.LIPMReactionMassPointFoot(z0=0.95, l_max=0.7, dt_step=0.3, mass=70.0, inertia=8.0, theta_max=0.5,
                                                tau_hip_max=100.0), LungeConstraintError, "tau_hip_max", "must not exceed")


def test_allow_long_lunge_not_bool() -> None:
    check(lambda: cap.LIPMReactionMass(**{**RM_KW, "allow_long_lunge": "yes"}), InvalidTypeError, "allow_long_lunge",
          "True or False")


# ---------------------------------------------------------------------------- types

@pytest.mark.parametrize("name", RM_SCALARS)
def test_string_model_scalar(name: str) -> None:
    check(lambda: cap.LIPMReactionMass(**{**RM_KW, name: "1.0"}), InvalidTypeError, name, "real number", "str")


def test_none_model_scalar() -> None:
    check(lambda: cap.LIPMPointFoot(z0=None, l_max=1.0, dt_step=1.0), InvalidTypeError, "z0", "real number")  # type: ignore[arg-type]


def test_bool_model_scalar() -> None:
    check(lambda: cap.LIPMPointFoot(z0=1.0, l_max=True, dt_step=1.0), InvalidTypeError, "l_max", "real number", "bool")


def test_string_state_com() -> None:
    check(lambda: cap.State(com=("a", 1.0), com_velocity=(0, 0)), InvalidTypeError, "com", "array of real numbers")


def test_string_state_time() -> None:
    check(lambda: cap.State(**STILL, time="1"), InvalidTypeError, "time", "real number")


def test_string_lunge() -> None:
    check(lambda: cap.State(**STILL, lunge="used"), InvalidTypeError, "lunge", "must be a Lunge")  # type: ignore[arg-type]


def test_string_foot() -> None:
    check(lambda: cap.Foot("abc"), InvalidTypeError, "vertices", "array of real numbers")


def test_string_foot_through_model() -> None:
    check(lambda: cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0, foot="abc"), InvalidTypeError, "foot", "real numbers")


def test_non_state_to_steps_to_capture() -> None:
    check(lambda: RM.steps_to_capture((0.0, 0.0)), InvalidTypeError, "state", "capturability.State")


def test_string_omega0() -> None:
    check(lambda: cap.instantaneous_capture_point((0, 0), (0, 0), "3"), InvalidTypeError, "omega0", "real number")


# ---------------------------------------------------------------------------- state constraints

def test_negative_time_since_step() -> None:
    check(lambda: cap.State(**STILL, time_since_step=-0.1), InvalidParameterError, "time_since_step", ">= 0", "-0.1")


def test_negative_time_since_step_in_batch() -> None:
    check(lambda: cap.State(**STILL, time_since_step=[0.1, 0.0, -1e-3]), InvalidParameterError, "time_since_step", ">= 0")


def test_cop_outside_the_foot() -> None:
    s = cap.State(**STILL, cop=(0.5, 0.0))
    check(lambda: RM.steps_to_capture(s), InvalidParameterError, "cop", "inside the stance foot")


def test_cop_outside_the_rotated_foot() -> None:
    """(0.15, 0) is in the foot at yaw 0 but not at yaw pi/2."""
    assert RM.steps_to_capture(cap.State(**STILL, cop=(0.15, 0.0))) == 0
    s = cap.State(**STILL, cop=(0.15, 0.0), foot_yaw=math.pi / 2)
    check(lambda: RM.is_capturable(s), InvalidParameterError, "cop", "inside the stance foot")


def test_cop_off_a_point_foot() -> None:
    s = cap.State(**STILL, cop=(0.01, 0.0))
    check(lambda: RM.point_foot().steps_to_capture(s), InvalidParameterError, "cop", "point foot")


def test_lunge_torque_above_limit() -> None:
    s = cap.State(**STILL, lunge=cap.Lunge.in_progress(0.0, 0.0, torque=150.0))
    check(lambda: RM.steps_to_capture(s), InvalidParameterError, "lunge.torque", "<= tau_hip_max", "100")


def test_lunge_duration_above_angle_limit() -> None:
    s = cap.State(**STILL, lunge=cap.Lunge.in_progress(0.0, 0.0, duration=0.5))
    check(lambda: RM.steps_to_capture(s), InvalidParameterError, "lunge.duration", "angle limit", "0.2")


def test_negative_lunge_torque() -> None:
    check(lambda: cap.Lunge.in_progress(0.0, 0.0, torque=-1.0), InvalidParameterError, "lunge.torque", "must be > 0")


def test_lunge_in_progress_without_reaction_mass() -> None:
    s = cap.State(**STILL, lunge=cap.Lunge.in_progress(0.0, 0.0))
    check(lambda: RM.without_reaction_mass().steps_to_capture(s), InvalidParameterError, "lunge", "reaction-mass model")


def test_lunge_started_in_the_future() -> None:
    check(lambda: cap.State(**STILL, lunge=cap.Lunge.in_progress(1.0, 0.0), time=0.5), InvalidParameterError,
          "lunge.start_time", "<= time")


def test_unknown_lunge_status() -> None:
    check(lambda: cap.Lunge("spinning"), InvalidParameterError, "lunge.status", "must be one of")  # type: ignore[arg-type]


def test_lunge_in_progress_without_start_time() -> None:
    check(lambda: cap.Lunge("in_progress"), InvalidParameterError, "lunge", "start_time", "direction")


def test_negative_elapsed_lunge_time() -> None:
    check(lambda: dyn.lunge_remaining_effect(-1.0, 0.1, (1.0, 0.0), 1.0), InvalidParameterError, "elapsed", ">= 0")


def test_state_from_dict_unknown_field() -> None:
    check(lambda: cap.State.from_dict({**STILL, "velocity": [1, 0]}), InvalidParameterError, "state", "unknown state fields")


def test_state_from_dict_missing_field() -> None:
    check(lambda: cap.State.from_dict({"com": [0, 0]}), InvalidParameterError, "com_velocity", "required")


# ---------------------------------------------------------------------------- n in capture_limit / is_capturable

@pytest.mark.parametrize("n", [-1, -math.inf])
def test_capture_limit_negative_n(n: float) -> None:
    check(lambda: RM.capture_limit(n), InvalidParameterError, "n", "n must be")


def test_capture_limit_fractional_n() -> None:
    check(lambda: RM.capture_limit(1.5), InvalidParameterError, "n", "non-negative integer or math.inf", "1.5")


def test_capture_limit_nan_n() -> None:
    check(lambda: RM.capture_limit(float("nan")), InvalidParameterError, "n", "non-negative integer")


@pytest.mark.parametrize("n", ["2", None, True, [1]])
def test_capture_limit_n_wrong_type(n: Any) -> None:
    check(lambda: RM.capture_limit(n), InvalidTypeError, "n", "non-negative integer or math.inf")


def test_is_capturable_negative_n() -> None:
    check(lambda: RM.is_capturable(cap.State(**STILL), -1), InvalidParameterError, "n", "non-negative integer")


@pytest.mark.parametrize("n", ["2", None, True])
def test_is_capturable_n_wrong_type(n: Any) -> None:
    check(lambda: RM.is_capturable(cap.State(**STILL), n), InvalidTypeError, "n", "non-negative integer")


def test_capture_limits_negative_n_max() -> None:
    check(lambda: RM.capture_limits(-1), InvalidParameterError, "n_max", "integer >= 0")


def test_capture_limits_string_n_max() -> None:
    check(lambda: RM.capture_limits("4"), InvalidTypeError, "n_max", "integer >= 0")  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- not capturable is a result

def test_not_capturable_is_a_result_not_an_error() -> None:
    far = cap.State(com=(0.0, 0.0), com_velocity=(20.0, 0.0))
    assert RM.steps_to_capture(far) is None
    assert RM.is_capturable(far) is False


def test_paper_recursion_rejects_bad_n() -> None:
    import capturability as cap
    from capturability.errors import CapturabilityError, InvalidParameterError, InvalidTypeError

    m = cap.presets.anthropomorphic()
    with pytest.raises(InvalidParameterError, match="n must be an integer") as exc:
        m.paper_recursion(-1)
    assert isinstance(exc.value, CapturabilityError) and isinstance(exc.value, ValueError)
    with pytest.raises(InvalidTypeError, match="n must be a non-negative integer"):
        m.paper_recursion(2.5)  # type: ignore[arg-type]

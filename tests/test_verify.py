"""The closed forms of models.py against the independent numerical verifier (capturability.verify).

Tolerances: capture limits agree to 1e-6 * z0 (absolute, metres; measured ~1e-10); general
states and capture points are compared by the sign of the verifier's slack, skipping a band
of 1e-3 * z0 around every threshold (either method's), where two exact computations may
legitimately round differently.
"""

from __future__ import annotations

import math
import sys
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from tests.conftest import boundary_slack, just_stepped_state, paper_figures_model

import capturability as cap
from capturability import presets, verify
from capturability.errors import CapturabilityError, InvalidParameterError, InvalidTypeError, SolverError

TOL_LIMIT = 1e-6  # x z0, metres
BAND = 1e-3  # x z0, metres


def _four(rm: Any) -> list[cap.GaitModel]:
    return [rm.point_foot(), rm.without_reaction_mass(), rm, rm.reaction_mass_point_foot()]


def _dimensionless_rm() -> cap.LIPMReactionMass:
    """z0 = g = m = 1, an irregular pentagon foot, and a lunge that outlasts two steps (2*dt_rm = 1.73 > 2*dt_step)."""
    foot = cap.Foot([(-0.06, -0.05), (0.2, -0.07), (0.26, 0.0), (0.15, 0.08), (-0.06, 0.05)])
    return cap.LIPMReactionMass(z0=1.0, l_max=0.9, dt_step=0.6, g=1.0, foot=foot, mass=1.0, inertia=0.5,
                                theta_max=0.3, tau_hip_max=0.2, allow_long_lunge=True)


def _short_lunge_rm() -> cap.LIPMReactionMass:
    """Appendix B with tau_hip_max = 400 N m: 2*dt_rm_max = 0.2 s < dt_step = 0.3 s (the paper's assumption)."""
    rm = replace(presets.anthropomorphic(), tau_hip_max=400.0, allow_long_lunge=False)
    assert 2 * rm.dt_rm_max < rm.dt_step
    return rm


PARAMETER_SETS = {
    "appendix_b": presets.anthropomorphic,
    "figures": paper_figures_model,
    "dimensionless": _dimensionless_rm,
    "short_lunge": _short_lunge_rm,
}


@pytest.mark.parametrize("set_name", list(PARAMETER_SETS))
@pytest.mark.parametrize("index", range(4), ids=["point_foot", "finite_foot", "reaction_mass", "rm_point_foot"])
def test_numerical_capture_limit_equals_closed_form(set_name: str, index: int) -> None:
    """One SOCP per (model, n) reproduces d_n of eq. (16), (26a), (41), (44), (45) for n = 0..4 to 1e-6 z0."""
    m = _four(PARAMETER_SETS[set_name]())[index]
    errs = [abs(verify.capture_limit(m, n) - m.capture_limit(n)) for n in range(5)]
    assert max(errs) <= TOL_LIMIT * m.z0, errs


def test_capture_limit_is_unit_consistent() -> None:
    """The dimensionless model's limit times z0 is the SI limit (1e-9 relative)."""
    m = presets.anthropomorphic()
    for n in (0, 2):
        assert verify.capture_limit(m.dimensionless(), n) * m.z0 == pytest.approx(verify.capture_limit(m, n), rel=1e-9)


@pytest.mark.parametrize("set_name", ["appendix_b", "dimensionless", "short_lunge"])
def test_later_steps_and_weaker_or_later_lunges_do_not_help(set_name: str) -> None:
    """Delaying steps or the lunge, or a weaker lunge with longer bangs (eq. 32), never raises the limit,
    and strictly delayed steps strictly lower it (Sec. 5.6.2: step as soon as possible; eq. 40)."""
    rm = PARAMETER_SETS[set_name]()
    rng = np.random.default_rng(3)
    for m in (rm, rm.without_reaction_mass()):
        for n in (1, 2, 3):
            base = verify.capture_limit(m, n)
            per_step = rng.uniform(0.0, 0.5 * m.dt_step, size=n)
            tried = verify.capture_limit(m, n, step_delays=[0.0, 0.02, 0.1, per_step],
                                         lunge_delays=[0.0, 0.03, 0.12], lunge_torque_fractions=[1.0, 0.9, 0.5, 0.2])
            assert tried <= base + 1e-9 * m.z0
            assert tried >= base - 1e-9 * m.z0  # the earliest timing is among those tried
            late = verify.capture_limit(m, n, step_delays=[0.1 * m.dt_step])
            assert late < base - 1e-4 * m.z0


@pytest.mark.parametrize("set_name", ["appendix_b", "dimensionless", "short_lunge"])
def test_literal_eq_45a_disagrees_with_numerical_optimum(set_name: str) -> None:
    """(45a) read literally compounds the lunge margin and overestimates d_n for n >= 1 (by > 1e-3 z0 here);
    the corrected recursion (d_{N-1} of eq. 26a) agrees to 1e-6 z0."""
    for m in (PARAMETER_SETS[set_name](), PARAMETER_SETS[set_name]().reaction_mass_point_foot()):
        for n in range(5):
            num = verify.capture_limit(m, n)
            assert abs(m.paper_recursion(n) - num) <= TOL_LIMIT * m.z0
            literal = m.paper_recursion(n, literal_45a=True)
            if n == 0:
                assert abs(literal - num) <= TOL_LIMIT * m.z0
            else:
                assert literal - num > 1e-3 * m.z0


@pytest.mark.parametrize("set_name", ["appendix_b", "dimensionless"])
@pytest.mark.parametrize("index", range(4), ids=["point_foot", "finite_foot", "reaction_mass", "rm_point_foot"])
def test_optimal_inputs_simulate_to_a_capture(set_name: str, index: int) -> None:
    """Replay the program's optimal inputs with the forward ICP solution (dynamics.icp_evolution, eq. 22/36):
    the ICP ends within r_max of the last foothold, every input is allowable (CoP in the foot placed with
    some yaw, steps <= l_max, bang-bang lunge with |offset| <= tau_max/(m g) and equal opposite bangs);
    tolerance 1e-7 z0."""
    m = _four(PARAMETER_SETS[set_name]())[index]
    tol = 1e-7 * m.z0
    for n in (0, 2, 3):
        sol = verify.capture_limit_solution(m, n)
        assert sol.distance == pytest.approx(m.capture_limit(n), abs=TOL_LIMIT * m.z0)
        xi = np.array([sol.distance, 0.0])
        for k in range(len(sol.stance)):
            xi = cap.icp_evolution(xi, sol.cops[k] + sol.cmp_offsets[k], sol.times[k + 1] - sol.times[k], m.omega0)
        last = sol.footholds[-1] if n else np.zeros(2)
        if n == 0 and m.has_foot:
            assert m.foot.contains(cap.foot.rotation(-sol.foot_yaw) @ xi, tol=1e-7)
        else:
            assert np.linalg.norm(xi - last) <= m.r_max + tol
        ankles = np.vstack([np.zeros((1, 2)), sol.footholds])
        assert np.all(np.linalg.norm(np.diff(ankles, axis=0), axis=1) <= m.l_max + tol)
        if m.has_reaction_mass:  # Sec. 7.2: +o for dt_rm_max, then -o for dt_rm_max, |o| <= tau_max/(m g), eq. (30b)
            o = sol.cmp_offsets[0]
            assert np.linalg.norm(o) <= m.tau_hip_max / (m.mass * m.g) + tol
            mid = 0.5 * (sol.times[1:] + sol.times[:-1])
            bang = np.where(mid < m.dt_rm_max, 1.0, np.where(mid < 2 * m.dt_rm_max, -1.0, 0.0))
            assert np.allclose(sol.cmp_offsets, bang[:, None] * o, atol=tol)
            assert sol.times[-1] >= 2 * m.dt_rm_max - tol
        else:
            assert not np.any(sol.cmp_offsets)
        for i in range(n + 1):  # each stance's CoPs in one foot: its equivalent constant CoP (eq. 23-25) suffices
            ks = np.flatnonzero(sol.stance == i)
            if not len(ks):
                continue
            ankle = ankles[i]
            rel = sol.cops[ks] - ankle
            if not m.has_foot:
                assert np.all(np.linalg.norm(rel, axis=1) <= tol)
            elif i == 0:
                assert np.all(m.foot.contains(rel @ cap.foot.rotation(sol.foot_yaw), tol=1e-7))
            else:
                eq = cap.equivalent_constant_cop(sol.cops[ks], np.diff(sol.times)[ks], m.omega0) - ankle
                yaw = m.foot.optimal_yaw(math.atan2(eq[1], eq[0]))
                assert m.foot.contains(cap.foot.rotation(yaw).T @ eq, tol=1e-7)


def test_just_stepped_states_around_d_n() -> None:
    """The general-state program brackets d_n: capturable at d_n - 1e-3 z0, not at d_n + 1e-3 z0."""
    for m in _four(presets.anthropomorphic()):
        for n in (0, 1, 3):
            d = m.capture_limit(n)
            inside = just_stepped_state(m, max(d - BAND * m.z0, 0.0), 0.7)
            outside = just_stepped_state(m, d + BAND * m.z0, 0.7)
            assert verify.is_n_step_capturable(m, inside, n)
            assert not verify.is_n_step_capturable(m, outside, n)
    batch = cap.State(com=[(0.0, 0.0), (0.0, 0.0)], com_velocity=[(0.1, 0.0), (3.0, 0.0)])
    assert verify.is_n_step_capturable(m, batch, 2).tolist() == [True, False]


def _random_state(m: cap.GaitModel, rng: np.random.Generator) -> cap.State:
    """Mid-swing or step allowed, random yaw, ICP up to l_max + d_inf from the ankle, any lunge status."""
    r = rng.uniform(0.0, m.l_max + m.capture_limit(math.inf))
    xi = r * np.array([math.cos(a := rng.uniform(-math.pi, math.pi)), math.sin(a)])
    ankle = rng.uniform(-0.5, 0.5, size=2) * m.z0
    com = ankle + rng.normal(size=2) * 0.1 * m.z0
    time = 1.0
    lunge = cap.Lunge.available()
    if m.has_reaction_mass:
        kind = rng.integers(3)
        if kind == 1:
            lunge = cap.Lunge.used()
        elif kind == 2:
            torque = rng.uniform(0.3, 1.0) * m.tau_hip_max
            duration = rng.uniform(0.5, 1.0) * math.sqrt(m.inertia * m.theta_max / torque)  # eq. (32)
            lunge = cap.Lunge.in_progress(start_time=time - rng.uniform(0.0, 2.0 * duration),
                                          direction=rng.uniform(-math.pi, math.pi), torque=torque, duration=duration)
    return cap.State(com=com, com_velocity=(ankle + xi - com) * m.omega0, ankle=ankle,
                     foot_yaw=rng.uniform(-math.pi, math.pi), time_since_step=rng.uniform(0.0, 1.5 * m.dt_step),
                     lunge=lunge, time=time)


@pytest.mark.parametrize("set_name", ["appendix_b", "figures", "dimensionless"])
@pytest.mark.parametrize("index", range(4), ids=["point_foot", "finite_foot", "reaction_mass", "rm_point_foot"])
def test_general_states_match_steps_to_capture(set_name: str, index: int) -> None:
    """steps_to_capture (wedge theory) against the SOCP with the first step time searched numerically."""
    m = _four(PARAMETER_SETS[set_name]())[index]
    rng = np.random.default_rng(100 + index)
    band = BAND * m.z0
    checked = 0
    for _ in range(7):
        s = _random_state(m, rng)
        if boundary_slack(m, s) < band:
            continue
        n_cf = m.steps_to_capture(s)
        if n_cf is None:
            margin = verify.capturability_margin(m, s, 4)
            if abs(margin) < band:
                continue
            assert margin < 0
            assert not verify.is_n_step_capturable(m, s, 4)
        else:
            margin = verify.capturability_margin(m, s, n_cf, early_exit=band)
            below = verify.capturability_margin(m, s, n_cf - 1) if n_cf >= 1 else -math.inf
            if abs(margin) < band or abs(below) < band:
                continue
            assert margin > 0
            assert below < 0
            assert verify.is_n_step_capturable(m, s, n_cf)
        checked += 1
    assert checked >= 5


@pytest.mark.parametrize("index", range(4), ids=["point_foot", "finite_foot", "reaction_mass", "rm_point_foot"])
def test_capture_point_margin_matches_full_program(index: int) -> None:
    """Membership of a step location (min over step time of a point-to-set distance vs d_{N-1}) agrees with
    the SOCP with the first foothold fixed, which simulates the whole hybrid dynamics after the step."""
    m = _four(presets.anthropomorphic())[index]
    rng = np.random.default_rng(7 + index)
    band = BAND * m.z0
    agree = 0
    for _ in range(2):
        s = _random_state(m, rng).replace(time_since_step=rng.uniform(0.0, m.dt_step))
        pts = np.asarray(s.ankle) + rng.uniform(-1.1, 1.1, size=(4, 2)) * m.l_max
        for n in (1, 2):
            margins = verify.capture_point_margin(m, s, pts, n)
            flags = verify.is_capture_point(m, s, pts, n)
            assert np.array_equal(flags, margins >= -1e-9 * m.z0)
            for p, g in zip(pts, margins, strict=True):
                if abs(g) < band:
                    continue
                f = verify.first_step_margin(m, s, p, n)
                if abs(f) < band:
                    continue
                assert (g > 0) == (f > 0), (p, n, g, f)
                agree += 1
    assert agree >= 8


def test_capture_point_examples() -> None:
    """Point foot, CoM at rest 0.3 m ahead of the ankle: the ICP only moves away, reaching
    0.3 e^{omega0 dt_s} = 0.787 m > l_max at the earliest step (hand calculation, eq. 13), so the
    margin at s = 0.5 m is min(l_max - 0.5, d_{n-1} - (0.787 - 0.5)) (1e-7 m)."""
    m = presets.anthropomorphic().point_foot()
    s = cap.State(com=(0.3, 0.0), com_velocity=(0.0, 0.0))
    reach = 0.3 * math.exp(m.omega0 * m.dt_step)
    assert verify.capture_point_margin(m, s, (0.5, 0.0), 1) == pytest.approx(0.5 - reach, abs=1e-7)
    assert verify.capture_point_margin(m, s, (0.5, 0.0), 2) == pytest.approx(m.capture_limit(1) - (reach - 0.5), abs=1e-7)
    assert verify.capture_point_margin(m, s, (0.69, 0.0), 2) == pytest.approx(0.01, abs=1e-7)  # l_max binds
    assert not verify.is_capture_point(m, s, (0.5, 0.0), 2)
    assert verify.is_capture_point(m, s, (0.69, 0.0), 2)
    assert not verify.is_capture_point(m, s, (0.75, 0.0), 3)  # beyond l_max
    assert verify.is_capture_point(m, s, [(0.69, 0.0), (0.5, 0.0)], 3).tolist() == [True, True]


def test_bad_input_raises_typed_errors() -> None:
    m = presets.anthropomorphic()
    with pytest.raises(InvalidParameterError, match="n must be"):
        verify.capture_limit(m, -1)
    with pytest.raises(InvalidTypeError, match="model"):
        verify.capture_limit("model", 1)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="step_delays"):
        verify.capture_limit(m, 2, step_delays=[[-0.1, 0.0]])
    with pytest.raises(InvalidParameterError, match="lunge_torque_fractions"):
        verify.capture_limit(m, 1, lunge_torque_fractions=[1.5])
    with pytest.raises(InvalidParameterError, match="n must be"):
        verify.capture_point_margin(m, cap.State(com=(0, 0), com_velocity=(0, 0)), (0.1, 0.0), 0)


def test_solver_failure_is_chained(monkeypatch: pytest.MonkeyPatch) -> None:
    import cvxpy as cp

    def boom(self: Any, *args: Any, **kwargs: Any) -> None:
        raise cp.error.SolverError("simulated backend failure")

    monkeypatch.setattr(cp.Problem, "solve", boom)
    with pytest.raises(SolverError, match="Clarabel") as info:
        verify.capture_limit(presets.anthropomorphic(), 1)
    assert isinstance(info.value.__cause__, cp.error.SolverError)


def test_missing_cvxpy_gives_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "cvxpy", None)
    with pytest.raises(CapturabilityError, match="cvxpy"):
        verify.capture_limit(presets.anthropomorphic(), 1)

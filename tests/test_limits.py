"""Capture limits d_N and d_inf (eq. 16-17, 26, 41, 44, 45, 47) against the paper and hand calculations."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from scipy.optimize import brentq
from tests.conftest import MODEL_NAMES, anthropomorphic_models

import capturability as cap
from capturability import presets

# Appendix B, Table 2
L_MAX, DT_S, R_MAX, Z0, THETA, J, MASS, TAU, G = 0.7, 0.3, 0.2, 0.95, 0.5, 8.0, 70.0, 100.0, 9.81


# ---------------------------------------------------------------------------- Sec. 8 numbers

@pytest.mark.parametrize("name, paper", [("point_foot", 0.431), ("finite_foot", 0.631), ("reaction_mass", 0.664)])
def test_appendix_b_d_inf_matches_section_8(name: str, paper: float) -> None:
    """Sec. 8: d_inf = 0.431, 0.631, 0.664 m; the paper rounds to 1 mm, so |error| <= 5e-4 m."""
    m = anthropomorphic_models()[name]
    assert abs(m.capture_limit(math.inf) - paper) <= 5e-4


def test_anthropomorphic_preset_has_table_2_parameters() -> None:
    m = presets.anthropomorphic()
    assert (m.l_max, m.dt_step, m.z0, m.theta_max, m.inertia, m.mass, m.tau_hip_max, m.g) == (
        L_MAX, DT_S, Z0, THETA, J, MASS, TAU, G)
    assert m.r_max == pytest.approx(R_MAX, abs=1e-15)


def test_eq_47_by_hand_equals_reaction_mass_d_inf() -> None:
    """eq. (47), evaluated by hand in SI units, equals the model's d_inf (1e-12 m)."""
    w = math.sqrt(G / Z0)
    dt_rm = math.sqrt(J * THETA / TAU)  # eq. (32)
    e = math.exp(-w * DT_S)
    d47 = L_MAX * e / (1 - e) + R_MAX + TAU / (MASS * w**2 * Z0) * (1 - 2 * math.exp(-w * dt_rm) + math.exp(-2 * w * dt_rm))
    m = presets.anthropomorphic()
    assert m.capture_limit(math.inf) == pytest.approx(d47, abs=1e-12)
    assert m.capture_limit_inf() == pytest.approx(d47, abs=1e-12)
    # the three brackets of (47) are the three models of Sec. 5, 6, 7
    ms = anthropomorphic_models()
    assert ms["point_foot"].capture_limit(math.inf) == pytest.approx(L_MAX * e / (1 - e), abs=1e-12)
    assert ms["finite_foot"].capture_limit(math.inf) == pytest.approx(L_MAX * e / (1 - e) + R_MAX, abs=1e-12)


# ---------------------------------------------------------------------------- unit point-foot model

def _hand_recursion_16(n: int, l_max: float, ratio: float) -> list[float]:
    """d_0 .. d_n of eq. (16) by hand: d_N = (d_{N-1} + l_max) e^{-dt_s'}, d_0 = 0."""
    d = [0.0]
    for _ in range(n):
        d.append((d[-1] + l_max) * ratio)
    return d


def test_point_foot_unit_parameters_reference_values() -> None:
    """z0 = g = dt_step = l_max = 1: d_1..d_4 = 0.3679, 0.5032, 0.5530, 0.5713, d_inf = 0.5820 (4 d.p., 5e-5)."""
    m = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
    ref = [0.3679, 0.5032, 0.5530, 0.5713]
    hand = _hand_recursion_16(4, 1.0, math.exp(-1.0))
    d_inf_hand = math.exp(-1.0) / (1 - math.exp(-1.0))  # eq. (17b)
    for n, r in enumerate(ref, start=1):
        assert abs(hand[n] - r) <= 5e-5  # the hand computation reproduces the rounded values
        assert m.capture_limit(n) == pytest.approx(hand[n], abs=1e-14)
        assert abs(m.capture_limit(n) - r) <= 5e-5
    assert abs(d_inf_hand - 0.5820) <= 5e-5
    assert abs(m.capture_limit(math.inf) - 0.5820) <= 5e-5
    assert m.capture_limit(math.inf) == pytest.approx(d_inf_hand, abs=1e-14)
    assert m.capture_limit(0) == 0.0


def test_capture_limits_result_matches_capture_limit(model: cap.GaitModel) -> None:
    res = model.capture_limits(6)
    assert len(res.d_n) == 7
    for n, d in enumerate(res.d_n):
        assert d == pytest.approx(model.capture_limit(n), abs=1e-15)
    assert res.d_inf == pytest.approx(model.capture_limit(math.inf), abs=1e-15)
    # strictly increasing towards d_inf (geometric series, Sec. 5.6.2)
    assert all(a < b for a, b in zip(res.d_n, res.d_n[1:], strict=False))
    assert res.d_n[-1] < res.d_inf
    assert res.to_dict()["d_inf"] == res.d_inf


def test_capture_limit_accepts_float_integer_and_numpy_integer(model: cap.GaitModel) -> None:
    import numpy as np

    assert model.capture_limit(3.0) == model.capture_limit(3) == model.capture_limit(np.int64(3))
    assert model.capture_limit(float("inf")) == model.capture_limit_inf()


# ---------------------------------------------------------------------------- recursions converge

def _iterate(recursion: object, d0: float, n: int = 200) -> float:
    d = d0
    for _ in range(n):
        d = recursion(d)  # type: ignore[operator]
    return d


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_recursions_converge_to_their_closed_form_limits(name: str) -> None:
    """(16) -> (17b), (26a) -> (26b), corrected (45a) -> (45b), in dimensionless units, 200 iterations, 1e-12."""
    m = anthropomorphic_models()[name].dimensionless()
    e = math.exp(-m.dt_step)  # e^{-dt_s'}
    lm, r, dl = m.l_max, m.r_max, m.lunge_offset_max
    if name == "point_foot":
        d = _iterate(lambda d: (d + lm) * e, 0.0)  # (16)
        closed = lm * e / (1 - e)  # (17b)
    elif name == "finite_foot":
        d = _iterate(lambda d: (lm - r + d) * e + r, r)  # (26a), d_0 = r_max
        closed = lm * e / (1 - e) + r  # (26b)
    else:
        # corrected (45a): right-hand side uses d_{N-1} of (26a); that is (26a) shifted by the lunge margin
        d_ff = _iterate(lambda d: (lm - r + d) * e + r, r, 199)
        d = (lm - r + d_ff) * e + r + dl
        closed = lm * e / (1 - e) + r + dl  # (45b)
    assert d == pytest.approx(closed, abs=1e-12)
    assert m.capture_limit(math.inf) == pytest.approx(closed, abs=1e-12)
    assert m.paper_recursion(200) == pytest.approx(closed, abs=1e-12)


def test_corrected_45a_gives_41_and_44() -> None:
    """N = 0 gives (41) and N = 1 gives (44), dimensionless, 1e-14."""
    m = presets.anthropomorphic().dimensionless()
    e = math.exp(-m.dt_step)
    assert m.capture_limit(0) == pytest.approx(m.r_max + m.lunge_offset_max, abs=1e-14)  # (41)
    assert m.capture_limit(1) == pytest.approx(m.l_max * e + m.r_max + m.lunge_offset_max, abs=1e-14)  # (44)
    assert m.paper_recursion(1) == pytest.approx(m.capture_limit(1), abs=1e-14)


def test_literal_45a_converges_elsewhere() -> None:
    """(45a) as printed compounds the lunge margin. Its fixed point solves d = (l - r + d) e + r + dl,
    i.e. d = l e/(1-e) + r + dl/(1-e): the margin dl is multiplied by 1/(1-e).

    For Appendix B: 0.6844 m, not the paper's 0.664 m (which the corrected recursion gives)."""
    m = presets.anthropomorphic()
    e = m.step_ratio
    lm, r, dl = m.l_max, m.r_max, m.lunge_offset_max
    literal = _iterate(lambda d: (lm - r + d) * e + r + dl, r + dl)
    fixed_point = lm * e / (1 - e) + r + dl / (1 - e)
    assert literal == pytest.approx(fixed_point, abs=1e-12)
    assert m.paper_recursion(200, literal_45a=True) == pytest.approx(fixed_point, abs=1e-12)
    assert literal == pytest.approx(0.6844, abs=5e-5)  # the number it converges to, m
    assert abs(literal - 0.664) > 0.02  # ... which is not the paper's Sec. 8 value
    assert abs(m.capture_limit(math.inf) - 0.664) <= 5e-4


# ---------------------------------------------------------------------------- Sec. 9.1 sensitivity claim

def _scaled_step(m: cap.GaitModel, time_factor: float) -> float:
    """l_max factor that keeps d_inf when dt_step is scaled by ``time_factor`` (root finding)."""
    target = m.capture_limit(math.inf)
    slow = replace(m, dt_step=m.dt_step * time_factor)
    return float(brentq(lambda s: replace(slow, l_max=m.l_max * s).capture_limit(math.inf) - target, 1.0, 4.0, xtol=1e-14))


def _scaled_foot(m: cap.LIPMReactionMass, time_factor: float) -> float:
    """r_max factor (foot scaled about the ankle) that keeps d_inf when dt_step is scaled (root finding)."""
    target = m.capture_limit(math.inf)
    slow = replace(m, dt_step=m.dt_step * time_factor)
    return float(brentq(lambda s: replace(slow, foot=m.foot.scaled(s)).capture_limit(math.inf) - target, 1.0, 4.0, xtol=1e-14))


def test_section_9_1_ten_percent_slower_step() -> None:
    """Sec. 9.1: "a 10 % increase in step duration already requires a 17 % longer step or a 30 % longer foot".

    Root finding on the model's d_inf (independent of the algebra) gives
    X = 16.36 % longer step and Y = 30.33 % longer foot (r_max). Closed form: with q(t) = e^{-w t}/(1 - e^{-w t}),
    X = q(dt_s)/q(1.1 dt_s) - 1 and Y = l_max (q(dt_s) - q(1.1 dt_s)) / r_max.
    Verdict: the paper's 30 % holds by rounding (30.3 %); its 17 % does NOT (16.36 % rounds to 16 %; only
    rounding up would give 17 %).
    """
    m = presets.anthropomorphic()
    x = _scaled_step(m, 1.1) - 1.0
    y = _scaled_foot(m, 1.1) - 1.0
    w = m.omega0

    def q(t: float) -> float:
        return math.exp(-w * t) / (1 - math.exp(-w * t))

    x_closed = q(DT_S) / q(1.1 * DT_S) - 1.0
    y_closed = L_MAX * (q(DT_S) - q(1.1 * DT_S)) / R_MAX
    assert x == pytest.approx(x_closed, abs=1e-10)
    assert y == pytest.approx(y_closed, abs=1e-10)
    assert x == pytest.approx(0.1636, abs=5e-5)
    assert y == pytest.approx(0.3033, abs=5e-5)
    assert round(100 * y) == 30  # paper: 30 % longer foot - holds
    assert round(100 * x) == 16 != 17  # paper: 17 % longer step - does not hold by rounding (ceil would)
    assert math.ceil(100 * x) == 17
    # the step-length factor is the same for every model (lunge and foot terms do not depend on dt_step)
    for other in anthropomorphic_models().values():
        assert _scaled_step(other, 1.1) - 1.0 == pytest.approx(x_closed, abs=1e-10)


# ---------------------------------------------------------------------------- dimensionless

def test_dimensionless_limits_are_scaled_by_z0(model: cap.GaitModel) -> None:
    """d_N' = d_N / z0 for N = 0..6 and inf (1e-12 relative)."""
    md = model.dimensionless()
    assert md.z0 == 1.0 and md.g == 1.0
    for n in [*range(7), math.inf]:
        assert md.capture_limit(n) == pytest.approx(model.capture_limit(n) / model.z0, rel=1e-12, abs=1e-15)
    assert md.step_ratio == pytest.approx(model.step_ratio, rel=1e-14)


def test_paper_figures_limits(figures_model: cap.LIPMReactionMass) -> None:
    """Figures' unit set: 2 dt_rm_max = 1 = dt_s (Fig. 11 caption); d_N from (26a) plus the lunge margin of (39d)."""
    m = figures_model
    assert 2 * m.dt_rm_max == pytest.approx(1.0, abs=1e-14)
    assert m.r_max == pytest.approx(0.20903, abs=5e-6)  # header of the GUI outline file
    assert m.foot.toe_angle == pytest.approx(-0.11029, abs=5e-6)
    assert presets.FIGURE_FOOT_YAW + m.foot.toe_angle == pytest.approx(0.11, abs=5e-6)  # toe along +0.11 rad
    dl = 0.5 * (1 - math.exp(-0.5)) ** 2  # tau' (1 - e^{-dt_rm'})^2, eq. (39d), (40)
    assert m.lunge_offset_max == pytest.approx(dl, abs=1e-14)
    e = math.exp(-1.0)
    d = m.r_max
    for n in range(1, 5):
        d = (1.0 - m.r_max + d) * e + m.r_max  # (26a)
        assert m.capture_limit(n) == pytest.approx(d + dl, abs=1e-14)

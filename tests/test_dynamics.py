"""ICP dynamics, closed forms of the LIPM, equivalent constant CoP and the lunge (Sec. 5.4-7.4).

Closed forms are checked against numerical integration (scipy ``solve_ivp``, rtol 1e-10) of
eq. (4)/(19)/(29a): :math:`\\ddot{\\mathbf r} = \\omega_0^2(\\mathbf r - \\mathbf r_{CMP}(t))`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from tests.conftest import vectors

import capturability as cap
from capturability import dynamics as dyn
from capturability import presets

RTOL, ATOL = 1e-10, 1e-12


def simulate(com: Sequence[float], vel: Sequence[float], omega0: float, cmp: Callable[[float], np.ndarray],
             breaks: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """Integrate eq. (29a) with a CMP that is smooth between ``breaks`` (segment by segment).

    Returns CoM position and velocity at ``breaks[-1]``.
    """
    y = np.array([*com, *vel], dtype=float)

    for t0, t1 in zip(breaks[:-1], breaks[1:], strict=True):
        if t1 <= t0:
            continue
        eps = 1e-12 * (t1 - t0)

        def rhs(t: float, y: np.ndarray, a: float = t0 + eps, b: float = t1 - eps) -> np.ndarray:
            # the CMP of this segment, evaluated strictly inside it (no ambiguity at the jumps)
            c = cmp(min(max(t, a), b))
            return np.array([y[2], y[3], omega0**2 * (y[0] - c[0]), omega0**2 * (y[1] - c[1])])

        sol = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=RTOL, atol=ATOL)
        assert sol.success
        y = sol.y[:, -1]
    return y[:2], y[2:]


def icp_of(com: np.ndarray, vel: np.ndarray, omega0: float) -> np.ndarray:
    return com + vel / omega0


# ---------------------------------------------------------------------------- eq. (8)

def test_icp_of_figure_4_state_by_hand() -> None:
    """Fig. 4: Pr = (-0.4, 0.4), rdot = (0.7, -0.3), z0 = g = 1: r_ic = Pr + rdot/omega0 = (0.3, 0.1)."""
    s = presets.figure_state()
    xi = cap.instantaneous_capture_point(s.com, s.com_velocity, 1.0)
    np.testing.assert_allclose(xi, [0.3, 0.1], atol=1e-15)
    m = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
    np.testing.assert_allclose(m.icp(s), [0.3, 0.1], atol=1e-15)


def test_icp_in_si_units_by_hand() -> None:
    """omega0 = sqrt(9.81/0.95): r_ic = (0.1 + 0.5/omega0, -0.2 - 0.2/omega0)."""
    w = math.sqrt(9.81 / 0.95)
    xi = cap.instantaneous_capture_point([0.1, -0.2], [0.5, -0.2], w)
    np.testing.assert_allclose(xi, [0.1 + 0.5 / w, -0.2 - 0.2 / w], rtol=1e-15)
    batch = cap.instantaneous_capture_point(np.zeros((3, 2)), [[1.0, 0.0], [0.0, 2.0], [w, w]], w)
    np.testing.assert_allclose(batch, [[1 / w, 0.0], [0.0, 2 / w], [1.0, 1.0]], rtol=1e-15)


# ---------------------------------------------------------------------------- closed forms vs ODE

@settings(max_examples=25, deadline=None)
@given(com=vectors(), vel=vectors(), cmp=vectors(), dt=st.floats(0.0, 1.5), omega0=st.floats(0.5, 5.0))
def test_com_and_icp_evolution_match_integration(com: tuple[float, float], vel: tuple[float, float],
                                                   cmp: tuple[float, float], dt: float, omega0: float) -> None:
    """com_evolution and icp_evolution (eq. 13/22/36) vs solve_ivp of eq. (4) with a constant CMP."""
    c = np.array(cmp)
    r, rd = simulate(com, vel, omega0, lambda t: c, [0.0, dt])
    r_cf, rd_cf = cap.com_evolution(com, vel, cmp, dt, omega0)
    scale = 1.0 + float(np.abs(r).max() + np.abs(rd).max() / omega0)
    np.testing.assert_allclose(r_cf, r, atol=1e-8 * scale)
    np.testing.assert_allclose(rd_cf, rd, atol=1e-8 * scale * omega0)
    xi0 = icp_of(np.array(com), np.array(vel), omega0)
    xi_cf = cap.icp_evolution(xi0, cmp, dt, omega0)
    np.testing.assert_allclose(xi_cf, icp_of(r, rd, omega0), atol=1e-8 * scale)
    # eq. (13) by hand
    np.testing.assert_allclose(xi_cf, (xi0 - c) * math.exp(omega0 * dt) + c, rtol=1e-13, atol=1e-13)


def test_icp_dynamics_eq_12_along_integrated_trajectory() -> None:
    """d r_ic/dt = omega0 (r_ic - r_CMP) (eq. 12/21/35): central differences of the integrated ICP."""
    w, c = 2.5, np.array([0.05, -0.02])
    com, vel = (0.1, 0.2), (0.4, -0.3)
    h = 1e-4
    for t in (0.1, 0.4, 0.9):
        xs = [icp_of(*simulate(com, vel, w, lambda s: c, [0.0, tt]), w) for tt in (t - h, t, t + h)]
        deriv = (xs[2] - xs[0]) / (2 * h)
        np.testing.assert_allclose(deriv, w * (xs[1] - c), rtol=1e-6, atol=1e-8)


def test_icp_moves_on_the_line_away_from_the_cmp() -> None:
    """Theorem 1: r_ic(t) - cmp is a positive multiple of r_ic(0) - cmp; backward in time it shrinks."""
    xi0, c, w = np.array([0.3, 0.1]), np.array([0.05, 0.0]), 1.3
    for dt in (-0.5, 0.2, 1.0):
        d = cap.icp_evolution(xi0, c, dt, w) - c
        ratio = d / (xi0 - c)
        assert ratio[0] == pytest.approx(ratio[1], rel=1e-14)
        assert ratio[0] == pytest.approx(math.exp(w * dt), rel=1e-14)


def test_orbital_energy_conserved_and_zero_at_the_icp() -> None:
    """eq. (6): E_x, E_y constant along a solve_ivp trajectory with fixed pivot; zero when pivot = ICP."""
    w, pivot = 1.7, np.array([0.1, -0.05])
    com, vel = np.array([-0.3, 0.2]), np.array([0.9, -0.4])
    e0 = dyn.orbital_energy(com, vel, pivot, w)
    e0_hand = 0.5 * vel**2 - 0.5 * w**2 * (com - pivot) ** 2
    np.testing.assert_allclose(e0, e0_hand, rtol=1e-15)
    for t in (0.3, 0.8, 1.5):
        r, rd = simulate(com, vel, w, lambda s: pivot, [0.0, t])
        np.testing.assert_allclose(dyn.orbital_energy(r, rd, pivot, w), e0, atol=1e-8)
    xi = icp_of(com, vel, w)
    np.testing.assert_allclose(dyn.orbital_energy(com, vel, xi, w), [0.0, 0.0], atol=1e-15)
    # and the CoM then converges to the ICP (the state comes to rest there)
    r, rd = simulate(com, vel, w, lambda s: xi, [0.0, 8.0])
    np.testing.assert_allclose(r, xi, atol=1e-5)
    np.testing.assert_allclose(rd, [0.0, 0.0], atol=1e-5)


# ---------------------------------------------------------------------------- equivalent constant CoP

def test_two_piece_equivalent_cop_equals_eq_25_by_hand() -> None:
    """eq. (25): r_eq = (1 - w') c0 + w' c1, w' = (e^{dt1'} - 1)/(e^{dt0' + dt1'} - 1)."""
    w = 3.2
    c0, c1 = np.array([0.1, 0.02]), np.array([-0.03, 0.05])
    dt0, dt1 = 0.15, 0.25
    wp = (math.exp(w * dt1) - 1) / (math.exp(w * (dt0 + dt1)) - 1)
    assert 0.0 <= wp <= 1.0
    got = cap.equivalent_constant_cop([c0, c1], [dt0, dt1], w)
    np.testing.assert_allclose(got, (1 - wp) * c0 + wp * c1, rtol=1e-14)


def test_equivalent_cop_reproduces_integrated_icp_eq_23() -> None:
    """Integrate the ODE with a 3-piece CoP; eq. (23) on the integrated end points gives the function's value,
    and holding that CoP constant moves the ICP to the same place."""
    w = 2.0
    cops = np.array([[0.1, 0.0], [-0.05, 0.04], [0.02, -0.06]])
    durs = np.array([0.2, 0.35, 0.1])
    breaks = np.concatenate([[0.0], np.cumsum(durs)])

    def cop(t: float) -> np.ndarray:
        return cops[min(int(np.searchsorted(breaks, t, side="right")) - 1, 2)]

    com, vel = (0.0, 0.1), (0.5, 0.2)
    xi0 = icp_of(np.array(com), np.array(vel), w)
    r, rd = simulate(com, vel, w, cop, list(breaks))
    xi_t = icp_of(r, rd, w)
    big_t = breaks[-1]
    eq23 = (xi_t - xi0 * math.exp(w * big_t)) / (1 - math.exp(w * big_t))
    got = cap.equivalent_constant_cop(cops, durs, w)
    np.testing.assert_allclose(got, eq23, atol=1e-8)
    np.testing.assert_allclose(cap.icp_evolution(xi0, got, big_t, w), xi_t, atol=1e-8)
    # Theorem 2: a weighted average - inside the convex hull, weights summing to one (offset distributes)
    np.testing.assert_allclose(cap.equivalent_constant_cop(cops + [1.0, 2.0], durs, w), got + [1.0, 2.0], atol=1e-14)


def test_sampled_equivalent_cop_vs_fine_piecewise_constant() -> None:
    """Piecewise-linear CoP samples vs a midpoint piecewise-constant version with 4000 pieces (O(h^2) error)."""
    w = 1.5
    times = np.array([0.0, 0.1, 0.35, 0.5, 0.9])
    cops = np.array([[0.0, 0.0], [0.1, 0.02], [0.05, -0.04], [0.12, 0.01], [-0.02, 0.03]])
    got = cap.equivalent_constant_cop_sampled(times, cops, w)
    fine = np.linspace(times[0], times[-1], 4001)
    mids = 0.5 * (fine[1:] + fine[:-1])
    fine_cops = np.stack([np.interp(mids, times, cops[:, 0]), np.interp(mids, times, cops[:, 1])], -1)
    ref = cap.equivalent_constant_cop(fine_cops, np.diff(fine), w)
    np.testing.assert_allclose(got, ref, atol=1e-7)

    # and against solve_ivp with the linearly interpolated CoP, through eq. (23)
    def cop(t: float) -> np.ndarray:
        return np.array([np.interp(t, times, cops[:, 0]), np.interp(t, times, cops[:, 1])])

    com, vel = (0.1, -0.1), (0.3, 0.4)
    xi0 = icp_of(np.array(com), np.array(vel), w)
    r, rd = simulate(com, vel, w, cop, list(times))
    big_t = times[-1]
    eq23 = (icp_of(r, rd, w) - xi0 * math.exp(w * big_t)) / (1 - math.exp(w * big_t))
    np.testing.assert_allclose(got, eq23, atol=1e-8)


def test_sampled_equivalent_cop_of_constant_samples_is_that_cop() -> None:
    c = np.array([0.07, -0.01])
    got = cap.equivalent_constant_cop_sampled([0.0, 0.2, 0.3], np.tile(c, (3, 1)), 2.0)
    np.testing.assert_allclose(got, c, atol=1e-15)


# ---------------------------------------------------------------------------- lunge (Sec. 7.2-7.4)

def test_lunge_duration_eq_32_by_hand() -> None:
    """Appendix B: dt_rm,max = sqrt(J theta_max / tau) = sqrt(8 * 0.5 / 100) = 0.2 s."""
    assert dyn.lunge_duration_max(8.0, 0.5, 100.0) == pytest.approx(0.2, abs=1e-15)
    assert presets.anthropomorphic().dt_rm_max == pytest.approx(0.2, abs=1e-15)


def test_eq_39c_equals_39d_and_lunge_effect() -> None:
    """v' = (1 - 2 w')(1 - e^{-2 dt'}) with w' of (25) for dt0' = dt1' = dt' equals 1 - 2e^{-dt'} + e^{-2dt'}."""
    m = presets.anthropomorphic()
    for dt_rm in (0.01, 0.1, 0.2):
        d = m.omega0 * dt_rm
        wp = (math.exp(d) - 1) / (math.exp(2 * d) - 1)
        v39c = (1 - 2 * wp) * (1 - math.exp(-2 * d))
        v39d = 1 - 2 * math.exp(-d) + math.exp(-2 * d)
        assert v39c == pytest.approx(v39d, rel=1e-12)
        # (39b) in SI units: |dr_CMP*| = v' tau/(m g)
        eff = dyn.lunge_effect(m.tau_hip_max, dt_rm, m.mass, m.g, m.omega0)
        assert eff == pytest.approx(v39d * m.tau_hip_max / (m.mass * m.g), rel=1e-12)
    assert m.lunge_offset_max == pytest.approx(
        dyn.lunge_effect(m.tau_hip_max, m.dt_rm_max, m.mass, m.g, m.omega0), rel=1e-14)
    assert dyn.lunge_cmp_offset(100.0, 70.0, 9.81) == pytest.approx(100.0 / (70.0 * 9.81), rel=1e-15)


def test_eq_40_effect_increases_with_torque() -> None:
    """eq. (40): with the longest allowed bangs (32), |dr_CMP*| increases with tau_hip, so tau_hip,max is best."""
    m = presets.anthropomorphic()
    taus = np.linspace(1.0, m.tau_hip_max, 200)
    eff = [dyn.lunge_effect(t, dyn.lunge_duration_max(m.inertia, m.theta_max, t), m.mass, m.g, m.omega0) for t in taus]
    assert np.all(np.diff(eff) > 0)
    assert eff[-1] == pytest.approx(m.lunge_offset_max, rel=1e-14)
    # v' increases monotonically from 0 to 1 (after (39d))
    v = [1 - 2 * math.exp(-d) + math.exp(-2 * d) for d in np.linspace(1e-3, 20, 100)]
    assert np.all(np.diff(v) > 0) and v[-1] == pytest.approx(1.0, abs=1e-8)


def test_lunge_remaining_effect_end_points() -> None:
    """rho(0) = dr_CMP* of eq. (39b) (= lunge_effect along the offset); rho(t >= 2 dt_rm) = 0."""
    m = presets.anthropomorphic()
    d = m.dt_rm_max
    off = m.tau_hip_max / (m.mass * m.g) * np.array([math.cos(0.4), math.sin(0.4)])
    rho0 = dyn.lunge_remaining_effect(0.0, d, off, m.omega0)
    np.testing.assert_allclose(rho0, m.lunge_offset_max * np.array([math.cos(0.4), math.sin(0.4)]), rtol=1e-13)
    after = dyn.lunge_remaining_effect([2 * d, 2 * d + 0.1, 5.0], d, off, m.omega0)
    np.testing.assert_allclose(after, np.zeros((3, 2)), atol=1e-16)


def bang_bang_cmp(cop: np.ndarray, offset: np.ndarray, duration: float) -> Callable[[float], np.ndarray]:
    """CMP of eq. (30): cop + offset for [0, d), cop - offset for [d, 2d), cop afterwards (Sec. 7.2)."""
    def f(t: float) -> np.ndarray:
        if t < duration:
            return cop + offset
        if t < 2 * duration:
            return cop - offset
        return cop
    return f


@pytest.mark.parametrize("t_end", [0.05, 0.2, 0.3, 0.4, 0.7])
def test_simulated_bang_bang_icp_matches_effective_icp(t_end: float) -> None:
    """solve_ivp of eq. (29a) under the bang-bang CMP: r_ic(T) - rho(T) = (r_ic(0) - rho(0) - cop) e^{w T} + cop."""
    m = presets.anthropomorphic()
    w, d = m.omega0, m.dt_rm_max
    cop = np.array([0.12, 0.03])
    direction = 0.3
    off = m.tau_hip_max / (m.mass * m.g) * np.array([math.cos(direction), math.sin(direction)])
    com, vel = (0.2, 0.1), (0.8, 0.25)
    breaks = sorted({0.0, min(d, t_end), min(2 * d, t_end), t_end})
    r, rd = simulate(com, vel, w, bang_bang_cmp(cop, off, d), breaks)
    xi_sim = icp_of(r, rd, w)
    xi0 = icp_of(np.array(com), np.array(vel), w)
    rho0 = dyn.lunge_remaining_effect(0.0, d, off, w)
    rho_t = dyn.lunge_remaining_effect(t_end, d, off, w)
    predicted = rho_t + cap.icp_evolution(xi0 - rho0, cop, t_end, w)
    np.testing.assert_allclose(xi_sim, predicted, atol=1e-9)
    if t_end >= 2 * d:
        # eq. (38): after the profile, r_ic = (r_ic(0) - r_CMP*) e^{w T} + r_CoP
        np.testing.assert_allclose(xi_sim, (xi0 - cop - rho0) * math.exp(w * t_end) + cop, atol=1e-9)

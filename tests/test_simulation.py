"""Exact hybrid simulation (eq. 1): closed forms, events, constraints, pushes, bad input."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import capturability as cap
from capturability import dynamics, presets
from capturability.errors import ControllerError, InvalidParameterError, InvalidTypeError, NonFiniteError
from capturability.simulation import Clip, closest_point_in_polygon

RM = presets.anthropomorphic()
FF = RM.without_reaction_mass()
PF = RM.point_foot()
RMPF = RM.reaction_mass_point_foot()


def hold(action: cap.Action | None = None) -> Any:
    """A controller that sends ``action`` at its first call and nothing afterwards."""
    sent = {"done": False}

    def ctrl(t: float, state: cap.State, model: cap.GaitModel) -> cap.Action | None:
        if sent["done"]:
            return None
        sent["done"] = True
        return action

    return ctrl


def test_constant_cop_matches_com_evolution() -> None:
    # no events but the controller clock: the result must equal the closed form eq. (4)/(19)
    s = cap.State(com=(0.02, -0.01), com_velocity=(0.3, 0.1), foot_yaw=0.2)
    cop = (0.1, 0.01)
    tr = cap.simulate(FF, s, hold(cap.Action(cop=cop)), duration=0.7, stop_on_fall=False)
    com, vel = dynamics.com_evolution(s.com, s.com_velocity, cop, 0.7, FF.omega0)
    np.testing.assert_allclose(tr.com[-1], com, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tr.com_velocity[-1], vel, rtol=0, atol=1e-11)
    # the ICP moves on the line away from the CoP (Theorem 1, eq. 22)
    xi = dynamics.icp_evolution(dynamics.instantaneous_capture_point(s.com, s.com_velocity, FF.omega0), cop,
                                tr.times - tr.times[0], FF.omega0)
    np.testing.assert_allclose(tr.icp, xi, atol=1e-12)
    assert tr.times[-1] == pytest.approx(0.7, abs=1e-12)


def test_lunge_matches_numerical_integration_and_eq38() -> None:
    """CoM motion during the bang-bang lunge vs. an ODE solver; final ICP vs. eq. (38)."""
    s = cap.State(com=(0.25, 0.05), com_velocity=(0.2, 0.0), foot_yaw=0.0)
    cop = np.array([0.19, 0.0])
    direction = 0.3
    tr = cap.simulate(RM, s, hold(cap.Action(cop=cop, lunge=direction)), duration=0.45, stop_on_fall=False)
    d = RM.dt_rm_max
    off = RM.tau_hip_max / (RM.mass * RM.g) * np.array([math.cos(direction), math.sin(direction)])
    w2 = RM.omega0**2

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        cmp = cop + (off if t < d else -off if t < 2 * d else 0.0)
        return np.concatenate([y[2:], w2 * (y[:2] - cmp)])

    y = np.concatenate([s.com, s.com_velocity])
    for a, b in ((0.0, d), (d, 2 * d), (2 * d, 0.45)):
        y = solve_ivp(rhs, (a, b), y, rtol=1e-12, atol=1e-13, method="DOP853").y[:, -1]
    np.testing.assert_allclose(tr.com[-1], y[:2], atol=1e-9)
    np.testing.assert_allclose(tr.com_velocity[-1], y[2:], atol=1e-8)
    # eq. (38): r_ic(2 dt_RM) = (r_ic(0) - r_CoP - dr_CMP*) e^{2 w dt_RM} + r_CoP, dr_CMP* = v' tau/(m g) e
    xi0 = s.com + s.com_velocity / RM.omega0
    dstar = off * (1 - 2 * math.exp(-RM.omega0 * d) + math.exp(-2 * RM.omega0 * d))  # (39d)
    i = int(np.argmin(np.abs(tr.times - 2 * d)))
    assert tr.times[i] == pytest.approx(2 * d, abs=1e-12)
    np.testing.assert_allclose(tr.icp[i], (xi0 - cop - dstar) * math.exp(2 * RM.omega0 * d) + cop, atol=1e-12)
    # angle and torque limits (eq. 32): full lunge reaches theta_max exactly, never more
    assert tr.lunge_angle.max() == pytest.approx(RM.theta_max, rel=1e-12)
    assert np.all(tr.lunge_angle <= RM.theta_max * (1 + 1e-12))
    assert np.all(tr.lunge_torque <= RM.tau_hip_max)
    assert tr.lunge_status[-1] == "used"
    # the CMP is displaced by +off, then -off (eq. 30)
    mid = (tr.times > 0.01) & (tr.times < d - 0.01)
    np.testing.assert_allclose(tr.cmp[mid] - tr.cop[mid], np.broadcast_to(off, (mid.sum(), 2)), atol=1e-15)


def test_effective_icp_follows_no_lunge_dynamics() -> None:
    # during a lunge the effective ICP r_ic - rho obeys the dynamics without reaction mass (models.py),
    # xi_eff(t) = (xi_eff(0) - r_CoP) e^{w t} + r_CoP, with xi_eff(0) = r_ic(0) - dr_CMP* (eq. 39b)
    s = cap.State(com=(0.0, 0.0), com_velocity=(0.0, 0.0), foot_yaw=0.0)
    tr = cap.simulate(RM, s, hold(cap.Action(lunge=0.0)), duration=0.5, stop_on_fall=False)
    start = np.array([-RM.lunge_offset_max, 0.0])
    want = start[None, :] * np.exp(RM.omega0 * tr.times)[:, None]
    np.testing.assert_allclose(tr.effective_icp, want, atol=1e-14)
    # after the lunge the ICP is the effective ICP: eq. (38) with r_ic(0) = r_CoP
    np.testing.assert_allclose(tr.icp[-1], want[-1], atol=1e-14)


def test_step_constraints_are_enforced_and_reported() -> None:
    s = cap.State(com=(0.0, 0.0), com_velocity=(0.5, 0.0), time_since_step=0.1)
    far = (2.0, 0.0)
    tr = cap.simulate(PF, s, hold(cap.Action(step=far)), duration=0.5, stop_on_fall=False)
    assert tr.n_steps == 1
    t_step, pos = tr.steps[0]
    assert t_step == pytest.approx(PF.dt_step - 0.1, abs=1e-12)  # deferred until dt_step after the last step
    assert np.linalg.norm(pos) == pytest.approx(PF.l_max, rel=1e-12)  # projected on the step circle
    whats = [c.what for c in tr.clipped]
    assert "step_length" in whats and "step_time" in whats
    clip = next(c for c in tr.clipped if c.what == "step_time")
    assert isinstance(clip, Clip) and clip.applied == pytest.approx(0.2, abs=1e-12)


def test_steps_never_closer_than_dt_step() -> None:
    def greedy(t: float, st: cap.State, m: cap.GaitModel) -> cap.Action:
        return cap.Action(step=np.asarray(st.ankle) + (0.3, 0.0))

    tr = cap.simulate(PF, cap.State(com=(0, 0), com_velocity=(1.0, 0)), greedy, duration=1.0, control_dt=0.007,
                      stop_on_fall=False)
    times = [t for t, _ in tr.steps]
    assert len(times) == 3
    assert np.all(np.diff([0.0, *times]) >= PF.dt_step - 1e-12)


def test_cop_clipped_to_foot() -> None:
    s = cap.State(com=(0, 0), com_velocity=(0, 0), foot_yaw=0.5)
    tr = cap.simulate(FF, s, hold(cap.Action(cop=(1.0, 1.0))), duration=0.1, stop_on_fall=False)
    foot = FF.foot.placed((0, 0), 0.5)
    want = closest_point_in_polygon((1.0, 1.0), foot)
    np.testing.assert_allclose(tr.cop[-1], want, atol=1e-15)
    local = (tr.cop[-1]) @ np.array([[math.cos(0.5), -math.sin(0.5)], [math.sin(0.5), math.cos(0.5)]])
    assert FF.foot.contains(local, tol=1e-9)
    assert any(c.what == "cop" for c in tr.clipped)
    # a point foot: the CoP is the ankle
    tr = cap.simulate(PF, s, hold(cap.Action(cop=(0.1, 0.0))), duration=0.1, stop_on_fall=False)
    np.testing.assert_array_equal(tr.cop, np.zeros_like(tr.cop))


def test_closest_point_in_polygon_against_brute_force() -> None:
    rng = np.random.default_rng(1)
    poly = RM.foot.placed((0.1, -0.2), 0.7)
    ts = np.linspace(0, 1, 20001)[:, None]
    boundary = np.concatenate([a + ts * (b - a) for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True)])
    for p in rng.uniform(-0.6, 0.6, (20, 2)):
        q = closest_point_in_polygon(p, poly)
        brute = float(np.min(np.linalg.norm(boundary - p, axis=1)))
        inside = cap.Foot(poly - (0.1, -0.2)).contains(p - (0.1, -0.2))
        assert np.linalg.norm(q - p) == pytest.approx(0.0 if inside else brute, abs=1e-5)


def test_lunge_clipping_and_single_use() -> None:
    calls = []

    def ctrl(t: float, st: cap.State, m: cap.GaitModel) -> cap.Action:
        calls.append(t)
        return cap.Action(lunge=0.0, lunge_torque=2 * RM.tau_hip_max)

    tr = cap.simulate(RM, cap.State(com=(0, 0), com_velocity=(0, 0)), ctrl, duration=0.6, stop_on_fall=False)
    assert len(tr.lunges) == 1
    assert tr.lunges[0].torque == RM.tau_hip_max
    whats = [c.what for c in tr.clipped]
    assert whats[0] == "lunge_torque"
    assert whats.count("lunge_ignored") == len(calls) - 1  # every later request: in progress or used
    # no reaction mass: ignored
    tr = cap.simulate(FF, cap.State(com=(0, 0), com_velocity=(0, 0)), hold(cap.Action(lunge=1.0)), duration=0.1)
    assert [c.what for c in tr.clipped] == ["lunge_ignored"]
    assert np.all(tr.cmp == tr.cop)


def test_short_lunge_model_clips_duration() -> None:
    # a model that forbids lunges longer than the step time (allow_long_lunge=False)
    m = cap.LIPMReactionMass(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0, foot=RM.foot.scaled(1 / 0.95), mass=1.0, inertia=1.0,
                             theta_max=0.125, tau_hip_max=0.5)
    tr = cap.simulate(m, cap.State(com=(0, 0), com_velocity=(0, 0)), hold(cap.Action(lunge=0.0, lunge_torque=0.05)),
                      duration=2.0, stop_on_fall=False)
    lg = tr.lunges[0]
    assert lg.duration == pytest.approx(0.5)  # sqrt(J theta / tau) = 1.58 s > dt_step / 2
    assert tr.lunge_angle.max() <= m.theta_max


def test_push_impulse_and_velocity() -> None:
    s = cap.State(com=(0, 0), com_velocity=(0, 0))
    p1 = cap.Push(0.2, impulse=(35.0, 7.0))
    p2 = cap.Push(0.2, velocity=(0.5, 0.1))
    a = cap.simulate(RM, s, hold(None), duration=0.3, pushes=[p1], stop_on_fall=False)
    b = cap.simulate(RM, s, hold(None), duration=0.3, pushes=[p2], stop_on_fall=False)
    np.testing.assert_allclose(a.com, b.com, atol=1e-15)
    i = np.flatnonzero(np.isclose(a.times, 0.2))
    assert len(i) == 2  # before and after the push
    np.testing.assert_allclose(a.com_velocity[i[1]] - a.com_velocity[i[0]], (0.5, 0.1), atol=1e-12)
    np.testing.assert_allclose(a.icp[i[1]] - a.icp[i[0]], np.array([0.5, 0.1]) / RM.omega0, atol=1e-12)
    with pytest.raises(InvalidParameterError, match="mass"):
        cap.simulate(cap.LIPMPointFoot(1.0, 1.0, 1.0), s, hold(None), 1.0, pushes=[p1])


def test_capture_and_settling() -> None:
    s = cap.State(com=(0.0, 0.0), com_velocity=(0.2, 0.0), foot_yaw=float(FF.foot.optimal_yaw(0.0)))
    tr = cap.simulate(FF, s, cap.MinimumStepCapture(), duration=3.0)
    assert tr.captured and tr.capture_time == 0.0 and not tr.fell and tr.n_steps == 0
    # CoP on the ICP: the CoM converges to it, velocity ~ e^{-w t}
    assert np.linalg.norm(tr.com_velocity[-1]) <= 0.2 * math.exp(-FF.omega0 * 3.0) * 1.01
    np.testing.assert_allclose(tr.icp[-1], s.com + s.com_velocity / FF.omega0, atol=1e-15)


def test_sampling_grid_and_events() -> None:
    s = cap.State(com=(0.0, 0.0), com_velocity=(1.0, 0.0))
    tr = cap.simulate(PF, s, cap.MinimumStepCapture(), duration=1.0, dt_sample=0.1, control_dt=0.25, pushes=[cap.Push(0.33, velocity=(0.1, 0))])
    assert np.all(np.diff(tr.times) >= 0)
    for t in np.arange(0, 1.0001, 0.1):
        assert np.min(np.abs(tr.times - t)) < 1e-9
    for t, _ in tr.steps:
        assert np.min(np.abs(tr.times - t)) == 0
    assert np.min(np.abs(tr.times - 0.33)) < 1e-12
    st = tr.state_at(len(tr.times) - 1)
    assert isinstance(st, cap.State)
    assert float(st.time_since_step) == pytest.approx(tr.times[-1] - tr.steps[-1][0], abs=1e-12)
    import json

    d = json.loads(json.dumps(tr.to_dict()))
    assert len(d["times"]) == len(tr.times) and d["steps"][0][0] == tr.steps[0][0]
    assert "steps" in repr(tr) or "step(s)" in repr(tr)


@pytest.mark.parametrize("bad, exc, name", [(-1.0, InvalidParameterError, "duration"), (math.nan, NonFiniteError, "duration"),
                                             ("x", InvalidTypeError, "duration")])
def test_bad_duration(bad: Any, exc: type, name: str) -> None:
    with pytest.raises(exc, match=name) as info:
        cap.simulate(PF, cap.State(com=(0, 0), com_velocity=(0, 0)), cap.MinimumStepCapture(), bad)
    assert info.value.parameter == name


def test_bad_pushes_and_args() -> None:
    s = cap.State(com=(0, 0), com_velocity=(0, 0), time=1.0)
    with pytest.raises(InvalidParameterError, match="push.time"):
        cap.Push(-0.1, velocity=(1, 0))
    with pytest.raises(InvalidParameterError, match="pushes"):
        cap.simulate(RM, s, cap.MinimumStepCapture(), 1.0, pushes=[cap.Push(0.5, velocity=(1, 0))])
    with pytest.raises(InvalidParameterError, match="exactly one"):
        cap.Push(0.5)
    with pytest.raises(InvalidTypeError, match="pushes"):
        cap.simulate(RM, s, cap.MinimumStepCapture(), 1.0, pushes=[(0.5, 1.0)])  # type: ignore[list-item]
    with pytest.raises(InvalidTypeError, match="controller"):
        cap.simulate(RM, s, 42, 1.0)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="control_dt"):
        cap.simulate(RM, s, cap.MinimumStepCapture(), 1.0, control_dt=0)
    with pytest.raises(NonFiniteError, match="step"):
        cap.Action(step=(math.nan, 0))


def test_controller_errors_carry_time_and_state() -> None:
    def boom(t: float, st: cap.State, m: cap.GaitModel) -> cap.Action:
        if t > 0.1:
            raise KeyError("oops")
        return cap.Action()

    with pytest.raises(ControllerError, match="KeyError") as info:
        cap.simulate(RM, cap.State(com=(0, 0), com_velocity=(0, 0)), boom, 1.0)
    assert info.value.time == pytest.approx(0.11)
    assert isinstance(info.value.state, cap.State) and info.value.state.time == info.value.time
    assert isinstance(info.value.__cause__, KeyError)
    assert isinstance(info.value, RuntimeError)

    with pytest.raises(ControllerError, match="expected an Action"):
        cap.simulate(RM, cap.State(com=(0, 0), com_velocity=(0, 0)), lambda t, s, m: {"step": (0, 0)}, 1.0)

    def malformed(t: float, st: cap.State, m: cap.GaitModel) -> cap.Action:
        return cap.Action(cop=(0.0, 0.0, 1.0))

    with pytest.raises(ControllerError, match="cop") as info2:
        cap.simulate(RM, cap.State(com=(0, 0), com_velocity=(0, 0)), malformed, 1.0)
    assert info2.value.time == 0.0


def test_fall_detection_and_after_fall() -> None:
    d_inf = FF.capture_limit_inf()
    s = cap.State(com=(1.05 * d_inf, 0.0), com_velocity=(0, 0), foot_yaw=float(FF.foot.optimal_yaw(0.0)))
    tr = cap.simulate(FF, s, cap.MinimumStepCapture(), duration=5.0, after_fall=1.0)
    assert tr.fell and tr.fall_time == 0.0 and not tr.captured
    assert tr.times[-1] == pytest.approx(1.0)
    # a state that becomes non-capturable: capturable at start, CoP held at the heel, no steps
    s2 = cap.State(com=(0.3, 0.0), com_velocity=(0, 0), foot_yaw=0.0)
    tr2 = cap.simulate(FF, s2, hold(cap.Action(cop=(-0.05, 0.0))), duration=3.0, after_fall=0.0, fall_check_dt=0.01)
    assert FF.is_capturable(s2, math.inf)
    assert tr2.fell and tr2.fall_time is not None and tr2.fall_time > 0
    # exact fall time: ICP distance from the ankle reaches l_max + d_inf^ff ... computed from the closed form
    xi_fall = tr2.icp[-1]
    assert np.linalg.norm(xi_fall) >= 0.3


def test_plot_and_animate(tmp_path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = cap.State(com=(0, 0), com_velocity=(1.6, 0.3), foot_yaw=0.2)
    tr = cap.simulate(RM, s, cap.MinimumStepCapture(), duration=1.2)
    ax = tr.plot()
    labels = [line.get_label() for line in ax.get_lines()]
    assert {"CoM", "ICP", "CoP", "ankles"} <= set(labels)
    png = tmp_path / "traj.png"
    ax.figure.savefig(png)
    plt.close(ax.figure)
    assert png.stat().st_size > 1000
    gif = tr.animate(tmp_path / "traj.gif", fps=5, regions=False, progress=False)
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == int(math.floor(1.2 * 5)) + 1
    with pytest.raises(InvalidParameterError, match="fps"):
        tr.animate(tmp_path / "x.gif", fps=0)


# --------------------------------------------------------------------------- constraints under arbitrary requests


@st.composite
def random_controllers(draw: Any) -> Any:
    """A controller replaying random requests (steps anywhere, CoPs anywhere, lunges of any torque/duration)."""
    n = draw(st.integers(min_value=1, max_value=12))
    coord = st.floats(-2.0, 2.0, allow_nan=False)
    reqs = []
    for _ in range(n):
        kw: dict[str, Any] = {}
        if draw(st.booleans()):
            kw["step"] = (draw(coord), draw(coord))
            kw["foot_yaw"] = draw(st.floats(-3.0, 3.0))
        if draw(st.booleans()):
            kw["cop"] = (draw(coord), draw(coord))
        if draw(st.integers(0, 3)) == 0:
            kw["lunge"] = draw(st.floats(-3.0, 3.0))
            kw["lunge_torque"] = draw(st.floats(1.0, 400.0))
            kw["lunge_duration"] = draw(st.floats(0.01, 1.0))
        reqs.append((draw(st.floats(0.0, 1.5)), cap.Action(**kw)))
    reqs.sort(key=lambda r: r[0])

    def ctrl(t: float, state: cap.State, model: cap.GaitModel) -> cap.Action | None:
        due = [a for (tt, a) in reqs if abs(tt - t) < 0.026]
        return due[0] if due else None

    return ctrl


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(ctrl=random_controllers(), which=st.sampled_from(["point_foot", "finite_foot", "reaction_mass", "reaction_mass_point_foot"]),
       vx=st.floats(-1.5, 1.5), vy=st.floats(-1.5, 1.5))
def test_constraints_hold_whatever_the_controller_asks(ctrl: Any, which: str, vx: float, vy: float) -> None:
    m = {x.name: x for x in (PF, FF, RM, RMPF)}[which]
    s = cap.State(com=(0.0, 0.0), com_velocity=(vx, vy), time_since_step=0.15)
    tr = cap.simulate(m, s, ctrl, duration=1.6, control_dt=0.05, stop_on_fall=False)
    prev_t, prev_a = -0.15, np.zeros(2)
    for t, p in tr.steps:
        assert t - prev_t >= m.dt_step - 1e-12  # Sec. 5.2
        assert np.linalg.norm(np.asarray(p) - prev_a) <= m.l_max * (1 + 1e-9)
        prev_t, prev_a = t, np.asarray(p)
    for i in range(len(tr.times)):
        q = closest_point_in_polygon(tr.cop[i], tr.feet[i])
        assert np.linalg.norm(q - tr.cop[i]) <= 1e-12  # the CoP is in the stance foot (Sec. 6.2)
    assert np.all(tr.lunge_angle <= getattr(m, "theta_max", 0.0) * (1 + 1e-9) + 1e-15)  # eq. (32)
    assert np.all(tr.lunge_torque <= getattr(m, "tau_hip_max", 0.0) * (1 + 1e-12))
    assert len(tr.lunges) <= 1  # once (Sec. 7)
    if not m.has_reaction_mass:
        np.testing.assert_array_equal(tr.cmp, tr.cop)
    # and the motion obeys the closed form between samples with the recorded CMP (eq. 36)
    for i in range(len(tr.times) - 1):
        h = tr.times[i + 1] - tr.times[i]
        if h > 1e-9 and np.array_equal(tr.ankle[i], tr.ankle[i + 1]) and np.array_equal(tr.cmp[i], tr.cmp[i + 1]):
            want = (tr.icp[i] - tr.cmp[i]) * math.exp(m.omega0 * h) + tr.cmp[i]
            np.testing.assert_allclose(tr.icp[i + 1], want, atol=1e-9 * max(1.0, float(np.abs(want).max())))


@pytest.mark.skipif(importlib.util.find_spec("capturability.regions") is None,
                    reason="capturability.regions (capture regions issue) is not available yet")
def test_animation_frames_show_the_capture_regions(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import shapely

    from capturability import plotting

    s = cap.State(com=(0, 0), com_velocity=(1.3, 0.2), foot_yaw=0.1)
    tr = cap.simulate(FF, s, cap.MinimumStepCapture(), duration=0.8)
    fig, ax = plt.subplots()
    i = int(np.flatnonzero(tr.times >= 0.1)[0])
    tr.draw_frame(ax, i, n_max=2)
    # the frame's regions are those of the state at that sample, updated as the state evolves
    reg = FF.capture_regions(tr.state_at(i), n_max=2)
    for gid, n in (("region_1", 1), ("region_2", 2), ("region_inf", math.inf)):
        arts = plotting.find_artists(ax, gid)
        assert arts, gid
        if not reg[n].is_empty:
            ext = arts[0].get_path().get_extents()
            assert ext.x0 == pytest.approx(reg[n].bounds[0], abs=1e-9)
    j = int(np.flatnonzero(tr.times >= 0.5)[0])
    tr.draw_frame(ax, j, n_max=2)
    reg_j = FF.capture_regions(tr.state_at(j), n_max=2)
    assert not shapely.equals(reg[math.inf], reg_j[math.inf])
    plt.close(fig)
    tr.animate(tmp_path / "a.gif", fps=4, n_max=1, progress=True)
    err = capsys.readouterr().err
    assert "rendering [" in err and f"{int(0.8 * 4) + 1}/{int(0.8 * 4) + 1} frames" in err


def test_mp4_needs_ffmpeg(tmp_path: Path) -> None:
    import shutil

    tr = cap.simulate(PF, cap.State(com=(0, 0), com_velocity=(0.1, 0)), cap.MinimumStepCapture(), duration=0.2)
    if shutil.which("ffmpeg") is None:
        with pytest.raises(InvalidParameterError, match="ffmpeg"):
            tr.animate(tmp_path / "a.mp4", regions=False)
    else:  # pragma: no cover - depends on the machine
        out = tr.animate(tmp_path / "a.mp4", fps=5, regions=False, progress=False)
        assert out.stat().st_size > 0


def test_capture_time_restarts_after_a_push() -> None:
    """A model standing still is captured at t = 0; a push that forces a step ends that stretch,
    and the trajectory is captured again only after the step (issue 4: captured with its time)."""
    import capturability as cap

    model = cap.presets.anthropomorphic()
    push_t = 0.1
    traj = cap.simulate(model, cap.State(com=(0.0, 0.0), com_velocity=(0.0, 0.0)), cap.MinimumStepCapture(), duration=2.0,
                        pushes=[cap.Push(push_t, impulse=(60.0, 0.0))])
    assert len(traj.steps) == 1
    assert traj.captured and not traj.fell
    assert traj.capture_time >= traj.steps[0][0] >= max(push_t, model.dt_step) - 1e-9

"""Controllers: minimum-step capture reproduces the capture limits d_N; capture-region stepping."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

import capturability as cap
from capturability import presets
from capturability.controllers import lunge_for_effect
from capturability.experiments import check_min_step_capture, just_stepped_state, steps_in_closed_loop

RM = presets.anthropomorphic()
MODELS = {m.name: m for m in (RM.point_foot(), RM.without_reaction_mass(), RM, RM.reaction_mass_point_foot())}
HAVE_REGIONS = importlib.util.find_spec("capturability.regions") is not None


@pytest.mark.parametrize("name", list(MODELS))
@pytest.mark.parametrize("n", [0, 1, 2, 3, 4])
def test_min_step_capture_takes_exactly_steps_to_capture(name: str, n: int) -> None:
    """For D in (d_{N-1}, d_N], just stepped, foot optimally oriented: N steps (Sec. 5.6.2, 6.5.2, 7.5.2)."""
    m = MODELS[name]
    lim = m.capture_limits(4).d_n
    lo = lim[n - 1] if n > 0 else 0.0
    for frac in (0.05, 0.6, 1.0):
        d = lo + frac * (lim[n] - lo)
        want, tr = check_min_step_capture(m, d, direction=0.4)
        assert want == n
        assert tr.captured and tr.n_steps == n, (name, n, frac, tr.n_steps)
        assert not tr.fell
        # every step at least dt_step after the previous one and at most l_max long
        t_prev, a_prev = 0.0, np.zeros(2)
        for t, p in tr.steps:
            assert t - t_prev >= m.dt_step - 1e-12
            assert np.linalg.norm(np.asarray(p) - a_prev) <= m.l_max * (1 + 1e-12)
            t_prev, a_prev = t, np.asarray(p)
        assert tr.clipped == []  # the strategy never asks for anything outside the constraints
    # just beyond d_N one more step is needed
    d = lim[n] + 1e-6 * m.capture_limit_inf()
    want, tr = check_min_step_capture(m, d, direction=0.4)
    assert want == n + 1 and tr.captured and tr.n_steps == n + 1


@pytest.mark.parametrize("name", list(MODELS))
def test_min_step_capture_falls_beyond_d_inf(name: str) -> None:
    m = MODELS[name]
    s = just_stepped_state(m, 1.001 * m.capture_limit_inf(), direction=-1.0)
    tr = cap.simulate(m, s, cap.MinimumStepCapture(), duration=10 * m.dt_step, after_fall=math.inf)
    assert tr.fell and not tr.captured
    # the ICP escapes: its distance to the ankle just after each step grows without bound
    gaps = []
    for t, p in tr.steps:
        i = int(np.flatnonzero(tr.times == t)[-1])
        gaps.append(float(np.linalg.norm(tr.effective_icp[i] - np.asarray(p))))
    assert len(gaps) >= 9
    assert np.all(np.diff(gaps) > 0)
    assert np.linalg.norm(tr.icp[-1] - tr.ankle[-1]) > m.l_max + m.capture_limit_inf()


def test_d_inf_itself_is_still_captured_only_in_the_limit() -> None:
    # D = d_inf: capturable with infinitely many steps (steps_to_capture = inf); the ICP-ankle gap after each step
    # stays at d_inf - l_max ... i.e. does not grow (geometric fixed point of eq. 26a)
    m = MODELS["finite_foot"]
    s = just_stepped_state(m, m.capture_limit_inf())
    assert m.steps_to_capture(s) == math.inf
    tr = cap.simulate(m, s, cap.MinimumStepCapture(), duration=6 * m.dt_step, stop_on_fall=False)
    assert not tr.captured
    for t, p in tr.steps:
        i = int(np.flatnonzero(tr.times == t)[-1])
        assert np.linalg.norm(tr.icp[i] - np.asarray(p)) == pytest.approx(m.capture_limit_inf(), rel=1e-9)


@pytest.mark.parametrize("name", ["reaction_mass", "reaction_mass_point_foot"])
def test_lunge_at_once_full_torque_toward_icp(name: str) -> None:
    m = MODELS[name]
    s = just_stepped_state(m, 0.5 * (m.capture_limit(1) + m.capture_limit(2)), direction=0.7)
    tr = steps_in_closed_loop(m, s)
    assert len(tr.lunges) == 1
    lg = tr.lunges[0]
    assert lg.start_time == 0.0 and lg.torque == m.tau_hip_max  # type: ignore[attr-defined]
    assert lg.duration == pytest.approx(m.dt_rm_max, rel=1e-12)
    assert lg.direction == pytest.approx(0.7, abs=1e-12)
    assert tr.lunge_angle.max() == pytest.approx(m.theta_max, rel=1e-9)  # type: ignore[attr-defined]


def test_small_lunge_does_not_overshoot() -> None:
    # point foot + reaction mass, ICP 40 % of the lunge reach from the ankle: a shortened lunge lands it on the ankle
    m = MODELS["reaction_mass_point_foot"]
    s = just_stepped_state(m, 0.4 * m.lunge_offset_max, direction=2.0)
    tr = steps_in_closed_loop(m, s)
    assert tr.captured and tr.n_steps == 0
    assert np.linalg.norm(tr.icp[-1] - tr.ankle[-1]) <= 1e-9
    torque, dur = lunge_for_effect(m, 0.4 * m.lunge_offset_max)
    assert torque / (m.mass * m.g) * (1 - math.exp(-m.omega0 * dur)) ** 2 == pytest.approx(0.4 * m.lunge_offset_max, rel=1e-12)  # eq. (39)


def test_min_step_capture_after_push_general_direction() -> None:
    # a push from standing still, foot NOT optimally oriented: captured, and never in fewer steps than the analysis allows
    m = MODELS["finite_foot"]
    s = cap.State(com=(0.0, 0.0), com_velocity=(0.0, 0.0), foot_yaw=0.0)
    push = cap.Push(0.0, velocity=(0.9, 0.9))
    after = cap.State(com=(0.0, 0.0), com_velocity=(0.9, 0.9), foot_yaw=0.0)
    n = m.steps_to_capture(after)
    tr = cap.simulate(m, s, cap.MinimumStepCapture(), duration=3.0, pushes=[push], stop_on_capture=True)
    assert tr.captured
    assert n is not None and tr.n_steps >= n  # no controller beats the analysis (Definition 1)


def test_any_callable_is_a_controller() -> None:
    m = MODELS["point_foot"]
    seen: list[float] = []

    def ctrl(t: float, st: cap.State, model: cap.GaitModel) -> None:
        seen.append(t)

    tr = cap.simulate(m, cap.State(com=(0, 0), com_velocity=(0, 0)), ctrl, duration=0.1, control_dt=0.02)
    assert tr.captured and len(seen) >= 6


# --------------------------------------------------------------------------- capture-region stepper
needs_regions = pytest.mark.skipif(not HAVE_REGIONS, reason="capturability.regions (capture regions issue) is not available yet")


def test_plan_to_reaches_the_point_when_it_is_reachable() -> None:
    # the effective ICP at the step lands within d_{N-1} of any N-step capture point; check the plan for a point on the ICP line
    m = MODELS["finite_foot"]
    s = cap.State(com=(0.0, 0.0), com_velocity=(0.6, 0.0), foot_yaw=0.0, time_since_step=0.0)
    plan = cap.CaptureRegionStepper.plan_to(m, s, (0.5, 0.0))
    # with the CoP at the heel-most point on the line the ICP at dt_step is xi e^{w dt} - c (e^{w dt} - 1) along x
    xi = 0.6 / m.omega0
    k0 = math.expm1(m.omega0 * m.dt_step)
    reach_lo = (1 + k0) * xi - k0 * m.foot.vertices[:, 0].max()
    reach_hi = (1 + k0) * xi - k0 * m.foot.vertices[:, 0].min()
    assert reach_lo < 0.5 < reach_hi  # the point is reachable at the earliest step time (eq. 22 with Theorem 2)
    assert plan["distance"] == pytest.approx(0.0, abs=1e-9)
    assert m.foot.contains(plan["cop"], tol=1e-9)
    assert plan["step_time"] >= m.dt_step
    # and simulating the plan puts the effective ICP there at the step time
    act = cap.Action(cop=plan["cop"], step=(0.5, 0.0), step_time=plan["step_time"])
    tr = cap.simulate(m, s, lambda t, st, mm: act if np.allclose(st.ankle, 0) else None, duration=plan["step_time"] + 0.01)
    i = int(np.flatnonzero(tr.times == tr.steps[0][0])[0])
    np.testing.assert_allclose(tr.icp[i], (0.5, 0.0), atol=1e-8)
    np.testing.assert_allclose(plan["xi_step"], (0.5, 0.0), atol=1e-8)


@needs_regions
@pytest.mark.parametrize("name", list(MODELS))
def test_capture_region_stepper_captures_within_n(name: str) -> None:
    m = MODELS[name]
    s = cap.State(com=(0.0, 0.0), com_velocity=(1.2, 0.4), foot_yaw=0.1, time_since_step=0.1)
    n_min = m.steps_to_capture(s)
    n = max(int(n_min), 1) + 1
    ctrl = cap.CaptureRegionStepper(n, samples=15)
    tr = cap.simulate(m, s, ctrl, duration=3.0, stop_on_capture=True)
    assert tr.captured and 1 <= tr.n_steps <= n
    first = np.asarray(tr.steps[0][1])
    import shapely

    reg = m.capture_regions(s, n_max=n)
    assert shapely.distance(reg[n], shapely.Point(first)) <= 1e-6  # the first step is in the N-step region
    assert tr.clipped == [] or all(c.what == "step_time" for c in tr.clipped)


@needs_regions
def test_capture_region_stepper_objective_and_footholds() -> None:
    import shapely

    m = MODELS["reaction_mass"]
    s = cap.State(com=(0.0, 0.0), com_velocity=(1.0, 0.0), foot_yaw=0.0, time_since_step=0.3)
    # objective: keep the step as far left as possible (largest y)
    ctrl = cap.CaptureRegionStepper(2, objective=lambda p, post, model: float(p[1]), samples=40)
    tr = cap.simulate(m, s, ctrl, duration=3.0, stop_on_capture=True)
    assert tr.captured and tr.n_steps <= 2
    cands = ctrl.candidates
    assert cands is not None and tr.steps[0][1][1] == pytest.approx(float(np.max(cands[:, 1])), abs=1e-12)
    # footholds: a stepping stone
    stone = shapely.Point(0.45, -0.05).buffer(0.04)
    ctrl2 = cap.CaptureRegionStepper(3, footholds=stone, samples=20)
    tr2 = cap.simulate(m, s, ctrl2, duration=3.0, stop_on_capture=True)
    assert shapely.distance(stone, shapely.Point(tr2.steps[0][1])) <= 1e-6
    assert tr2.captured and tr2.n_steps <= 3


def test_capture_region_stepper_bad_args() -> None:
    from capturability.errors import InvalidParameterError, InvalidTypeError

    with pytest.raises(InvalidParameterError, match="n"):
        cap.CaptureRegionStepper(0)
    with pytest.raises(InvalidTypeError, match="objective"):
        cap.CaptureRegionStepper(1, objective=3)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="samples"):
        cap.CaptureRegionStepper(1, samples=0)


@needs_regions
def test_capture_region_stepper_default_objective_is_the_post_step_margin() -> None:
    m = MODELS["reaction_mass"]
    s = cap.State(com=(0.0, 0.0), com_velocity=(1.1, -0.3), foot_yaw=0.0, time_since_step=0.2)
    ctrl = cap.CaptureRegionStepper(3, samples=25)
    tr = cap.simulate(m, s, ctrl, duration=3.0, stop_on_capture=True)
    assert tr.captured and tr.n_steps <= 3
    plan = ctrl.plan
    assert plan is not None and ctrl.scores is not None
    assert plan["score"] == pytest.approx(float(np.max(ctrl.scores)))
    # the state simulated just after the first step has the predicted 2-step margin (exact simulation = plan)
    t1 = tr.steps[0][0]
    i = int(np.flatnonzero(tr.times == t1)[-1])
    post = tr.state_at(i)
    np.testing.assert_allclose(tr.effective_icp[i], plan["post_state"].com, atol=1e-9)
    # (a lunge still in progress is a fixed shift of the effective ICP; the prediction models it as used)
    assert post.lunge.status == "in_progress"
    assert m.capture_regions(post, n_max=2).margin(2) == pytest.approx(plan["score"], rel=1e-6)
    assert plan["score"] > 0


@needs_regions
@pytest.mark.parametrize("name", list(MODELS))
def test_region_stepper_realises_steps_to_capture_for_general_states(name: str) -> None:
    """General states (mid-swing, any yaw, lunge available or in progress): stepping into the N-step region with
    N = steps_to_capture, then minimum-step capture, stops in exactly N steps; MinimumStepCapture never needs fewer."""
    m = MODELS[name]
    rng = np.random.default_rng(7 + list(MODELS).index(name))  # deterministic
    checked = 0
    for trial in range(40):
        lunge, tm = cap.Lunge.available(), 0.0
        if m.has_reaction_mass and trial % 3 == 0:
            tm, lunge = 0.5, cap.Lunge.in_progress(start_time=float(rng.uniform(0.1, 0.5)), direction=float(rng.uniform(-3, 3)))
        s = cap.State(com=rng.uniform(-0.3, 0.3, 2), com_velocity=rng.uniform(-1.5, 1.5, 2), foot_yaw=float(rng.uniform(-3, 3)),
                      time_since_step=float(rng.uniform(0, 0.4)), lunge=lunge, time=tm)
        n = m.steps_to_capture(s)
        if n is None or math.isinf(n) or n == 0 or n > 5:
            continue
        checked += 1
        tr = cap.simulate(m, s, cap.CaptureRegionStepper(n, samples=12), 4.0, stop_on_capture=True, control_dt=0.05)
        assert tr.captured and tr.n_steps == n, (trial, s)
        tr2 = cap.simulate(m, s, cap.MinimumStepCapture(), 4.0, stop_on_capture=True, control_dt=0.05)
        assert not (tr2.captured and tr2.n_steps < n)
        if checked == 8:
            break
    assert checked >= 5


def test_min_step_capture_on_the_figures_unit_set(figures_model: cap.LIPMReactionMass) -> None:
    """Same exact step counts with the paper's dimensionless figure parameters and the GUI foot (any toe direction)."""
    for m in (figures_model.point_foot(), figures_model.without_reaction_mass(), figures_model,
              figures_model.reaction_mass_point_foot()):
        lim = m.capture_limits(3).d_n
        for n in range(4):
            for direction in (0.0, 2.0):
                want, tr = check_min_step_capture(m, lim[n], direction)
                assert want == n and tr.captured and tr.n_steps == n, (m.name, n, direction)

"""N-step capturability of states: steps_to_capture and is_capturable (Definition 1, Sec. 5.6-7.5).

The paper's limits d_N hold for states just after a step with the foot optimally oriented; the
library handles general states (models.py docstring). The checks here are: the paper's special
case, internal consistency, symmetry (translation/rotation), batching, the ICP dynamics during
swing and the documented lunge semantics.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from tests.conftest import (
    MODEL_NAMES,
    angle,
    anthropomorphic_models,
    boundary_slack,
    general_states,
    just_stepped_state,
    unit,
)

import capturability as cap
from capturability import dynamics as dyn

MODELS = anthropomorphic_models()
EPS = 1e-7  # m, distance from a threshold (all thresholds are >= 1e-3 m apart)
DIRECTIONS = (0.0, 0.7, -2.0, math.pi)
HYP = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ---------------------------------------------------------------------------- the paper's states

@pytest.mark.parametrize("name", MODEL_NAMES)
@pytest.mark.parametrize("direction", DIRECTIONS)
def test_just_stepped_thresholds_are_the_capture_limits(name: str, direction: float) -> None:
    """Just after a step, optimal yaw, ICP at D along the toe: D = d_N - eps -> N, d_N + eps -> N + 1,
    beyond d_inf -> None (for N = 0..5; d_N from eq. 16, 26a, 41/44/45)."""
    m = MODELS[name]
    ankle = (0.3, -1.2)
    for n in range(6):
        d = m.capture_limit(n)
        if d > EPS:
            assert m.steps_to_capture(just_stepped_state(m, d - EPS, direction, ankle)) == n
            assert m.is_capturable(just_stepped_state(m, d - EPS, direction, ankle), n)
        assert m.steps_to_capture(just_stepped_state(m, d + EPS, direction, ankle)) == n + 1
        assert not m.is_capturable(just_stepped_state(m, d + EPS, direction, ankle), n)
    d_inf = m.capture_limit(math.inf)
    for extra in (EPS, 1e-3, 0.5):
        s = just_stepped_state(m, d_inf + extra, direction, ankle)
        assert m.steps_to_capture(s) is None
        assert not m.is_capturable(s, math.inf)
    # just below d_inf: finitely many steps, but many
    n_big = m.steps_to_capture(just_stepped_state(m, d_inf - EPS, direction, ankle))
    assert isinstance(n_big, int) and n_big > 10
    assert m.capture_limit(n_big - 1) < d_inf - EPS <= m.capture_limit(n_big)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_exactly_at_d_inf_needs_infinitely_many_steps(name: str) -> None:
    """D = d_inf (to round-off): capturable only with infinitely many steps (math.inf; INFINITE_STEPS in arrays)."""
    m = MODELS[name]
    s = just_stepped_state(m, m.capture_limit(math.inf), 0.4)
    assert m.steps_to_capture(s) == math.inf
    assert m.is_capturable(s, math.inf)
    assert not m.is_capturable(s, 1000)
    batch = cap.State(com=np.stack([s.com, s.com]), com_velocity=(0.0, 0.0), foot_yaw=s.foot_yaw)
    np.testing.assert_array_equal(m.steps_to_capture(batch), [cap.INFINITE_STEPS, cap.INFINITE_STEPS])


def test_point_foot_zero_step_only_at_the_ankle() -> None:
    """Sec. 5.6.1: d_0 = 0 for the point foot: ICP exactly on the ankle is 0-step capturable, 1e-9 m off is not."""
    m = MODELS["point_foot"]
    assert m.steps_to_capture(just_stepped_state(m, 0.0, 0.0)) == 0
    assert m.steps_to_capture(just_stepped_state(m, 1e-9, 0.0)) == 1


def test_finite_foot_zero_step_iff_icp_in_foot() -> None:
    """Corollary 2: 0-step capturable iff the ICP lies in the stance foot, checked on a grid against Foot.contains."""
    m = MODELS["finite_foot"]
    yaw = 0.4
    xs = np.linspace(-0.3, 0.3, 41)
    pts = np.array([(x, y) for x in xs for y in xs])
    local = pts @ cap.foot.rotation(yaw)  # world -> foot frame (ankle at origin): R^T p, row-wise p @ R
    inside = m.foot.contains(local, tol=0.0)
    s = cap.State(com=pts, com_velocity=(0.0, 0.0), foot_yaw=yaw)
    res = m.is_capturable(s, 0)
    assert np.array_equal(res, inside)
    assert inside.any() and not inside.all()


def test_reaction_mass_zero_step_iff_within_lunge_margin_of_foot() -> None:
    """Sec. 7.5.1: 0-step capturable iff dist(ICP, foot) <= |dr_CMP*|_max (any direction, not just the toe)."""
    m = MODELS["reaction_mass"]
    dl = m.lunge_offset_max
    # beside the foot (the side edge y = 0.05 of the anthropomorphic rectangle), yaw 0
    for extra, expected in ((-EPS, True), (EPS, False)):
        s = cap.State(com=(0.05, 0.05 + dl + extra), com_velocity=(0.0, 0.0))
        assert m.is_capturable(s, 0) is expected
        assert (m.steps_to_capture(s) == 0) is expected
    # behind the heel (x = -0.05)
    for extra, expected in ((-EPS, True), (EPS, False)):
        s = cap.State(com=(-0.05 - dl - extra, 0.0), com_velocity=(0.0, 0.0))
        assert m.is_capturable(s, 0) is expected


# ---------------------------------------------------------------------------- consistency and symmetry

@pytest.mark.parametrize("name", MODEL_NAMES)
@HYP
@given(data=st.data())
def test_steps_to_capture_consistent_with_is_capturable(name: str, data: st.DataObject) -> None:
    """N = steps_to_capture(s): is_capturable(s, N) and not is_capturable(s, N - 1); None iff not inf-capturable.

    (is_capturable is decided from the same step count so that the two agree even at round-off; the test
    guards that contract. Its agreement with the paper's d_N is checked independently above, and the step
    count against brute force below.)"""
    m = MODELS[name]
    s = data.draw(general_states(m))
    assume(boundary_slack(m, s) > 1e-9)
    n = m.steps_to_capture(s)
    if n is None:
        assert not m.is_capturable(s, math.inf)
        assert not m.is_capturable(s, 50)
        return
    assert isinstance(n, int) and n >= 0
    assert m.is_capturable(s, n)
    assert m.is_capturable(s, math.inf)
    assert m.is_capturable(s, n + 3)
    if n > 0:
        assert not m.is_capturable(s, n - 1)


@pytest.mark.parametrize("name", MODEL_NAMES)
@HYP
@given(data=st.data(), rot=angle, shift=st.tuples(st.floats(-5, 5), st.floats(-5, 5)))
def test_invariant_under_rigid_motion(name: str, data: st.DataObject, rot: float, shift: tuple[float, float]) -> None:
    """Rotating and translating the whole state (State.transformed) does not change capturability."""
    m = MODELS[name]
    s = data.draw(general_states(m))
    assume(boundary_slack(m, s) > 1e-8)
    t = s.transformed(rot, shift)
    assert m.steps_to_capture(t) == m.steps_to_capture(s)
    np.testing.assert_allclose(m.icp(t), m.icp(s) @ cap.foot.rotation(rot).T + shift, atol=1e-12)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_array_states_match_single_states(name: str) -> None:
    """A (4, 5) batch gives the same answers as looping over its 20 single states."""
    m = MODELS[name]
    rng = np.random.default_rng(7)
    shape = (4, 5)
    s = cap.State(com=rng.uniform(-0.5, 0.5, shape + (2,)), com_velocity=rng.uniform(-2, 2, shape + (2,)),
                  ankle=rng.uniform(-0.2, 0.2, shape + (2,)), foot_yaw=rng.uniform(-3, 3, shape),
                  time_since_step=rng.uniform(0, 0.5, shape))
    n = m.steps_to_capture(s)
    assert n.shape == shape and n.dtype == np.int64
    caps = {k: m.is_capturable(s, k) for k in (0, 1, 2, 3, math.inf)}
    values = set()
    for idx in np.ndindex(shape):
        single = m.steps_to_capture(s[idx])
        expected = cap.NOT_CAPTURABLE if single is None else single
        assert n[idx] == expected
        values.add(expected)
        for k, arr in caps.items():
            assert arr[idx] == m.is_capturable(s[idx], k)
    assert len(values) >= 3  # the batch covers several answers (not a vacuous comparison)


def test_broadcasting_state_fields() -> None:
    """A single com against a batch of ankles broadcasts like numpy."""
    m = MODELS["finite_foot"]
    ankles = np.array([[0.0, 0.0], [0.5, 0.0], [2.0, 0.0]])
    s = cap.State(com=(0.3, 0.0), com_velocity=(0.0, 0.0), ankle=ankles)
    n = m.steps_to_capture(s)
    assert s.shape == (3,)
    for i in range(3):
        assert n[i] == (lambda v: cap.NOT_CAPTURABLE if v is None else v)(
            m.steps_to_capture(cap.State(com=(0.3, 0.0), com_velocity=(0.0, 0.0), ankle=ankles[i])))


# ---------------------------------------------------------------------------- mid-swing states

def key(v: int | None) -> int:
    """Order steps_to_capture results: None (not capturable) after every N."""
    return 10**9 if v is None else v


def _icp_forward(xi0: np.ndarray, cop: np.ndarray, t: float, omega0: float) -> np.ndarray:
    return (xi0 - cop) * math.exp(omega0 * t) + cop  # eq. (13)/(22), by hand


@pytest.mark.parametrize("name", ["point_foot", "finite_foot"])
@pytest.mark.parametrize("frac", [0.0, 0.3, 0.7, 1.0])
def test_mid_swing_state_on_optimal_path_has_same_steps(name: str, frac: float) -> None:
    """A just-stepped state (ICP at D along the toe) followed for t = frac*dt_s with the CoP at the toe
    (the optimal strategy, Sec. 6.5.2) gives a mid-swing state with time_since_step = t that needs
    exactly as many steps, on both sides of every threshold d_N."""
    m = MODELS[name]
    direction, ankle = 0.9, np.array([0.1, 0.2])
    t = frac * m.dt_step
    for n in range(5):
        for dist in (m.capture_limit(n) - EPS, m.capture_limit(n) + EPS):
            if dist <= 0:
                continue
            s0 = just_stepped_state(m, dist, direction, ankle)
            toe = ankle + m.r_max * unit(direction)
            xi_t = _icp_forward(s0.com, toe, t, m.omega0)
            s_t = s0.replace(com=xi_t, time_since_step=t)
            assert m.steps_to_capture(s_t) == m.steps_to_capture(s0)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_mid_swing_moved_back_icp_is_never_better(name: str) -> None:
    """The mid-swing state reached from a just-stepped state (any CoP in the foot held for t) is reachable
    from it, so it needs at least as many steps; a mid-swing state with the *same* ICP as a just-stepped one
    needs at most as many (less waiting), and once a step is allowed, waiting longer changes nothing."""
    m = MODELS[name]
    rng = np.random.default_rng(3)
    foot = m.foot_or_none
    checked = 0
    for _ in range(300):
        xi = rng.uniform(-0.7, 0.7, 2)
        yaw = rng.uniform(-3, 3)
        t = rng.uniform(0, m.dt_step)
        lunge = cap.Lunge.used() if rng.uniform() < 0.5 else cap.Lunge.available()  # (both kept during the hold)
        s0 = cap.State(com=xi, com_velocity=(0.0, 0.0), foot_yaw=yaw, lunge=lunge)
        cop = np.zeros(2) if foot is None else foot.placed((0.0, 0.0), yaw)[rng.integers(len(foot.vertices))]
        s_t = s0.replace(com=_icp_forward(xi, cop, t, m.omega0), time_since_step=t)
        s_same = s0.replace(time_since_step=t)
        if min(boundary_slack(m, x) for x in (s0, s_t, s_same)) < 1e-9:
            continue
        n0, nt, ns = (m.steps_to_capture(x) for x in (s0, s_t, s_same))
        assert key(nt) >= key(n0)
        assert key(ns) <= key(n0)
        later = s0.replace(time_since_step=m.dt_step + rng.uniform(0, 1))
        assert m.steps_to_capture(later) == m.steps_to_capture(s0.replace(time_since_step=m.dt_step))
        checked += 1
    assert checked > 250


# ---------------------------------------------------------------------------- lunge semantics

@pytest.mark.parametrize("name", ["reaction_mass", "reaction_mass_point_foot"])
def test_used_lunge_equals_model_without_reaction_mass(name: str) -> None:
    m = MODELS[name]
    base = m.without_reaction_mass()
    rng = np.random.default_rng(11)
    shape = (200,)
    s = cap.State(com=rng.uniform(-0.6, 0.6, shape + (2,)), com_velocity=rng.uniform(-1.5, 1.5, shape + (2,)),
                  foot_yaw=rng.uniform(-3, 3, shape), time_since_step=rng.uniform(0, 0.4, shape), lunge=cap.Lunge.used())
    np.testing.assert_array_equal(m.steps_to_capture(s), base.steps_to_capture(s))
    # with the lunge available, never worse (the lunge may simply not be used)
    avail = m.steps_to_capture(s.replace(lunge=cap.Lunge.available()))
    used = m.steps_to_capture(s)
    bad = 10**9
    assert np.all(np.where(avail < 0, bad, avail) <= np.where(used < 0, bad, used))
    assert np.any(np.where(avail < 0, bad, avail) < np.where(used < 0, bad, used))


def _icp_under_lunge(xi0: np.ndarray, cop: np.ndarray, offset: np.ndarray, duration: float, t: float, w: float) -> np.ndarray:
    """ICP after t with the CoP fixed and a bang-bang CMP (eq. 30, 36), composed piece by piece by hand."""
    xi = xi0
    for a, b, sign in ((0.0, duration, 1.0), (duration, 2 * duration, -1.0), (2 * duration, math.inf, 0.0)):
        lo, hi = a, min(b, t)
        if hi > lo:
            xi = _icp_forward(xi, cop + sign * offset, hi - lo, w)
    return xi


@pytest.mark.parametrize("name", ["reaction_mass", "reaction_mass_point_foot"])
@pytest.mark.parametrize("frac", [0.0, 0.25, 0.6, 1.0])
def test_lunge_in_progress_on_optimal_path_has_same_steps(name: str, frac: float) -> None:
    """Sec. 7.5.2: from a just-stepped state the optimal strategy lunges at once toward the ICP with the CoP
    at the toe. Following it for t = frac*dt_s (Appendix B: the 0.4 s lunge outlasts the 0.3 s step) gives a
    state with a lunge in progress that needs exactly as many steps as the just-stepped one.

    Exception: with a point foot and D < d_0 the full lunge overshoots the ankle (0-step capture then needs a
    weaker lunge), so that single case is checked separately below."""
    m = MODELS[name]
    direction, ankle = -0.6, np.array([-0.4, 0.25])
    t = frac * m.dt_step
    off = m.tau_hip_max / (m.mass * m.g) * unit(direction)  # CMP displacement of the first bang, toward the ICP
    toe = ankle + m.r_max * unit(direction)
    for n in range(5):
        for dist in (m.capture_limit(n) - EPS, m.capture_limit(n) + EPS):
            s0 = just_stepped_state(m, dist, direction, ankle)
            xi_t = _icp_under_lunge(s0.com, toe, off, m.dt_rm_max, t, m.omega0)
            s_t = s0.replace(com=xi_t, time_since_step=t, time=5.0 + t,
                             lunge=cap.Lunge.in_progress(start_time=5.0, direction=direction))
            if n == 0 and dist < m.capture_limit(0) and not m.has_foot:
                assert m.steps_to_capture(s0) == 0
                assert m.steps_to_capture(s_t) == 1  # the full lunge overshoots the point foot by EPS
                continue
            assert m.steps_to_capture(s_t) == m.steps_to_capture(s0)


def test_lunge_in_progress_effective_icp_and_finished_lunge() -> None:
    """The effective ICP is r_ic - rho (models.py): at elapsed 0 toward the ICP it is the available lunge's
    best point; after 2*dt_rm the lunge in progress is equivalent to a used one."""
    m = MODELS["reaction_mass"]
    d = m.dt_rm_max
    s = cap.State(com=(0.5, 0.1), com_velocity=(0.3, 0.0), foot_yaw=0.2, time=1.0,
                  lunge=cap.Lunge.in_progress(start_time=0.9, direction=2.0))
    xi, radius, _ = m._effective_icp(s)
    off = m.tau_hip_max / (m.mass * m.g) * unit(2.0)
    rho = dyn.lunge_remaining_effect(0.1, d, off, m.omega0)
    np.testing.assert_allclose(xi[0], m.icp(s) - rho, atol=1e-15)
    assert radius[0] == 0.0
    rng = np.random.default_rng(5)
    for _ in range(100):
        st_ = cap.State(com=rng.uniform(-0.6, 0.6, 2), com_velocity=rng.uniform(-1, 1, 2), foot_yaw=rng.uniform(-3, 3),
                        time_since_step=rng.uniform(0, 0.4), time=3.0,
                        lunge=cap.Lunge.in_progress(start_time=3.0 - 2 * d - rng.uniform(0, 1), direction=rng.uniform(-3, 3)))
        assert m.steps_to_capture(st_) == m.steps_to_capture(st_.replace(lunge=cap.Lunge.used()))


def test_partial_lunge_torque_and_duration() -> None:
    """A weaker/shorter lunge in progress shifts the effective ICP by its own remaining effect. Midway through
    the first bang what remains is the rest of the first bang (+) and the whole payback bang (-):
    rho = tau/(m g) [(1 - e^{-w(d - te)}) - (e^{-w(d - te)} - e^{-w(2d - te)})], negative here."""
    m = MODELS["reaction_mass"]
    lunge = cap.Lunge.in_progress(start_time=0.0, direction=0.0, torque=50.0, duration=0.1)
    s = cap.State(com=(0.4, 0.0), com_velocity=(0.0, 0.0), time=0.05, lunge=lunge)
    xi, _, _ = m._effective_icp(s)
    rho = dyn.lunge_remaining_effect(0.05, 0.1, (50.0 / (m.mass * m.g), 0.0), m.omega0)
    np.testing.assert_allclose(xi[0], [0.4 - rho[0], 0.0], atol=1e-15)
    w, te, d = m.omega0, 0.05, 0.1
    hand = 50.0 / (m.mass * m.g) * ((1 - math.exp(-w * (d - te))) - (math.exp(-w * (d - te)) - math.exp(-w * (2 * d - te))))
    assert rho[0] == pytest.approx(hand, rel=1e-13)
    assert hand < 0  # the payback phase still lies ahead: the effective ICP is *ahead* of the ICP


# ---------------------------------------------------------------------------- brute force (Theorem 2)

def _brute_force_steps(m: cap.GaitModel, s: cap.State, margin: float) -> int | None | str:
    """Steps to capture by brute force over constant CoPs and step times (Theorem 2, Corollary 1).

    Any CoP history is equivalent to a constant CoP c in the foot, so the effective ICPs reachable when stepping
    at time s >= t_r are (xi - c) e^{w s} + c, widened by the available lunge's disk (radius dl e^{w s}). The state
    is N-step capturable iff one of them is within l_max + d_{N-1} (26a) of the ankle (Sec. 6.6.3, 7.6.3).
    Returns "skip" when the sampled distance is within ``margin`` of a threshold.
    """
    xi, radius, b = m._effective_icp(s)
    xi, radius = xi[0], float(radius[0])
    ankle, yaw, tss = b["ankle"][0], float(b["foot_yaw"][0]), float(b["time_since_step"][0])
    foot = m.foot_or_none
    if foot is None:
        cops = ankle[None, :]
        d_foot = float(np.linalg.norm(xi - ankle))
    else:
        verts = foot.placed(ankle, yaw)
        nxt = np.roll(verts, -1, axis=0)
        u = np.linspace(0.0, 1.0, 40, endpoint=False)[:, None, None]
        cops = (verts[None] * (1 - u) + nxt[None] * u).reshape(-1, 2)
        # signed distance of the effective ICP to the foot boundary (negative inside), sampled boundary
        local = (xi - ankle) @ cap.foot.rotation(yaw)
        d_foot = float(np.linalg.norm(cops - xi, axis=1).min()) * (-1.0 if foot.contains(local, tol=0.0) else 1.0)
    if abs(d_foot - radius) < margin:
        return "skip"
    if d_foot <= radius:
        return 0
    t_r = max(0.0, m.dt_step - tss)
    grow = math.exp(m.omega0 * t_r) * np.geomspace(1.0, 100.0, 1000)  # e^{w s}, s >= t_r
    pts = (xi - cops)[:, None, :] * grow[None, :, None] + cops[:, None, :]
    dist = np.maximum(np.linalg.norm(pts - ankle, axis=-1) - radius * grow[None, :], 0.0).min()
    limits = [m._d_no_lunge(k) for k in range(60)]
    for k, lim in enumerate(limits):
        if abs(dist - m.l_max - lim) < margin:
            return "skip"
        if dist <= m.l_max + lim:
            return k + 1
    if abs(dist - m.l_max - m._d_no_lunge(math.inf)) < margin:
        return "skip"
    return None


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_steps_to_capture_matches_brute_force(name: str) -> None:
    """300 random general states per model (mid-swing, any yaw, lunge available/used/in progress):
    the wedge construction of models.py agrees with brute force over constant CoPs and step times."""
    m = MODELS[name]
    rng = np.random.default_rng(2024)
    compared = 0
    answers = set()
    for _ in range(300):
        time = 1.0
        if m.has_reaction_mass:
            status = rng.choice(["available", "used", "in_progress"])
            lunge = (cap.Lunge.in_progress(start_time=time - rng.uniform(0, 0.5), direction=rng.uniform(-3, 3))
                     if status == "in_progress" else cap.Lunge(str(status)))  # type: ignore[arg-type]
        else:
            lunge = cap.Lunge.available()
        scale = rng.choice([0.2, 1.0])  # some states close to the ankle, slow, to reach the 0-step branch
        s = cap.State(com=scale * rng.uniform(-0.6, 0.6, 2), com_velocity=scale * rng.uniform(-1.2, 1.2, 2),
                      ankle=scale * rng.uniform(-0.3, 0.3, 2),
                      foot_yaw=rng.uniform(-3, 3), time_since_step=rng.uniform(0, 0.5), lunge=lunge, time=time)
        bf = _brute_force_steps(m, s, margin=2e-3)
        if bf == "skip":
            continue
        assert m.steps_to_capture(s) == bf
        answers.add(bf)
        compared += 1
    assert compared > 200
    assert {1, 2, 3, None} <= answers
    if m.has_foot:
        assert 0 in answers  # the 0-step branch is exercised too


@pytest.mark.parametrize("name", ["reaction_mass", "reaction_mass_point_foot"])
@HYP
@given(data=st.data(), direction=angle, torque_frac=st.floats(0.05, 1.0), elapsed=st.floats(0.0, 0.5))
def test_available_lunge_is_at_least_as_good_as_any_lunge_started_now(name: str, data: st.DataObject, direction: float,
                                                                       torque_frac: float, elapsed: float) -> None:
    """An available lunge may be used at once in any direction with any torque <= tau_hip_max, so the state with
    the lunge available needs no more steps than the same state with such a lunge just started; and a lunge
    already over (elapsed >= its 2 bangs) is the same as a used one."""
    m = MODELS[name]
    s = data.draw(general_states(m)).replace(lunge=cap.Lunge.available())
    started = s.replace(lunge=cap.Lunge.in_progress(start_time=s.time, direction=direction, torque=torque_frac * m.tau_hip_max))
    assume(min(boundary_slack(m, s), boundary_slack(m, started)) > 1e-9)
    assert key(m.steps_to_capture(s)) <= key(m.steps_to_capture(started))
    d = math.sqrt(m.inertia * m.theta_max / (torque_frac * m.tau_hip_max))
    over = s.replace(lunge=cap.Lunge.in_progress(start_time=s.time - 2 * d - elapsed, direction=direction,
                                                 torque=torque_frac * m.tau_hip_max))
    used = s.replace(lunge=cap.Lunge.used())
    assume(boundary_slack(m, used) > 1e-9)
    assert m.steps_to_capture(over) == m.steps_to_capture(used)


@pytest.mark.parametrize("name", ["finite_foot", "reaction_mass"])
def test_cop_inside_foot_is_accepted_and_irrelevant(name: str) -> None:
    """Theorem 2: the analysis does not depend on the current CoP; any CoP in the (rotated, translated) foot is
    accepted and gives the same answer, also after State.transformed."""
    m = MODELS[name]
    rng = np.random.default_rng(9)
    for _ in range(30):
        yaw, ankle = rng.uniform(-3, 3), rng.uniform(-1, 1, 2)
        s = cap.State(com=ankle + rng.uniform(-0.5, 0.5, 2), com_velocity=rng.uniform(-1, 1, 2), ankle=ankle, foot_yaw=yaw)
        w = rng.dirichlet(np.ones(len(m.foot.vertices)))
        cop = w @ m.foot.placed(ankle, yaw)
        with_cop = s.replace(cop=cop)
        assert m.steps_to_capture(with_cop) == m.steps_to_capture(s)
        moved = with_cop.transformed(rng.uniform(-3, 3), rng.uniform(-2, 2, 2))
        m.check_state(moved)  # the CoP is still inside the moved foot
        assert m.steps_to_capture(moved) == m.steps_to_capture(s) or boundary_slack(m, s) < 1e-9

"""Compiled steps_to_capture / is_capturable kernels (capturability._fast_capture) against the numpy reference.

Expected values on the edge classes come from the paper's closed forms: a state just after a
step, foot optimally oriented, ICP at distance exactly d_N (eq. 16, 26a, 45b) along the toe
direction is N-step capturable and not (N-1)-step capturable; beyond d_inf it is not capturable.
"""

from __future__ import annotations

import math
import os
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import capturability as cap
from capturability import _compiled, _fast_capture

sys.path.insert(0, str(Path(__file__).resolve().parent))
from region_helpers import numpy_path  # noqa: E402

pytest.importorskip("numba", reason="numba not installed: the compiled kernels are optional")

# The test session compiles the kernels at their first use instead of answering with the numpy path
# while they compile (capturability._compiled), so that no compiled-vs-numpy comparison of any test
# module compares the numpy path with itself. Set at collection, before any test runs.
os.environ.setdefault("CAPTURABILITY_JIT", "sync")

ANTHRO = cap.presets.anthropomorphic()
MODELS = [ANTHRO.point_foot(), ANTHRO.without_reaction_mass(), ANTHRO, ANTHRO.reaction_mass_point_foot()]
if cap.presets.find_shared_data() is not None:  # the 35-vertex foot of the authors' GUI
    FIG = cap.presets.paper_figures()
    MODELS += [FIG, FIG.without_reaction_mass(), FIG.point_foot()]
IDS = [f"{m.name}-{len(m.foot.vertices) if m.has_foot else 0}v" for m in MODELS]
LUNGES = ["available", "used", "in_progress"]


@pytest.fixture(scope="module", autouse=True)
def compiled() -> None:
    assert _compiled.wait("_fast_capture") is not None, "the compiled kernels did not load"


def reference(model: cap.GaitModel, state: cap.State) -> np.ndarray:
    with numpy_path():
        return model._steps_flat(state)


def lunge_of(kind: str) -> cap.Lunge:
    return cap.Lunge.in_progress(start_time=0.0, direction=0.4) if kind == "in_progress" else cap.Lunge(kind)  # type: ignore[arg-type]


def random_states(model: cap.GaitModel, rng: np.random.Generator, n: int, lunge: str, kind: str) -> cap.State:
    z, w = model.z0, model.omega0
    dt = model.dt_step
    tss = {"just_stepped": np.zeros(n), "mid_swing": rng.uniform(0, dt, n), "step_allowed": dt + rng.uniform(0, 0.2, n),
           "mixed": rng.choice([0.0, dt], n) * rng.integers(0, 2, n) + rng.uniform(0, 1.5 * dt, n) * rng.integers(0, 2, n)}[kind]
    return cap.State(com=rng.normal(0, 0.1 * z, (n, 2)), com_velocity=rng.normal(0, 0.5 * z * w, (n, 2)),
                     ankle=rng.normal(0, 0.2 * z, (n, 2)), foot_yaw=rng.uniform(-math.pi, math.pi, n), time_since_step=tss,
                     lunge=lunge_of(lunge), time=0.3 * model.dt_step)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
@pytest.mark.parametrize("lunge", LUNGES)
def test_compiled_equals_numpy_on_random_batches(model: cap.GaitModel, lunge: str) -> None:
    if lunge == "in_progress" and not model.has_reaction_mass:
        pytest.skip("a lunge in progress needs a reaction-mass model")
    # just stepped, mid-swing, step allowed (exactly at dt_step and later), any yaw
    seed = zlib.crc32(f"{model.name}{model.r_max}{lunge}".encode())
    state = random_states(model, np.random.default_rng(seed), 2000, lunge, "mixed")
    tss = np.asarray(state.time_since_step)
    assert np.any(tss == 0) and np.any((tss > 0) & (tss < model.dt_step)) and np.any(tss == model.dt_step)
    fast = model._steps_flat(state)
    ref = reference(model, state)
    np.testing.assert_array_equal(fast, ref)
    # the sample covers the classes: 0-step (not for a point foot: the ICP is never exactly at the ankle),
    # several finite N, not capturable
    zero = {0} if model.has_foot or (model.has_reaction_mass and lunge == "available") else set()
    assert zero | {1, 2, cap.NOT_CAPTURABLE} <= set(np.unique(ref).tolist())
    cap_fast = model.is_capturable(state, 2)
    with numpy_path():
        cap_ref = model.is_capturable(state, 2)
    np.testing.assert_array_equal(cap_fast, cap_ref)


def test_broadcast_fields_and_batch_shape() -> None:
    rng = np.random.default_rng(3)
    state = cap.State(com=rng.normal(0, 0.1, (3, 1, 2)), com_velocity=rng.normal(0, 0.6, (1, 4, 2)),
                      foot_yaw=rng.uniform(-3, 3, 4), time_since_step=np.array([[0.0], [0.1], [0.5]]))
    for model in MODELS[:4]:
        fast = model.steps_to_capture(state)
        assert fast.shape == (3, 4)
        np.testing.assert_array_equal(fast.ravel(), reference(model, state))


def test_single_state_results_are_python_values() -> None:
    m = ANTHRO.without_reaction_mass()
    assert m.steps_to_capture(cap.State(com=(0, 0), com_velocity=(0, 0))) == 0
    assert m.steps_to_capture(cap.State(com=(0, 0), com_velocity=(20.0, 0))) is None
    assert isinstance(m.steps_to_capture(cap.State(com=(0, 0), com_velocity=(1.5, 0))), int)
    assert m.is_capturable(cap.State(com=(0, 0), com_velocity=(20.0, 0))) is False


def test_model_constants_are_cached_per_model() -> None:
    m = ANTHRO.without_reaction_mass()
    assert _fast_capture.model_data(m) is _fast_capture.model_data(m)
    np.testing.assert_array_equal(_fast_capture.model_data(m).table[:5], [m._d_no_lunge(i) for i in range(5)])


# -- hypothesis: batch = per state = numpy, and the edge classes ----------------------------------
def _limit(model: cap.GaitModel, n: float, lunge: str) -> float:
    if model.has_reaction_mass and lunge == "available":
        return model.capture_limit(n)
    if math.isinf(n):
        return model.capture_limit_inf() - model.lunge_offset_max
    return float(model._d_no_lunge(int(n)))


@st.composite
def edge_case(draw: st.DrawFn) -> tuple[cap.GaitModel, cap.State, int | None]:
    """A state of one edge class with its expected steps_to_capture (None: only compare paths)."""
    model = draw(st.sampled_from(MODELS))
    lunge = draw(st.sampled_from(["available", "used"] if model.has_reaction_mass else ["used"]))
    theta = draw(st.floats(-math.pi, math.pi))
    ankle = np.array(draw(st.tuples(st.floats(-2, 2), st.floats(-2, 2)))) * model.z0
    com_off = np.array(draw(st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3)))) * model.z0
    u = np.array([math.cos(theta), math.sin(theta)])
    foot = model.foot_or_none
    yaw = float(foot.optimal_yaw(theta)) if foot is not None else draw(st.floats(-3, 3))
    cls = draw(st.sampled_from(["at_limit", "beyond_limit", "inside_limit", "foot_edge", "at_infinity", "beyond_infinity"]))
    expected: int | None
    if cls in ("at_limit", "beyond_limit", "inside_limit"):
        n = draw(st.integers(0, 6))
        d = _limit(model, n, lunge)
        dd = d + {"at_limit": 0.0, "beyond_limit": 1e-7, "inside_limit": -1e-7}[cls] * model.z0
        icp = ankle + dd * u
        expected = n + 1 if cls == "beyond_limit" else n
        if cls == "inside_limit" and (dd < 0 or (n > 0 and dd <= _limit(model, n - 1, lunge))):
            expected = None
    elif cls in ("at_infinity", "beyond_infinity"):
        d = _limit(model, math.inf, lunge) * (1.0 if cls == "at_infinity" else 1 + 1e-7)
        icp = ankle + d * u
        expected = cap.INFINITE_STEPS if cls == "at_infinity" else cap.NOT_CAPTURABLE
    else:  # ICP on the foot's edge (or at the ankle of a point foot): already captured
        if foot is None:
            icp = ankle.copy()
        else:
            v = foot.vertices
            j = draw(st.integers(0, len(v) - 1))
            t = draw(st.floats(0, 1))
            local = v[j] + t * (v[(j + 1) % len(v)] - v[j])
            c, s = math.cos(yaw), math.sin(yaw)
            icp = ankle + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
        expected = 0
    state = cap.State(com=ankle + com_off, com_velocity=(icp - ankle - com_off) * model.omega0, ankle=ankle, foot_yaw=yaw,
                      time_since_step=0.0, lunge=cap.Lunge(lunge))  # type: ignore[arg-type]
    return model, state, expected


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edge_case())
def test_edge_classes(case: tuple[cap.GaitModel, cap.State, int | None]) -> None:
    model, state, expected = case
    fast = int(model._steps_flat(state)[0])
    ref = int(reference(model, state)[0])
    assert fast == ref
    if expected is not None:
        assert fast == expected


@st.composite
def batch_case(draw: st.DrawFn) -> tuple[cap.GaitModel, cap.State]:
    model = draw(st.sampled_from(MODELS))
    lunge = draw(st.sampled_from(LUNGES if model.has_reaction_mass else ["available", "used"]))
    n = draw(st.integers(1, 12))
    seed = draw(st.integers(0, 2**32 - 1))
    kind = draw(st.sampled_from(["just_stepped", "mid_swing", "step_allowed", "mixed"]))
    state = random_states(model, np.random.default_rng(seed), n, lunge, kind)
    if draw(st.booleans()):  # mix in states near the foot (the 0-step test's slow branch)
        b = state.broadcast()
        icp = b["ankle"] + np.random.default_rng(seed + 1).normal(0, model.r_max + 0.01, (n, 2))
        state = state.replace(com_velocity=(icp - b["com"]) * model.omega0)
    return model, state


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(batch_case())
def test_batch_equals_per_state_equals_numpy(case: tuple[cap.GaitModel, cap.State]) -> None:
    model, state = case
    batch = model.steps_to_capture(state)
    singles = [model.steps_to_capture(state[i]) for i in range(state.shape[0])]
    code = {None: cap.NOT_CAPTURABLE, math.inf: cap.INFINITE_STEPS}
    np.testing.assert_array_equal(batch, [code.get(s, s) for s in singles])  # type: ignore[call-overload]
    np.testing.assert_array_equal(batch, reference(model, state))


def test_overflowing_states_are_not_capturable() -> None:
    """A state whose ICP overflows to inf (finite inputs) is not capturable, not a crash or garbage."""
    for model in MODELS[:4]:
        s = cap.State(com=[(1.7e308, 0.0), (0.0, 0.0), (1e308, 1e308)], com_velocity=[(0.0, 0.0), (0.0, 0.0), (1e308, 1e308)],
                      ankle=[(-1.7e308, 0.0), (0.0, 0.0), (-1e308, -1e308)], foot_yaw=[0.0, 0.0, 0.3])
        assert model.steps_to_capture(s).tolist() == [cap.NOT_CAPTURABLE, 0, cap.NOT_CAPTURABLE]

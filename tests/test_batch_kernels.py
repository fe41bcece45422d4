"""The batch paths of steps_to_capture / is_capturable (issue 9) against the numpy reference path.

The compiled point-foot kernel works in chunks of ``_fast_capture.CHUNK`` states with separate
passes (distance, k, decision, N of the pending states) and computes k = e^{omega0 t_r} - 1 once
per run of equal ``time_since_step``; ``is_capturable(state, inf)`` stops at the decision. The
tests aim at what could break there: sizes around the chunk length, broadcast fields, runs and
alternations of time_since_step (also >= dt_step), the edge classes at the limits of the paper's
closed forms (eq. 16, 17, 26a, 45b) and the validation at the API edge.
"""

from __future__ import annotations

import math
import os
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import capturability as cap
from capturability import _compiled, _fast_capture
from capturability import _validate as v

sys.path.insert(0, str(Path(__file__).resolve().parent))
from region_helpers import numpy_path  # noqa: E402

pytest.importorskip("numba", reason="numba not installed: the compiled kernels are optional")
os.environ.setdefault("CAPTURABILITY_JIT", "sync")  # compiled path from the first call (see test_fast_capture)

ANTHRO = cap.presets.anthropomorphic()
MODELS = [ANTHRO.point_foot(), ANTHRO.reaction_mass_point_foot(), ANTHRO.without_reaction_mass(), ANTHRO]
IDS = [m.name for m in MODELS]
CHUNK = _fast_capture.CHUNK


@pytest.fixture(scope="module", autouse=True)
def compiled() -> None:
    assert _compiled.wait("_fast_capture") is not None, "the compiled kernels did not load"


def both(model: cap.GaitModel, state: cap.State, n: float = math.inf) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(compiled steps, numpy steps, compiled is_capturable(n), numpy is_capturable(n))."""
    fast, fast_cap = model.steps_to_capture(state), model.is_capturable(state, n)
    with numpy_path():
        ref, ref_cap = model.steps_to_capture(state), model.is_capturable(state, n)
    return np.asarray(fast), np.asarray(ref), np.asarray(fast_cap), np.asarray(ref_cap)


def tss_pattern(kind: str, n: int, dt: float, rng: np.random.Generator) -> np.ndarray:
    if kind == "zeros":
        return np.zeros(n)
    if kind == "runs":  # runs of equal values, some at and beyond dt_step
        vals = rng.choice([0.0, 0.3 * dt, dt, 1.7 * dt, 0.0], size=max(1, n // 37 + 1))
        return np.repeat(vals, 37)[:n]
    if kind == "alternating":
        return np.where(np.arange(n) % 2 == 0, 0.0, 0.5 * dt)
    return rng.uniform(0.0, 2.0 * dt, n)  # every value distinct


def random_state(model: cap.GaitModel, n: int, tss: np.ndarray, lunge: cap.Lunge, rng: np.random.Generator) -> cap.State:
    z, w = model.z0, model.omega0
    return cap.State(com=rng.normal(0, 0.1 * z, (n, 2)), com_velocity=rng.normal(0, 0.5 * z * w, (n, 2)),
                     ankle=rng.normal(0, 0.1 * z, (n, 2)), foot_yaw=rng.uniform(-math.pi, math.pi, n),
                     time_since_step=tss, lunge=lunge, time=0.2 * model.dt_step)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
@pytest.mark.parametrize("size", [1, CHUNK - 1, CHUNK, CHUNK + 1, 3 * CHUNK + 7])
@pytest.mark.parametrize("pattern", ["zeros", "runs", "alternating", "uniform"])
def test_chunks_and_time_since_step_runs_equal_numpy(model: cap.GaitModel, size: int, pattern: str) -> None:
    rng = np.random.default_rng(size * 31 + len(pattern))
    lunge = cap.Lunge.in_progress(0.0, 0.7) if model.has_reaction_mass and pattern == "runs" else cap.Lunge.used()
    state = random_state(model, size, tss_pattern(pattern, size, model.dt_step, rng), lunge, rng)
    fast, ref, fast_cap, ref_cap = both(model, state)
    np.testing.assert_array_equal(fast, ref)
    np.testing.assert_array_equal(fast_cap, ref_cap)
    np.testing.assert_array_equal(fast_cap, ref != cap.NOT_CAPTURABLE)
    for n in (0, 1, 3):
        np.testing.assert_array_equal(model.is_capturable(state, n), (ref >= 0) & (ref <= n))
    if size > CHUNK:  # the sample covers 0 (not for a point foot), several finite N and not capturable
        assert {1, 2, cap.NOT_CAPTURABLE} <= set(np.unique(ref).tolist())


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_broadcast_fields_across_chunks(model: cap.GaitModel) -> None:
    """Length-1 fields (one ankle, one time_since_step, one yaw) broadcast over more than a chunk."""
    rng = np.random.default_rng(5)
    n = 2 * CHUNK + 3
    for tss in (0.0, 0.4 * model.dt_step, model.dt_step):
        state = cap.State(com=rng.normal(0, 0.1, (n, 2)), com_velocity=rng.normal(0, 1.2, (n, 2)), ankle=(0.05, -0.02),
                          foot_yaw=0.3, time_since_step=tss, lunge=cap.Lunge.available())
        fast, ref, fast_cap, ref_cap = both(model, state)
        np.testing.assert_array_equal(fast, ref)
        np.testing.assert_array_equal(fast_cap, ref_cap)
    # and a single com/velocity against many ankles
    state = cap.State(com=(0.0, 0.0), com_velocity=(0.8, 0.1), ankle=rng.normal(0, 0.4, (n, 2)), time_since_step=rng.uniform(0, 0.5, n))
    fast, ref, fast_cap, ref_cap = both(model, state)
    np.testing.assert_array_equal(fast, ref)
    np.testing.assert_array_equal(fast_cap, ref_cap)


def _limit(model: cap.GaitModel, n: float, lunge: str) -> float:
    """d_n (m) for a state just after a step: (16)/(26a), with the lunge margin (41)/(44)/(45b) when available."""
    if model.has_reaction_mass and lunge == "available":
        return model.capture_limit(n)
    if math.isinf(n):
        return model.capture_limit_inf() - model.lunge_offset_max
    return float(model._d_no_lunge(int(n)))


@st.composite
def edge_batch(draw: st.DrawFn) -> tuple[cap.GaitModel, cap.State, np.ndarray]:
    """A batch (longer than a chunk) of just-stepped states on the edge classes, with expected N.

    ICP exactly at d_N, 1e-7 z0 beyond, at d_inf and beyond it along the toe direction with the
    foot optimally oriented, on the foot's edge (at the ankle for a point foot): already captured.
    """
    model = draw(st.sampled_from(MODELS))
    lunge = draw(st.sampled_from(["available", "used"] if model.has_reaction_mass else ["used"]))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    size = CHUNK + draw(st.integers(1, 40))
    theta = rng.uniform(-math.pi, math.pi, size)
    u = np.stack([np.cos(theta), np.sin(theta)], -1)
    foot = model.foot_or_none
    yaw = np.array([foot.optimal_yaw(t) for t in theta]) if foot is not None else rng.uniform(-3, 3, size)
    ankle = rng.uniform(-2, 2, (size, 2)) * model.z0
    cls = rng.integers(0, 5, size)
    n_lim = rng.integers(0, 7, size)
    d_n = np.array([_limit(model, int(k), lunge) for k in n_lim])
    d_inf = _limit(model, math.inf, lunge)
    dist = np.select([cls == 0, cls == 1, cls == 2, cls == 3], [d_n, d_n + 1e-7 * model.z0, np.full(size, d_inf),
                                                              np.full(size, d_inf * (1 + 1e-7))], 0.0)
    expected = np.select([cls == 0, cls == 1, cls == 2, cls == 3], [n_lim, n_lim + 1, np.full(size, cap.INFINITE_STEPS),
                                                                  np.full(size, cap.NOT_CAPTURABLE)], 0)
    icp = ankle + dist[:, None] * u
    if foot is not None:  # class 4: on the edge of the foot (vertices included)
        vtx = foot.vertices
        j = rng.integers(0, len(vtx), size)
        t = rng.choice([0.0, 0.5, 1.0], size)
        local = vtx[j] + t[:, None] * (np.roll(vtx, -1, axis=0)[j] - vtx[j])
        c, s = np.cos(yaw), np.sin(yaw)
        edge = ankle + np.stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]], -1)
        icp = np.where((cls == 4)[:, None], edge, icp)
    com = ankle + rng.uniform(-0.3, 0.3, (size, 2)) * model.z0
    state = cap.State(com=com, com_velocity=(icp - com) * model.omega0, ankle=ankle, foot_yaw=yaw, time_since_step=0.0,
                      lunge=cap.Lunge(lunge))  # type: ignore[arg-type]
    return model, state, expected


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(edge_batch())
def test_edge_classes_in_a_batch(case: tuple[cap.GaitModel, cap.State, np.ndarray]) -> None:
    model, state, expected = case
    fast, ref, fast_cap, ref_cap = both(model, state)
    np.testing.assert_array_equal(fast, expected)
    np.testing.assert_array_equal(ref, expected)
    np.testing.assert_array_equal(fast_cap, expected != cap.NOT_CAPTURABLE)
    np.testing.assert_array_equal(ref_cap, fast_cap)
    n = 2
    np.testing.assert_array_equal(model.is_capturable(state, n), (expected >= 0) & (expected <= n))


def test_decision_only_path_codes() -> None:
    """exact=False writes 1 for every finite N >= 1 and keeps 0, -1 and INFINITE_STEPS."""
    rng = np.random.default_rng(11)
    for model in MODELS:
        state = random_state(model, 3 * CHUNK, tss_pattern("uniform", 3 * CHUNK, model.dt_step, rng), cap.Lunge.available(), rng)
        exact = _fast_capture.steps_flat(model, state)
        quick = _fast_capture.steps_flat(model, state, exact=False)
        np.testing.assert_array_equal(quick, np.where((exact >= 1) & (exact != cap.INFINITE_STEPS), 1, exact))


# -- validation at the API edge ---------------------------------------------------------------------
@pytest.mark.parametrize("field", ["com", "com_velocity", "ankle", "foot_yaw", "time_since_step"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_fields_are_typed_errors_naming_the_field(field: str, bad: float) -> None:
    n = 1000
    kw: dict[str, np.ndarray] = {"com": np.zeros((n, 2)), "com_velocity": np.ones((n, 2)), "ankle": np.zeros((n, 2)),
                                 "foot_yaw": np.zeros(n), "time_since_step": np.zeros(n)}
    kw[field][n // 2] = bad
    with pytest.raises(cap.errors.NonFiniteError) as info:
        cap.State(**kw)
    assert info.value.parameter == field and isinstance(info.value, ValueError)


def test_finite_values_whose_sum_overflows_are_accepted() -> None:
    """The finiteness check sums first; an overflowing sum of finite entries falls back to the entrywise test."""
    big = np.full((4, 2), 1.5e308)
    assert v.all_finite(big) and not v.all_finite(np.array([1.5e308, 1.5e308, math.nan]))
    s = cap.State(com=big, com_velocity=np.zeros((4, 2)), ankle=big)
    for model in MODELS:  # ICP at the ankle (com = ankle, at rest): 0-step capturable (Corollary 2)
        fast, ref, fast_cap, _ = both(model, s)
        assert fast.tolist() == ref.tolist() == [0, 0, 0, 0] and fast_cap.all()


def test_negative_time_and_bad_shapes_are_typed_errors() -> None:
    with pytest.raises(cap.errors.InvalidParameterError) as info:
        cap.State(com=np.zeros((3, 2)), com_velocity=np.zeros((3, 2)), time_since_step=[0.0, -1e-300, 0.1])
    assert info.value.parameter == "time_since_step"
    with pytest.raises(cap.errors.ShapeError) as shape:
        cap.State(com=np.zeros((3, 3)), com_velocity=np.zeros((3, 2)))
    assert shape.value.parameter == "com"
    with pytest.raises(cap.errors.ShapeError):
        cap.State(com=np.zeros((3, 2)), com_velocity=np.zeros((4, 2)))
    # -0.0 is a valid time since the step
    assert cap.State(com=(0, 0), com_velocity=(0, 0), time_since_step=-0.0).time_since_step == 0.0


def test_cos_sin_of_the_foot_kernel_agree_with_the_c_library() -> None:
    """The kernel's own cos/sin (Cody-Waite reduction, Taylor series) within 2 units in the last place."""
    rng = np.random.default_rng(2)
    a = np.concatenate([rng.uniform(-4, 4, 3000), rng.uniform(-_fast_capture.YAW_REDUCED_MAX, _fast_capture.YAW_REDUCED_MAX, 3000),
                        np.arange(-40, 41) * math.pi / 4, [0.0, -0.0, 1e-300, math.pi / 4 * (1 + 1e-16), _fast_capture.YAW_REDUCED_MAX]])
    got = np.array([_fast_capture._cos_sin(x) for x in a])
    assert np.max(np.abs(got[:, 0] - np.cos(a))) <= 2.3e-16
    assert np.max(np.abs(got[:, 1] - np.sin(a))) <= 2.3e-16


@pytest.mark.parametrize("scale", [1.0, 1e3, 1e6, 1e15])
def test_large_yaws_equal_numpy(scale: float) -> None:
    """Yaws beyond YAW_REDUCED_MAX take the library's cos/sin; any yaw gives the reference's answer."""
    rng = np.random.default_rng(int(scale) % 1000)
    model = ANTHRO
    n = CHUNK + 50
    state = random_state(model, n, np.zeros(n), cap.Lunge.available(), rng).replace(foot_yaw=rng.uniform(-scale, scale, n))
    fast, ref, fast_cap, ref_cap = both(model, state)
    np.testing.assert_array_equal(fast, ref)
    np.testing.assert_array_equal(fast_cap, ref_cap)

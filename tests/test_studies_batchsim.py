"""The vectorised push-recovery simulation (capturability.studies.batchsim) against the exact simulator.

Every push of a batch is also run through :func:`capturability.simulate` (the reference), one
at a time; steps, captured and fell must be identical and the capture and fall times equal
to 1e-9 s. The pushes cover the edge classes: no push (already captured), a tiny push, pushes
just below and above the theory's N-step thresholds m w0 d_N, a push beyond any capture, a
push far beyond DIVERGENCE_DISTANCE, and pushes at, before and after the earliest step time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import capturability as cap
from capturability.controllers import MinimumStepCapture
from capturability.simulation import Push, simulate
from capturability.studies import spec_from_dict
from capturability.studies.batchsim import simulate_pushes
from capturability.studies.kinds import run_mc_chunk

DURATION, CONTROL_DT = 1.6, 0.1
VARIANTS = ("point_foot", "finite_foot", "reaction_mass", "reaction_mass_point_foot")


def _pushes(model: cap.GaitModel, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    p = model.mass_value * model.omega0
    th = [p * model.capture_limit(n) for n in (1, 2)]
    mags = [0.0, 1e-3, th[0] * 0.97, th[0] * 1.03, th[1] * 0.98, th[1] * 1.02, p * model.capture_limit_inf() * 1.2, 1e160]
    mags += list(rng.uniform(0.0, 1.3 * p * model.capture_limit_inf(), 6))
    n = len(mags)
    ang = rng.uniform(-math.pi, math.pi, n)
    tss = np.tile([0.0, 0.5 * model.dt_step, model.dt_step, 2.0], n)[:n]
    imp = np.asarray(mags)[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    foot = model.foot_or_none
    yaw = np.asarray(foot.optimal_yaw(ang)) if foot is not None else np.zeros(n)
    return imp, yaw, tss


@pytest.mark.parametrize("name", VARIANTS)
def test_batch_simulation_is_the_exact_simulator(name: str) -> None:
    model = cap.presets.anthropomorphic().variant(name)
    imp, yaw, tss = _pushes(model, np.random.default_rng(VARIANTS.index(name)))
    out = simulate_pushes(model, imp, yaw, tss, DURATION, control_dt=CONTROL_DT)
    seen = set()
    for j in range(len(imp)):
        s0 = cap.State(com=(0.0, 0.0), com_velocity=(0.0, 0.0), foot_yaw=float(yaw[j]), time_since_step=float(tss[j]))
        tr = simulate(model, s0, MinimumStepCapture(), DURATION, [Push(0.0, impulse=imp[j])], control_dt=CONTROL_DT,
                      dt_sample=DURATION, fall_check_dt=max(CONTROL_DT, 0.05), stop_on_capture=True, after_fall=0.0)
        got = (int(out["steps"][j]), bool(out["captured"][j]), bool(out["fell"][j]))
        assert got == (tr.n_steps, tr.captured, tr.fell), f"push {j}: impulse {imp[j]}, tss {tss[j]}"
        for key, ref in (("capture_time", tr.capture_time), ("fall_time", tr.fall_time)):
            if ref is None:
                assert math.isnan(out[key][j])
            else:
                assert out[key][j] == pytest.approx(ref, abs=1e-9)
        seen.add((tr.n_steps, tr.captured, tr.fell))
    # the batch reaches the interesting outcomes: captured without a step, with 1, 2 and more steps, fallen
    assert (0, True, False) in seen and (1, True, False) in seen and (2, True, False) in seen
    assert any(f for _, _, f in seen)


def test_monte_carlo_chunk_same_outcomes_with_both_simulators() -> None:
    """A chunk of the study through simulate_pushes ("auto") and through simulate ("scalar")."""
    d = {"kind": "monte_carlo", "name": "mc_b", "seed": 4, "chunk_size": 24,
         "model": {"variants": ["finite_foot", "reaction_mass"]},
         "monte_carlo": {"pushes": 24, "impulse": {"min": 0.0, "max": 320.0}, "time": {"min": 0.0, "max": 0.4},
                         "n_max": 3, "control_dt": 0.1}}
    fast = run_mc_chunk(spec_from_dict(d), 0)
    slow = run_mc_chunk(spec_from_dict({**d, "monte_carlo": {**d["monte_carlo"], "simulator": "scalar"}}), 0)
    cols = ["push", "model", "controller", "impulse", "direction", "time", "predicted_steps", "steps", "captured", "fell"]
    assert fast[cols].equals(slow[cols])
    np.testing.assert_allclose(fast["capture_time"], slow["capture_time"], rtol=0, atol=1e-9)
    assert fast["captured"].any() and not fast["captured"].all()


def test_batch_simulation_refuses_bad_input() -> None:
    m = cap.presets.anthropomorphic().variant("point_foot")
    with pytest.raises(cap.errors.ShapeError, match="impulse"):
        simulate_pushes(m, np.zeros(3), 0.0, 0.0, 1.0)
    with pytest.raises(cap.errors.InvalidParameterError, match="time_since_step"):
        simulate_pushes(m, np.zeros((2, 2)), 0.0, -1.0, 1.0)
    with pytest.raises(cap.errors.InvalidParameterError, match="duration"):
        simulate_pushes(m, np.zeros((2, 2)), 0.0, 0.0, 0.0)
    with pytest.raises(cap.errors.CapturabilityError, match="simulator"):
        spec_from_dict({"kind": "monte_carlo", "monte_carlo": {"simulator": "fast"}})


def test_lunge_remaining_effect_broadcasts_over_durations() -> None:
    """One lunge per element (the batch simulator's use): equal to the scalar calls and to the definition
    rho(t) = int_t^{2d} w e^{w (t - s)} dr_CMP(s) ds, integrated numerically (scipy.integrate.quad)."""
    from scipy.integrate import quad

    from capturability import dynamics as dyn

    w = 3.2
    rng = np.random.default_rng(5)
    dur = np.concatenate([[0.0, 0.05, 0.2, 0.2], rng.uniform(0.01, 0.3, 8)])
    # the edge classes: at the start, on the reversal, at the end, after the end, and in between
    el = np.concatenate([[0.0, 0.05, 0.4, 1.0], rng.uniform(0.0, 0.7, 8)])
    off = rng.normal(scale=0.05, size=(len(dur), 2))
    got = dyn.lunge_remaining_effect(el, dur, off, w)
    assert got.shape == (len(dur), 2)
    for j in range(len(dur)):
        assert np.array_equal(got[j], dyn.lunge_remaining_effect(float(el[j]), float(dur[j]), off[j], w))
        t, d = float(el[j]), float(dur[j])

        def integrand(s: float, t: float = t, d: float = d) -> float:
            return float(w * np.exp(w * (t - s)) * (1.0 if s < d else -1.0))

        pts = [p for p in (d,) if t < p < 2 * d]
        f = quad(integrand, t, 2 * d, points=pts or None)[0] if t < 2 * d else 0.0
        assert np.allclose(got[j], f * off[j], rtol=0, atol=1e-12)
    # a scalar duration still broadcasts as before; bad durations are refused naming the parameter
    assert np.array_equal(dyn.lunge_remaining_effect(el, 0.2, off, w), dyn.lunge_remaining_effect(el, np.full(len(el), 0.2), off, w))
    with pytest.raises(cap.errors.InvalidParameterError, match="duration"):
        dyn.lunge_remaining_effect(el, -dur - 0.1, off, w)

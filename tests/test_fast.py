"""The compiled margin kernel (numba) against the numpy reference path."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

import capturability as cap
from capturability import regions as rg

sys.path.insert(0, str(Path(__file__).resolve().parent))
from region_helpers import captured_batch, numpy_margins, random_batch  # noqa: E402

pytest.importorskip("numba", reason="numba not installed: the compiled kernel is optional")

ANTHRO = cap.presets.anthropomorphic()
MODELS = [ANTHRO.point_foot(), ANTHRO.without_reaction_mass(), ANTHRO, ANTHRO.reaction_mass_point_foot()]


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
@pytest.mark.parametrize("lunge", ["available", "used", "in_progress"])
def test_compiled_margins_equal_numpy_margins(model: cap.GaitModel, lunge: str) -> None:
    if lunge == "in_progress" and not model.has_reaction_mass:
        pytest.skip("a lunge in progress needs a reaction-mass model")
    lg = cap.Lunge.in_progress(start_time=0.0, direction=0.4) if lunge == "in_progress" else cap.Lunge(lunge)  # type: ignore[arg-type]
    state = random_batch(np.random.default_rng(7), 400, lg, time=0.1)
    fast = model.capture_regions(state, n_max=4).margins
    ref = numpy_margins(model, state, 4)
    # 1e-12 relative to the step disk's area: both sum the same exact Green terms in another order
    assert np.max(np.abs(fast - ref)) <= 1e-12 * math.pi * model.l_max**2
    assert np.any(ref > 0) and np.any(ref == 0)


def test_single_state_and_geometry_after_compiled_margins() -> None:
    s = cap.State(com=(0.0, 0.0), com_velocity=(1.0, 0.2))
    regions = ANTHRO.capture_regions(s)
    assert regions._data_ is None  # construction data is computed on first use only
    g = regions[1.0]
    assert 0 <= regions.margin(1) - g.area <= g.length * regions.chord_tol
    assert np.allclose(regions.margins, numpy_margins(ANTHRO, s, 4), rtol=0, atol=1e-12)


def test_numpy_path_can_be_forced(monkeypatch: pytest.MonkeyPatch) -> None:
    s = cap.State(com=(0.0, 0.0), com_velocity=(0.9, -0.4), time_since_step=0.1)
    fast = ANTHRO.capture_regions(s).margins
    monkeypatch.setenv("CAPTURABILITY_NO_NUMBA", "1")
    monkeypatch.setattr(rg, "_FAST", None)
    slow = ANTHRO.capture_regions(s)
    assert slow._data_ is not None
    assert np.allclose(fast, slow.margins, rtol=0, atol=1e-12)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_compiled_margins_equal_numpy_margins_captured(model: cap.GaitModel) -> None:
    lg = cap.Lunge.used() if model.has_reaction_mass else cap.Lunge.available()
    state = captured_batch(model, np.random.default_rng(5), 200, lg)
    fast = model.capture_regions(state, n_max=3).margins
    ref = numpy_margins(model, state, 3)
    assert np.max(np.abs(fast - ref)) <= 1e-12 * math.pi * model.l_max**2
    full = math.pi * model.l_max**2
    assert np.any(ref[..., 0] < 0.9 * full)  # edge, vertex and point-foot cases are not the whole disk
    if model.has_foot:
        assert np.any(np.isclose(ref[..., 0], full, rtol=1e-12))  # interior ones are

"""Shared fixtures and hypothesis strategies of the test suite.

* ``models`` / ``model``: the four gait models built from Appendix B (``presets.anthropomorphic()``).
* :func:`paper_figures_model`: the figures' unit set, skipped with a clear reason when the shared
  data (the GUI foot outline) is not available.
* Hypothesis strategies for general states (mid-swing, any foot yaw, any lunge status).
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from hypothesis import strategies as st

import capturability as cap
from capturability import presets

# compiled kernels: wait for numba instead of answering with numpy while it compiles (same answers, but
# tests that check which path ran need the compiled one)
os.environ.setdefault("CAPTURABILITY_JIT", "sync")

# ----------------------------------------------------------------------------- models

MODEL_NAMES = ("point_foot", "finite_foot", "reaction_mass", "reaction_mass_point_foot")


def anthropomorphic_models() -> dict[str, cap.GaitModel]:
    """The four models with the Appendix B parameters, keyed by ``model.name``."""
    rm = presets.anthropomorphic()
    ms: list[cap.GaitModel] = [rm.point_foot(), rm.without_reaction_mass(), rm, rm.reaction_mass_point_foot()]
    return {m.name: m for m in ms}


@pytest.fixture(scope="session")
def models() -> dict[str, cap.GaitModel]:
    return anthropomorphic_models()


@pytest.fixture(params=MODEL_NAMES, scope="session")
def model(request: Any, models: dict[str, cap.GaitModel]) -> cap.GaitModel:
    """Each of the four Appendix B models in turn."""
    return models[request.param]


def paper_figures_model() -> cap.LIPMReactionMass:
    """``presets.paper_figures()``; skips the calling test when the shared data is absent."""
    if presets.find_shared_data() is None:
        pytest.skip("shared data folder (shared/data/reference/koolen2010_gui_foot_outline.csv) not found: "
                    "set CAPTURABILITY_SHARED_DATA to run the tests that use the GUI foot of the paper's figures")
    return presets.paper_figures()


@pytest.fixture(scope="session")
def figures_model() -> cap.LIPMReactionMass:
    return paper_figures_model()


# ----------------------------------------------------------------------------- helpers

def unit(angle: float) -> np.ndarray:
    return np.array([math.cos(angle), math.sin(angle)])


def just_stepped_state(m: cap.GaitModel, distance: float, direction: float, ankle: Any = (0.0, 0.0),
                       lunge: cap.Lunge | None = None) -> cap.State:
    """A state just after a step, ICP at ``distance`` (m) from the ankle along ``direction`` (rad),
    CoM at rest on the ICP, foot optimally oriented (toe toward the ICP, footnote 6)."""
    a = np.asarray(ankle, dtype=float)
    yaw = m.foot_or_none.optimal_yaw(direction) if m.foot_or_none is not None else 0.0
    return cap.State(com=a + distance * unit(direction), com_velocity=(0.0, 0.0), ankle=a, foot_yaw=float(yaw),
                     lunge=lunge if lunge is not None else cap.Lunge.available())


def boundary_slack(m: cap.GaitModel, state: cap.State, n_max: int = 40) -> float:
    """Distance (m) of ``state`` to the nearest N-step capturability threshold of ``m``.

    Used by the property-based tests to skip comparisons within round-off of a threshold
    (where two exact computations may legitimately disagree). Computed from the
    model's wedge geometry: the 0-step test ``dist(xi, F) <= radius`` and the N-step
    tests ``dist(ankle, C) <= l_max + d_{N-1}`` (models.py docstring).
    """
    from capturability import _geometry as geo

    w = m._wedge(state, window=0.0)
    foot = w["foot"]
    xi = w["xi"]
    if foot.shape[1] > 1:
        d_foot = geo.point_polygon_distance(xi, foot)
    else:
        d_foot = np.linalg.norm(xi - w["ankle"], axis=-1)
    slack = np.abs(d_foot - w["radius"])
    dist = np.maximum(geo.point_polygon_distance(w["ankle"], w["wedge"]) - w["delta"], 0.0)
    limits = [m._d_no_lunge(k) for k in range(n_max)] + [m._d_no_lunge(math.inf)]
    for lim in limits:
        slack = np.minimum(slack, np.abs(dist - m.l_max - lim))
    return float(np.min(slack))


# ----------------------------------------------------------------------------- strategies

coordinate = st.floats(min_value=-1.5, max_value=1.5, allow_nan=False, allow_infinity=False)
speed = st.floats(min_value=-3.0, max_value=3.0, allow_nan=False, allow_infinity=False)
angle = st.floats(min_value=-math.pi, max_value=math.pi, allow_nan=False, allow_infinity=False)


@st.composite
def vectors(draw: Any, elem: Any = coordinate) -> tuple[float, float]:
    return (draw(elem), draw(elem))


@st.composite
def lunges(draw: Any, time: float, reaction_mass: bool) -> cap.Lunge:
    """Any lunge status valid for a state at ``time`` (in progress only for reaction-mass models)."""
    options = ["available", "used"] + (["in_progress"] if reaction_mass else [])
    status = draw(st.sampled_from(options))
    if status != "in_progress":
        return cap.Lunge(status)
    elapsed = draw(st.floats(min_value=0.0, max_value=0.5))
    return cap.Lunge.in_progress(start_time=time - elapsed, direction=draw(angle))


@st.composite
def general_states(draw: Any, m: cap.GaitModel) -> cap.State:
    """Random general states of ``m``: any CoM, velocity, ankle, yaw, time since step and lunge status."""
    time = draw(st.floats(min_value=0.0, max_value=2.0))
    return cap.State(com=draw(vectors()), com_velocity=draw(vectors(speed)), ankle=draw(vectors()),
                     foot_yaw=draw(angle), time_since_step=draw(st.floats(min_value=0.0, max_value=0.6)),
                     lunge=draw(lunges(time, m.has_reaction_mass)), time=time)


@pytest.fixture(autouse=True)
def _close_figures() -> Iterator[None]:
    """Close every matplotlib figure a test left open (only when pyplot was imported)."""
    yield
    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close("all")


# ----------------------------------------------------------------------------- the explorer's browser tests

@pytest.fixture(scope="module")
def server() -> Iterator[str]:
    """The explorer's server for a test module: ``capturability gui`` in a subprocess, loopback only; its URL."""
    import gui_helpers as gh

    with gh.gui_server() as url:
        yield url


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Headless Debian chromium (Playwright) for a test module."""
    from playwright.sync_api import sync_playwright

    import gui_helpers as gh

    with sync_playwright() as pw:
        b = gh.launch(pw)
        yield b
        b.close()

"""Capture regions against the definition (verify.capture_point_margin), independent of the construction."""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest
from shapely.geometry import Point

import capturability as cap
from capturability import verify

ANTHRO = cap.presets.anthropomorphic()
MODELS = [ANTHRO.point_foot(), ANTHRO.without_reaction_mass(), ANTHRO, ANTHRO.reaction_mass_point_foot()]
KINDS = ["just stepped", "mid swing", "step allowed", "lunge used", "lunge in progress"]


def make_state(kind: str, rng: np.random.Generator) -> cap.State:
    com = rng.normal(0, 0.05, 2)
    ang = rng.uniform(-math.pi, math.pi)
    speed = rng.uniform(0.4, 1.1)
    vel = speed * np.array([math.cos(ang), math.sin(ang)])
    yaw = rng.uniform(-math.pi, math.pi)
    ankle = rng.normal(0, 0.05, 2)
    if kind == "just stepped":
        return cap.State(com=com, com_velocity=vel, ankle=ankle, foot_yaw=yaw)
    if kind == "mid swing":
        return cap.State(com=com, com_velocity=vel, ankle=ankle, foot_yaw=yaw, time_since_step=rng.uniform(0.05, 0.25))
    if kind == "step allowed":
        return cap.State(com=com, com_velocity=0.6 * vel, ankle=ankle, foot_yaw=yaw, time_since_step=0.4)
    if kind == "lunge used":
        return cap.State(com=com, com_velocity=vel, ankle=ankle, foot_yaw=yaw, lunge=cap.Lunge.used())
    return cap.State(com=com, com_velocity=vel, ankle=ankle, foot_yaw=yaw, time=0.15, time_since_step=0.15,
                     lunge=cap.Lunge.in_progress(start_time=0.0, direction=ang + rng.normal(0, 0.3)))


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
@pytest.mark.parametrize("kind", KINDS)
def test_region_membership_agrees_with_definition(model: cap.GaitModel, kind: str) -> None:
    if kind == "lunge in progress" and not model.has_reaction_mass:
        pytest.skip("a lunge in progress needs a reaction-mass model")
    rng = np.random.default_rng(zlib.crc32(f"{model.name}/{kind}".encode()))
    band = 2e-4 * model.l_max  # skip points this close to a boundary (display polygons: chord_tol 1e-6 l_max)
    checked = disagree = n_inside = 0
    used = 0
    for _ in range(12):
        if used == 2:
            break
        state = make_state(kind, rng)
        regions = model.capture_regions(state, n_max=2, chord_tol=1e-6 * model.l_max)
        if regions.captured or regions[math.inf].is_empty:
            continue
        used += 1
        r = model.l_max * np.sqrt(rng.uniform(0, 1, 30))
        th = rng.uniform(0, 2 * math.pi, 30)
        pts = state.ankle + np.stack([r * np.cos(th), r * np.sin(th)], -1)
        # bias half of the samples toward the 1-step region so that both answers occur
        g1 = regions[1.0]
        if not g1.is_empty:
            c = np.array(g1.representative_point().coords[0])
            pts[:15] = c + rng.normal(0, 0.08, (15, 2))
        for n in (1.0, 2.0, math.inf):
            slack = np.atleast_1d(verify.capture_point_margin(model, state, pts, n))
            geom = regions[n]
            for p, sl in zip(pts, slack, strict=False):
                if abs(sl) < band:
                    continue
                checked += 1
                inside = geom.covers(Point(p))
                n_inside += inside
                if inside != (sl > 0):
                    disagree += 1
    assert checked > 50
    assert 0 < n_inside < checked, (n_inside, checked)  # both answers were tested
    assert disagree == 0, f"{disagree} of {checked} points disagree"


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_margin_sign_matches_steps_to_capture(model: cap.GaitModel) -> None:
    """A state has an n-step region iff it is n-step capturable (and not 0-step capturable)."""
    rng = np.random.default_rng(11)
    for kind in KINDS[:4]:
        for _ in range(5):
            s = make_state(kind, rng)
            regions = model.capture_regions(s, n_max=3)
            steps = model.steps_to_capture(s)
            for n in (1, 2, 3):
                has_region = regions.margin(n) > 0 or not regions[n].is_empty
                assert has_region == (steps is not None and steps <= n), (kind, n, steps, regions.margin(n))

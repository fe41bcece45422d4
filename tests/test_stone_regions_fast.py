"""The array-at-once construction of the stone-constrained regions against plain references.

* the pruning of the suffix sets (all cells in one call) against a per-cell loop written from the
  rule in the module docstring of ``capturability._stone_regions``;
* the certified first-step tests (pieces decided without shapely) against sending every piece to
  shapely: the same regions, inner and outer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

import capturability as cap
from capturability import _stone_regions as sr
from capturability._stones import as_stones

PM = sr.PIECES_MAX


def prune_reference(h: np.ndarray, outer: bool) -> np.ndarray:
    """One cell's sets (rows of h, in order): sort by the sum (largest first, stable); among the first
    3 PM drop those with h_j <= h_i + tol on every direction for an earlier i; keep PM (inner) or
    PM - 1 and the largest support of the others (outer)."""
    if len(h) <= 1:
        return h
    h = h[np.argsort(-h.sum(axis=1), kind="stable")]
    m = min(len(h), 3 * PM)
    top = h[:m]
    tol = 1e-12 * (1.0 + float(np.abs(top).max()))
    keep = [j for j in range(m) if not any(np.all(top[j] <= top[i] + tol) for i in range(j))]
    if not outer:
        return h[keep[:PM]]
    rest = keep[PM - 1:] + list(range(m, len(h)))
    if not rest:
        return h[keep]
    return np.vstack([h[keep[:PM - 1]], h[rest].max(axis=0)[None]])


def random_sets(rng: np.random.Generator, groups: int, n_dir: int) -> tuple[np.ndarray, np.ndarray]:
    """Support-function rows of nested, equal and unrelated sets per group (sizes 1 … 60)."""
    u = np.stack([np.cos(2 * np.pi * np.arange(n_dir) / n_dir), np.sin(2 * np.pi * np.arange(n_dir) / n_dir)], 1)
    rows, own = [], []
    for g in range(groups):
        size = int(rng.choice([1, 2, PM - 1, PM, PM + 1, 3 * PM, 3 * PM + 1, 60]))
        for _ in range(size):
            c = rng.normal(scale=0.3, size=2)
            pts = c + rng.normal(scale=rng.choice([0.05, 0.2]), size=(int(rng.integers(1, 6)), 2))
            hrow = (pts @ u.T).max(axis=0) + rng.choice([0.0, 0.0, 0.1])
            if rows and rng.random() < 0.2:
                hrow = rows[int(rng.integers(len(rows)))].copy()  # equal sets (ties, tolerance)
            rows.append(hrow)
            own.append(g)
    perm = rng.permutation(len(own))  # the construction passes the rows in pair order, not by cell
    return np.array(rows)[perm], np.array(own)[perm]


@pytest.mark.parametrize("outer", [False, True])
def test_pruning_matches_the_per_cell_rule(outer: bool) -> None:
    rng = np.random.default_rng(7)
    for _ in range(6):
        groups = int(rng.integers(1, 9))
        h, own = random_sets(rng, groups, 24)
        kh, rows, offs = sr._prune(h, own, groups, outer)
        for g in range(groups):
            want = prune_reference(h[own == g], outer)
            got = kh[offs[g]:offs[g + 1]]
            assert got.shape == want.shape
            np.testing.assert_array_equal(got, want)
            if not outer:
                assert rows is not None and np.array_equal(h[rows[offs[g]:offs[g + 1]]], want)


def stone_field(rng: np.random.Generator, lm: float, count: int) -> list:
    ang = rng.uniform(-0.4, 0.4)
    out = []
    for j in range(count):
        c = (0.35 + 0.45 * j) * lm * np.array([math.cos(ang), math.sin(ang)]) + rng.uniform(-0.2, 0.2, 2) * lm
        if rng.random() < 0.5:
            a, b = rng.uniform(0.03, 0.12, 2) * lm
            out.append(box(c[0] - a, c[1] - b, c[0] + a, c[1] + b))
        else:
            t = np.sort(rng.uniform(0, 2 * math.pi, int(rng.integers(3, 7))))
            r = rng.uniform(0.05, 0.15) * lm
            out.append(Polygon(np.c_[c[0] + r * np.cos(t), c[1] + r * np.sin(t)]).convex_hull)
    return [s for s in out if s.area > 1e-6]


def test_certified_piece_tests_give_the_regions_of_shapely_alone() -> None:
    rng = np.random.default_rng(3)
    anth = cap.presets.anthropomorphic().without_reaction_mass()
    fin = cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0, foot=cap.Foot.rectangle(0.2, 0.05, 0.1))
    point = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
    nonempty = 0
    for k in range(6):
        model = (anth, fin, point)[k % 3]
        stones = as_stones(stone_field(rng, model.l_max, int(rng.integers(3, 9))))
        d1 = max(float(model.capture_limit(1)), 0.3 * model.l_max)
        v = rng.uniform(0.4, 1.4) * d1 * model.omega0
        kw = {} if model is point else {"foot_yaw": float(model.foot.optimal_yaw(0.0))}
        st = cap.State(com=(0.0, 0.0), com_velocity=(v, rng.uniform(-0.2, 0.2) * v), **kw)
        calc = model._tame_far_states(st)
        for outer in (False, True):
            fast = sr._levels(model, calc, stones, 3, outer)[0]
            plain = sr._levels(model, calc, stones, 3, outer, decide=False)[0]
            for a, b in zip(fast, plain, strict=True):
                assert a.is_empty == b.is_empty
                if not a.is_empty:
                    nonempty += 1
                    scale = max(a.area, b.area, 1e-12)
                    assert shapely.symmetric_difference(a, b).area <= 1e-9 * scale
                    assert shapely.hausdorff_distance(a, b) <= 1e-9 * model.l_max
    assert nonempty >= 6  # the comparison saw regions, not only empty ones

"""The ∞ level of capture_regions(constrain="all"): capture in some finite number of steps, every one on a stone.

Checked against (a) the finite levels (nesting, inner inside outer), (b) the unconstrained ∞ region
when one stone holds every reachable foothold, (c) the definition-based MIP of
capturability.verify_stones with more steps than n_max (8 … 12), (d) hand calculations on rows of
stones spaced just below and just above l_max (eq. 22 unrolled, Sec. 5.7 for the point foot), and
the stated work limit (a large step ratio stops at INF_DEPTH_MAX with a flag, never hangs).
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import shapely
from shapely.geometry import LineString, Point, box

import capturability as cap
from capturability._stone_regions import INF_DEPTH_MAX, INF_TOL

POINT = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
FOOT = cap.Foot.rectangle(0.2, 0.05, 0.1)
FINITE = cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0, foot=FOOT)
YAW = float(FOOT.optimal_yaw(0.0))
BETA = math.exp(-1.0)  # step ratio e^{-dt_step omega0} of these models
SLACK = 1e-9  # m: containment tolerance of shapely set differences


def row(spacing: float, count: int, half: float, x0: float | None = None) -> list:
    """Square stones of half-width ``half`` centred at x0 + k spacing, k = 0 … count-1 (x0 = spacing by default)."""
    start = spacing if x0 is None else x0
    return [box(start + k * spacing - half, -half, start + k * spacing + half, half) for k in range(count)]


def within(a, b) -> bool:  # type: ignore[no-untyped-def]
    """a ⊆ b up to SLACK (areas)."""
    return bool(a.is_empty or a.difference(b.buffer(1e-7)).area <= SLACK)


def sample(geom, rng, count: int, band: float) -> list:  # type: ignore[no-untyped-def]
    """Up to ``count`` random points at least ``band`` inside ``geom``."""
    out: list = []
    if geom.is_empty:
        return out
    x0, y0, x1, y1 = geom.bounds
    inner = geom.buffer(-band)
    for _ in range(2000):
        p = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        if inner.contains(Point(p)):
            out.append(p)
            if len(out) == count:
                break
    return out


def test_inf_level_holds_every_finite_level_and_lies_in_the_outer_one() -> None:
    rng = np.random.default_rng(11)
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.55, 0.12), foot_yaw=YAW)
    scenes = [row(0.9, 8, 0.08)]
    for _ in range(3):
        centres = np.cumsum(rng.uniform(0.3, 0.7, size=(8, 2)) * [1.0, 0.4], axis=0) + [0.3, -0.5]
        scenes.append([box(x - 0.1, y - 0.1, x + 0.1, y + 0.1) for x, y in centres])
    grew = 0
    for stones in scenes:
        r = FINITE.capture_regions(st, n_max=3, footholds=stones, constrain="all")
        assert r.n_values == (1.0, 2.0, 3.0, math.inf)
        g_inf, o_inf = r.geometry(math.inf), r.outer_geometry(math.inf)
        assert within(g_inf, o_inf)
        for n in (1, 2, 3):
            assert within(r.geometry(n), g_inf) and within(r.outer_geometry(n), o_inf)
            assert r.margin(n) <= r.margin(math.inf) + 1e-15
        assert r.margin(math.inf) <= r.outer_margin(math.inf) + SLACK
        assert r.inf_depth >= 3 and r.inf_converged
        # the outer ∞ region exceeds the depth-N outer construction only by the stated bound
        assert 0.0 <= r.inf_bound <= INF_TOL * FINITE.l_max
        grew += r.margin(math.inf) > r.margin(3) + 1e-9
    assert grew >= 1  # the ∞ level is more than the 3-step one somewhere


@pytest.mark.parametrize("model, vel", [(FINITE, (0.55, 0.1)), (POINT, (0.5, 0.0))], ids=["finite", "point"])
def test_one_stone_holding_every_reachable_foothold_gives_the_unconstrained_inf_region(model, vel) -> None:  # type: ignore[no-untyped-def]
    st = cap.State(com=(0.0, 0.0), com_velocity=vel, foot_yaw=YAW if model is FINITE else 0.0)
    r = model.capture_regions(st, n_max=3, footholds=[box(-30, -30, 30, 30)], constrain="all")
    free = model.capture_regions(st, n_max=3)
    assert r.void
    depth = r.inf_depth
    # the stated bound: the offsets d of region C (eq. 16 / 26a) of depth N and of the limit
    d_gap = model.capture_limit(math.inf) - model.capture_limit(depth - 1)
    assert d_gap <= INF_TOL * model.l_max and r.inf_bound == pytest.approx(d_gap, rel=1e-9, abs=1e-15)
    assert model.capture_limit(math.inf) - model.capture_limit(depth - 2) > INF_TOL * model.l_max  # N is the smallest
    # outer: the unconstrained ∞ region itself; inner: within the band of width d_gap inside it
    assert r.outer_geometry(math.inf).symmetric_difference(free.geometry(math.inf)).area <= SLACK
    lost = free.margin(math.inf) - r.margin(math.inf)
    perimeter = free.geometry(math.inf).length
    assert 0.0 <= lost <= d_gap * perimeter + math.pi * d_gap**2
    np.testing.assert_allclose(r.margins[:-1], free.margins[:-1], rtol=1e-12)


def test_inf_level_against_the_definition_with_more_steps() -> None:
    pytest.importorskip("cvxpy")
    from capturability.verify_stones import is_capturable_on_stones

    # point foot, ICP 0.55 on x (d_4 = 0.571 > 0.55 unconstrained, but on these stones 4 steps
    # capture only from a sliver of the first stone: the ∞ region is much larger)
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.55, 0.0))
    stones = row(0.95, 12, 0.02)
    r = POINT.capture_regions(st, n_max=4, footholds=stones, constrain="all")
    assert r.margin(math.inf) > 10.0 * r.outer_margin(4)
    rng = np.random.default_rng(2)
    band = 2e-3  # m: the support-function polygons (DIRECTIONS) and the program's 32-gons
    yes = sample(r.geometry(math.inf).difference(r.outer_geometry(4).buffer(band)), rng, 2, band)
    step = Point(0.0, 0.0).buffer(POINT.l_max * math.cos(math.pi / 32) - band, 128)
    no_zone = step.intersection(shapely.union_all(stones)).difference(r.outer_geometry(math.inf).buffer(band))
    no = sample(no_zone, rng, 2, 1e-4)
    assert len(yes) == 2 and len(no) == 2
    n_big = max(r.inf_depth, 8)
    for p in yes:  # a plan needing more than 4 steps, found with inscribed circles: a true plan
        assert not is_capturable_on_stones(POINT, st, stones, 4, first_step=p, approximation="outer"), p
        assert is_capturable_on_stones(POINT, st, stones, n_big, first_step=p, approximation="inner"), p
    for p in no:  # no plan with up to 10 steps, even with circumscribed circles
        assert not is_capturable_on_stones(POINT, st, stones, 10, first_step=p, approximation="outer"), p


def test_row_just_below_l_max_allows_more_steps_than_n_max() -> None:
    # Point stones (0.01 m squares) every 0.98 m along x: consecutive stones fully within l_max = 1.
    # ICP xi0 = 0.571 on x, just after a step: at the earliest step time t = 1 the ICP is at
    # c0 = xi0 e, on the ray y = 0, and waiting moves it outward. With s1 = (x1, 0) on the first
    # stone and later stones k = 2, 3, ... (far edges 0.98 k + 0.005), eq. (22) unrolled with the
    # earliest steps (theta = beta, the largest target) gives the largest ICP target
    # x2(m) = 1.965 + 0.98 (beta + ... + beta^m) of the stone 2 followed by m more, and the first
    # foothold works iff (1 - beta) x1 + beta x2(m) >= c0: x1 >= thr(m).
    xi0 = 0.571
    c0 = xi0 * math.e
    st = cap.State(com=(0.0, 0.0), com_velocity=(xi0, 0.0))
    stones = row(0.98, 14, 0.005)

    def thr(m: float) -> float:
        tail = BETA / (1 - BETA) if math.isinf(m) else sum(BETA**j for j in range(1, int(m) + 1))
        return (c0 - BETA * (1.965 + 0.98 * tail)) / (1 - BETA)

    assert thr(2) > 0.985  # 4 steps (m = 2): not even the far edge of stone 1
    assert 0.975 < thr(math.inf) < 0.985  # in the limit: part of stone 1
    r = POINT.capture_regions(st, n_max=4, footholds=stones, constrain="all")
    assert all(r.outer_geometry(n).is_empty for n in (1, 2, 3, 4)) and r.steps_to_capture is None
    assert r.margin(math.inf) > 0.0 and not r.inf_exact
    axis = LineString([(0.9, 0.0), (1.1, 0.0)])
    x_in = r.geometry(math.inf).intersection(axis).bounds[0]
    x_out = r.outer_geometry(math.inf).intersection(axis).bounds[0]
    # inner: the plans of depth N (m = N - 2), exactly; outer: at most the limit, by at most the bound
    assert x_in == pytest.approx(thr(r.inf_depth - 2), abs=1e-6)
    assert thr(math.inf) - r.inf_bound / (1 - BETA) - 1e-9 <= x_out <= thr(math.inf) + 1e-9
    # the same region as the finite levels up to n_max = inf_depth (the same depth, cells and pieces)
    deep = POINT.capture_regions(st, n_max=r.inf_depth, footholds=stones, constrain="all")
    assert deep.geometry(r.inf_depth).symmetric_difference(r.geometry(math.inf)).area <= SLACK


def test_row_just_above_l_max_stops_after_a_step_on_the_same_stone() -> None:
    # finite foot, stones 0.06 m wide every 1.08 m from x = 0.6: the gap between neighbours is
    # 1.02 m > l_max, so every later step lands on the stone of the step before. For a convex stone
    # S that adds no target: conv(S ∪ ((1-β)S ⊕ βS)) = S, so the recursion has a fixed point at
    # depth 2 (exact): the ∞ level is the 2-step level, which is the 1-step level plus the first
    # footholds from which a second step on the same stone captures.
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.43, 0.0), foot_yaw=YAW)
    above = row(1.08, 6, 0.03, x0=0.6)
    r = FINITE.capture_regions(st, n_max=2, footholds=above, constrain="all")
    assert r.inf_exact and r.inf_bound == 0.0 and r.inf_converged and r.inf_depth <= 3
    assert 0.0 < r.margin(1) < r.margin(2)
    assert r.geometry(math.inf).symmetric_difference(r.geometry(2)).area <= SLACK
    assert r.outer_geometry(math.inf).symmetric_difference(r.outer_geometry(2)).area <= SLACK
    # every point of a stone within l_max of every point of the next (largest distance 0.9919 m):
    # the ∞ level grows beyond the 2-step one, certified (inner ∞ beyond outer 2-step)
    pushed = cap.State(com=(0.0, 0.0), com_velocity=(0.6, 0.0), foot_yaw=YAW)
    below = FINITE.capture_regions(pushed, n_max=2, footholds=row(0.93, 8, 0.03, x0=0.6), constrain="all")
    assert below.mixed_size == 0.0 and below.outer_geometry(2).is_empty and below.margin(math.inf) > 1e-3
    # a state whose 1-step region is empty: above l_max nothing at all, below l_max an ∞ region
    far = cap.State(com=(0.0, 0.0), com_velocity=(0.5, 0.0), foot_yaw=YAW)
    r_far = FINITE.capture_regions(far, n_max=1, footholds=row(1.03, 6, 0.01, x0=0.6), constrain="all")
    assert r_far.inf_exact and r_far.outer_geometry(math.inf).is_empty and r_far.outer_geometry(1).is_empty
    near = FINITE.capture_regions(far, n_max=1, footholds=row(1.0, 6, 0.01, x0=0.6), constrain="all")
    assert near.outer_geometry(1).is_empty and near.margin(math.inf) > 1e-5
    pytest.importorskip("cvxpy")
    from capturability.verify_stones import is_capturable_on_stones

    # from the definition: no plan of up to 8 steps from first footholds outside the outer ∞
    # region above l_max, whatever the stones further on
    rng = np.random.default_rng(4)
    no = sample(above[0].difference(r.outer_geometry(math.inf).buffer(2e-3)), rng, 2, 1e-4)
    assert len(no) == 2
    for p in no:
        assert not is_capturable_on_stones(FINITE, st, above, 8, first_step=p, approximation="outer"), p
    # and below l_max: a first foothold of the inner ∞ region has a true plan (inscribed circles) of at
    # most 8 steps, none of at most 2 (circumscribed)
    yes = sample(below.geometry(math.inf), rng, 1, 2e-3)
    assert len(yes) == 1
    row_below = row(0.93, 8, 0.03, x0=0.6)
    assert not is_capturable_on_stones(FINITE, pushed, row_below, 2, first_step=yes[0], approximation="outer")
    assert is_capturable_on_stones(FINITE, pushed, row_below, 8, first_step=yes[0], approximation="inner")


def test_work_limit_stops_the_depth_with_a_flag() -> None:
    # dt_step = 0.05: beta = e^{-0.05} = 0.951, the bound beta^N / (1-beta)^2 l_max stays above INF_TOL
    # up to N = INF_DEPTH_MAX: the depth stops there, the result says so and stays certified
    quick = cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=0.05, g=1.0, foot=FOOT)
    beta = math.exp(-0.05)
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.6, 0.1), foot_yaw=YAW)
    stones = row(0.5, 10, 0.1)
    t0 = time.process_time()
    r = quick.capture_regions(st, n_max=2, footholds=stones, constrain="all")
    inf_out = r.outer_geometry(math.inf)
    assert time.process_time() - t0 < 30.0
    assert r.inf_depth == INF_DEPTH_MAX and not r.inf_exact and not r.inf_converged
    assert r.inf_bound == pytest.approx(beta**INF_DEPTH_MAX / (1 - beta) ** 2, rel=1e-12)
    assert within(r.geometry(2), r.geometry(math.inf)) and within(r.geometry(math.inf), inf_out)
    # the unconstrained ∞ region bounds the outer one as well (stones only remove plans)
    free = quick.capture_regions(st, n_max=1).geometry(math.inf)
    assert within(inf_out, free.buffer(3e-4 * quick.l_max))

"""capture_regions(constrain="all"): every step on a stone.

Checked against the definition-based MIP of capturability.verify_stones (first foothold fixed),
hand calculations with eq. (13)/(16) and the properties of issue 13 (nesting in N, removing a
stone never enlarges a region, one stone holding every reachable foothold = no constraint).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Point, box

import capturability as cap
from capturability._stone_regions import N_MAX_STONES, StoneCaptureRegions
from capturability.errors import InvalidParameterError, InvalidTypeError

POINT = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
FOOT = cap.Foot.rectangle(0.2, 0.05, 0.1)
FINITE = cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0, foot=FOOT)
YAW = float(FOOT.optimal_yaw(0.0))
TOL = 1e-7  # m: point-in-polygon tolerance of the shapely geometries


def row(spacing: float, count: int = 5, half: float = 0.05) -> list:
    return [box(k * spacing - half, -half, k * spacing + half, half) for k in range(1, count + 1)]


def inside(geom, p) -> bool:  # type: ignore[no-untyped-def]
    return bool(geom.distance(Point(p)) <= TOL)


def depth(geom, p) -> float:  # type: ignore[no-untyped-def]
    """Signed distance of p into geom (> 0 inside)."""
    if geom.is_empty:
        return -math.inf
    d = geom.boundary.distance(Point(p))
    return d if geom.distance(Point(p)) <= 0 else -d


def test_row_spacing_below_and_above_l_max_point_foot() -> None:
    # ICP 0.45 (d_1 = 0.368 < 0.45 < d_2 = 0.503, eq. 16). 1 step: the ICP ray x >= 0.45 e = 1.223
    # is beyond the step circle: R_1 empty. Stones every 0.99 m (0.1 m wide): from x1 on the first
    # stone the ICP can be brought onto the second stone (spacing < l_max) by waiting: R_2 holds
    # footholds there. Spacing 1.06: the second stone is never within l_max of the first, nor the
    # first stone's near edge (0.94 + 0.05) in reach of an ICP at or beyond 1.223... nothing in <= 4.
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.45, 0.0))
    r = POINT.capture_regions(st, n_max=3, footholds=row(0.99), constrain="all")
    assert isinstance(r, StoneCaptureRegions) and r.n_values == (1.0, 2.0, 3.0, math.inf)
    assert r.margin(1) == 0.0 and r.geometry(2).area > 0 and r.steps_to_capture == 2
    far = POINT.capture_regions(st, n_max=4, footholds=row(1.16), constrain="all")
    assert all(far.outer_geometry(n).is_empty for n in far.n_values) and far.steps_to_capture is None


def test_hand_calculation_two_steps_point_foot() -> None:
    # Point foot, ICP xi0 = 0.45 on x, steps allowed at once (time_since_step = dt_step).
    # Region C = the ray x >= 0.45 (Sec. 5.7.2). From s1 = (x1, 0) the ICP at touchdown is any
    # xi >= max(0.45, ...) on the ray; it reaches the second stone at s2 (a point target, eq. 13
    # with the ankle at s1) iff xi in [x1, x1 + beta (s2 - x1)] (waiting only moves it outward),
    # i.e. x1 + beta (s2 - x1) >= 0.45 for some s2 in [b0, b1] with |s2 - x1| <= 1.
    beta = math.exp(-1.0)
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.45, 0.0), time_since_step=1.0)
    stones = [box(0.2, -0.01, 0.3, 0.01), box(0.8, -0.01, 0.9, 0.01)]
    r = POINT.capture_regions(st, n_max=2, footholds=stones, constrain="all")
    # on the first stone the condition is x1 (1 - beta) + beta * 0.9 >= 0.45  <=>  x1 >= 0.2 (all of it)
    x_min = (0.45 - beta * 0.9) / (1 - beta)
    assert x_min < 0.2
    g = r.geometry(2)
    for x in (0.21, 0.25, 0.29):
        assert inside(g, (x, 0.0))
    # the second stone is a 1-step capture point set: the ICP ray meets it (x in [0.8, 0.9])
    assert inside(r.geometry(1), (0.85, 0.0))
    # a stone reached only through a stone too far: [0.2, 0.3] then a stone at [1.35, 1.45] (> l_max away)
    r2 = POINT.capture_regions(st, n_max=2, footholds=[stones[0], box(1.35, -0.01, 1.45, 0.01)], constrain="all")
    assert r2.outer_geometry(2).is_empty


def sample_in(geom, rng, count: int, band: float) -> list:  # type: ignore[no-untyped-def]
    """Up to ``count`` random points at least ``band`` inside ``geom``."""
    out: list = []
    if geom.is_empty:
        return out
    x0, y0, x1, y1 = geom.bounds
    for _ in range(400):
        p = np.array([rng.uniform(x0, x1), rng.uniform(y0, y1)])
        if depth(geom, p) > band:
            out.append(p)
            if len(out) == count:
                break
    return out


def test_regions_against_the_definition_based_program() -> None:
    pytest.importorskip("cvxpy")
    from capturability.verify_stones import is_capturable_on_stones

    model = FINITE
    d2 = model.capture_limit(2)
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.9 * d2, 0.2 * d2), foot_yaw=YAW)
    stones = [box(0.6, -0.1, 0.95, 0.35), box(1.3, 0.0, 1.8, 0.6), box(0.2, -0.5, 0.45, -0.3)]
    r = model.capture_regions(st, n_max=2, footholds=stones, constrain="all")
    rng = np.random.default_rng(7)
    band = 0.01  # m: the thin band at the region boundaries (disk polygons of the program: 0.5 %)
    step = Point(0.0, 0.0).buffer(model.l_max, 64)
    yes = sample_in(r.geometry(2), rng, 3, band)
    no_zone = step.intersection(shapely_union(stones)).difference(r.outer_geometry(2).buffer(band))
    no = sample_in(no_zone, rng, 3, 1e-3)
    assert len(yes) == 3 and len(no) == 3
    for p in yes:  # certified capturable: the program (circumscribed circles) finds a plan
        assert is_capturable_on_stones(model, st, stones, 2, first_step=p, approximation="outer"), p
    for p in no:  # certified not capturable: no plan even with the program's inscribed circles
        assert not is_capturable_on_stones(model, st, stones, 2, first_step=p, approximation="inner"), p


def shapely_union(geoms: list):  # type: ignore[no-untyped-def]
    import shapely

    return shapely.union_all(geoms)


def test_nesting_inner_outer_and_removing_stones_never_enlarges() -> None:
    rng = np.random.default_rng(3)
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.5, 0.1), foot_yaw=YAW)
    for _ in range(3):
        centres = rng.uniform(-0.3, 1.8, size=(6, 2))
        stones = [box(x - 0.08, y - 0.08, x + 0.08, y + 0.08) for x, y in centres]
        full = FINITE.capture_regions(st, n_max=4, footholds=stones, constrain="all")
        fewer = FINITE.capture_regions(st, n_max=4, footholds=stones[:4], constrain="all")
        for n in (1, 2, 3, 4):
            g, go = full.geometry(n), full.outer_geometry(n)
            assert g.difference(go.buffer(1e-6)).area <= 1e-9  # inner inside outer
            assert fewer.geometry(n).difference(g.buffer(1e-6)).area <= 1e-9
            assert fewer.outer_geometry(n).difference(go.buffer(1e-6)).area <= 1e-9
            if n > 1:
                assert full.geometry(n - 1).difference(g.buffer(1e-6)).area <= 1e-9  # nested in N
                assert full.margin(n - 1) <= full.margin(n) + 1e-12


def test_subset_of_the_next_step_only_regions() -> None:
    # every step on a stone is a stronger constraint than the next step only
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.5, 0.1), foot_yaw=YAW)
    stones = [box(0.5, -0.2, 0.8, 0.3), box(1.1, -0.1, 1.4, 0.4), box(1.7, 0.0, 2.0, 0.5)]
    nxt = FINITE.capture_regions(st, n_max=3, footholds=stones)
    every = FINITE.capture_regions(st, n_max=3, footholds=stones, constrain="all")
    for n in (1, 2, 3):
        assert every.outer_geometry(n).difference(nxt.geometry(n).buffer(2e-3)).area <= 1e-9
        assert every.margin(n) <= nxt.margin(n) + 1e-9
    # the 1-step regions coincide (no later step): the exact arc-geometry area of "next" lies
    # between the certified inner and outer areas
    assert every.margin(1) <= nxt.margin(1) + 1e-12 <= every.outer_margin(1) + 2e-12
    assert every.outer_margin(1) - every.margin(1) <= 0.1 * nxt.margin(1)


def test_one_stone_holding_every_reachable_foothold_is_no_constraint() -> None:
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.5, 0.1), foot_yaw=YAW)
    big = [box(-10, -10, 10, 10)]
    every = FINITE.capture_regions(st, n_max=3, footholds=big, constrain="all")
    free = FINITE.capture_regions(st, n_max=3)
    assert every.void
    np.testing.assert_allclose(every.margins[:-1], free.margins[:-1], rtol=1e-12)


def test_result_object_plots_and_exports(tmp_path) -> None:  # type: ignore[no-untyped-def]
    pytest.importorskip("matplotlib")
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.45, 0.0), foot_yaw=YAW)
    r = FINITE.capture_regions(st, n_max=2, footholds=row(0.5, half=0.1), constrain="all")
    gj = r.to_geojson()
    assert [f["properties"]["n"] for f in gj["features"]] == [1, 2, None]
    assert [f["properties"]["n_label"] for f in gj["features"]] == ["1", "2", "inf"]
    assert gj["features"][1]["properties"]["margin"] == pytest.approx(r.margin(2))
    assert gj["features"][2]["properties"]["margin"] == pytest.approx(r.margin(math.inf))
    assert "inf: " in repr(r)
    ax = r.plot()
    assert any("∞" in t.get_text() or "inf" in t.get_text() for t in ax.get_legend().get_texts())
    ax.figure.savefig(tmp_path / "stones.png")
    with pytest.raises(InvalidParameterError, match="n must be one of"):
        r.margin(5)


def test_bad_input() -> None:
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.45, 0.0))
    with pytest.raises(InvalidParameterError, match="constrain") as info:
        POINT.capture_regions(st, footholds=row(0.9), constrain="every")
    assert info.value.parameter == "constrain"
    with pytest.raises(InvalidParameterError, match="constrain"):
        POINT.capture_regions(st, constrain=3)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError) as info:
        POINT.capture_regions(st, constrain="all")
    assert info.value.parameter == "footholds"
    with pytest.raises(InvalidParameterError, match="N_MAX_STONES"):
        POINT.capture_regions(st, n_max=N_MAX_STONES + 1, footholds=row(0.9), constrain="all")
    with pytest.raises(InvalidTypeError, match="n_max"):
        POINT.capture_regions(st, n_max=2.0, footholds=row(0.9), constrain="all")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameterError, match="not convex"):
        POINT.capture_regions(st, footholds=[[(0, 0), (1, 0), (1, 1), (0.5, 0.2), (0, 1)]], constrain="all")
    batch = cap.State(com=np.zeros((2, 2)), com_velocity=np.full((2, 2), 0.3))
    with pytest.raises(InvalidParameterError, match="single state"):
        POINT.capture_regions(batch, footholds=row(0.9), constrain="all")
    # the default is unchanged
    a = POINT.capture_regions(st, footholds=row(0.9))
    b = POINT.capture_regions(st, footholds=row(0.9), constrain="next")
    np.testing.assert_array_equal(a.margins, b.margins)


def test_no_stones_and_captured_states() -> None:
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.45, 0.0))
    r = POINT.capture_regions(st, n_max=2, footholds=[], constrain="all")
    assert all(r.geometry(n).is_empty for n in r.n_values)
    captured = cap.State(com=(0.0, 0.0), com_velocity=(0.01, 0.0), foot_yaw=YAW)
    rc = FINITE.capture_regions(captured, n_max=2, footholds=row(0.5, half=0.1), constrain="all")
    assert rc.steps_to_capture == 0
    # ICP inside the foot: region C is the plane, every stone part in the step circle is a region
    assert rc.margin(1) == pytest.approx(sum(b.intersection(Point(0, 0).buffer(1.0, 256)).area for b in row(0.5, half=0.1)),
                                         rel=1e-3)

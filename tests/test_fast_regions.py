"""The raw-field region kernels (single state, batch, display polygons) against the numpy reference
and against independent constructions, on the edge classes: already captured, on the foot's edge
(half-plane), at a limit d_N, far states, and the 35-vertex foot of the authors' GUI."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Point, Polygon

import capturability as cap
from capturability import regions as rg

sys.path.insert(0, str(Path(__file__).resolve().parent))
from region_helpers import captured_batch, numpy_margins, random_batch  # noqa: E402

pytest.importorskip("numba", reason="numba not installed: the compiled kernel is optional")

ANTHRO = cap.presets.anthropomorphic()
MODELS = [ANTHRO.point_foot(), ANTHRO.without_reaction_mass(), ANTHRO, ANTHRO.reaction_mass_point_foot()]
if cap.presets.find_shared_data() is not None:
    GUI = cap.presets.paper_figures()  # the 35-vertex foot outline of the authors' GUI
    MODELS += [GUI.without_reaction_mass(), GUI]
IDS = [f"{m.name}-{len(m.foot_or_none.vertices) if m.foot_or_none is not None else 1}v" for m in MODELS]


@pytest.fixture(autouse=True)
def _compiled_ready() -> None:
    from capturability import _compiled

    assert _compiled.wait("_fast") is not None


def _tol(model: cap.GaitModel) -> float:
    return 1e-12 * math.pi * model.l_max**2


def _scaled(model: cap.GaitModel, s: cap.State) -> cap.State:
    z = model.z0
    return cap.State(com=s.com * z, com_velocity=s.com_velocity * z * model.omega0 / 3.2, ankle=s.ankle * z, foot_yaw=s.foot_yaw,
                     time_since_step=s.time_since_step * model.dt_step / 0.3, lunge=s.lunge, time=s.time)


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_single_and_batch_kernels_equal_numpy(model: cap.GaitModel) -> None:
    lunges = [cap.Lunge.available(), cap.Lunge.used()] + ([cap.Lunge.in_progress(0.0, 0.4)] if model.has_reaction_mass else [])
    for lg in lunges:
        s = _scaled(model, random_batch(np.random.default_rng(11), 120, lg, time=0.1))
        batch = model.capture_regions(s).margins
        assert np.max(np.abs(batch - numpy_margins(model, s, 4))) <= _tol(model)
        for i in range(0, 120, 17):  # the single-state path gives the batch's numbers exactly
            np.testing.assert_array_equal(model.capture_regions(s[i]).margins, batch[i])


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_captured_states_equal_numpy(model: cap.GaitModel) -> None:
    lg = cap.Lunge.used() if model.has_reaction_mass else cap.Lunge.available()
    s = captured_batch(model, np.random.default_rng(2), 150, lg)
    assert np.max(np.abs(model.capture_regions(s, n_max=3).margins - numpy_margins(model, s, 3))) <= _tol(model)


@pytest.mark.parametrize("model", [m for m in MODELS if m.has_foot and not m.has_reaction_mass], ids=lambda m: f"{len(m.foot.vertices)}v")
@pytest.mark.parametrize("t", [0.5, 0.25])
def test_icp_on_an_edge_gives_the_outer_half_plane(model: cap.GaitModel, t: float) -> None:
    """An ICP on an edge of the foot (at rest): region C is the outer half-plane (regions module docstring).

    Independent: shapely's buffer of a large half-plane polygon, clipped to a finely tessellated step disk.
    The numpy reference once shifted this half-plane (a tie of the fan's first and last edge angles).
    """
    foot = model.foot_or_none
    assert foot is not None
    v = foot.vertices
    j = 3 % len(v)
    a, b = v[j], v[(j + 1) % len(v)]
    for yaw, ankle in ((-2.106, (-0.19, 0.32)), (0.7, (0.1, -0.05))):
        c, s_ = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s_], [s_, c]])
        q = np.asarray(ankle) + rot @ (a + t * (b - a))
        d = rot @ (b - a) / np.linalg.norm(b - a)
        outward = np.array([d[1], -d[0]])  # CCW foot: the outside is to the right of the edge
        state = cap.State(com=q, com_velocity=(0.0, 0.0), ankle=ankle, foot_yaw=yaw)
        big = 50.0 * model.l_max
        half = Polygon([q + big * d, q + big * d + big * outward, q - big * d + big * outward, q - big * d])
        disk = Point(ankle).buffer(model.l_max, quad_segs=2048)
        regions = model.capture_regions(state, n_max=3)
        for lev, n in enumerate(regions.n_values):
            rho = model._d_no_lunge(n - 1)
            want = (half.buffer(rho, quad_segs=2048) if rho > 0 else half).intersection(disk).area
            assert regions.margins[lev] == pytest.approx(want, rel=2e-5)
        np.testing.assert_allclose(regions.margins, numpy_margins(model, state, 3), rtol=0, atol=_tol(model))


@pytest.mark.parametrize("model", MODELS[:4], ids=IDS[:4])
@pytest.mark.parametrize("n", [1, 2, 3])
def test_at_the_limit_d_n(model: cap.GaitModel, n: int) -> None:
    """A point-like ICP at distance l_max + d_{N-1} from the ankle, step allowed (k = 0), no lunge:
    the N-step region is one point (margin 0), the (N+1)-step region is not empty."""
    lg = cap.Lunge.used()
    foot = model.foot_or_none
    r_foot = 0.0 if foot is None else float(np.max(np.linalg.norm(foot.vertices, axis=1)))
    dist = model.l_max + model._d_no_lunge(n - 1)
    if foot is not None:  # the ICP beyond a vertex along its direction: region A's nearest point is that vertex
        v = foot.vertices[int(np.argmax(np.linalg.norm(foot.vertices, axis=1)))]
        u = v / np.linalg.norm(v)
        com = v + u * (dist - r_foot)
    else:
        u = np.array([1.0, 0.0])
        com = u * dist
    s = cap.State(com=com, com_velocity=(0.0, 0.0), time_since_step=model.dt_step, lunge=lg)
    regions = model.capture_regions(s, n_max=4)
    ref = numpy_margins(model, s, 4)
    np.testing.assert_allclose(regions.margins, ref, rtol=0, atol=_tol(model))
    assert regions.margins[n - 1] <= 1e-9 * model.l_max**2
    assert regions.margins[n] > 0


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_far_states_are_empty(model: cap.GaitModel) -> None:
    s = cap.State(com=[(0.0, 0.0), (1e200, 0.0), (0.0, 0.0)], com_velocity=[(0.0, 0.0), (0.0, 0.0), (1e300, -1e300)])
    r = model.capture_regions(s)
    np.testing.assert_array_equal(r.margins[1:], 0.0)
    one = model.capture_regions(s[1])
    np.testing.assert_array_equal(one.margins, 0.0)
    assert all(one[n].is_empty for n in one.n_values)


def _polygons_equal(model: cap.GaitModel, s: cap.State) -> None:
    fast = model.capture_regions(s)
    ref = model.capture_regions(s)
    _ = ref._data  # the numpy construction first: geometry() then takes the reference path
    for n in fast.n_values:
        f, g = fast[n], ref[n]
        assert f.geom_type == g.geom_type
        assert f.is_valid
        if g.area > 0:
            # the same inscribed polygon (collinear points kept): equal up to round-off
            assert f.symmetric_difference(g).area <= 1e-9 * model.l_max**2
            assert 0 <= fast.margin(n) - f.area <= f.length * fast.chord_tol * 1.000001
        else:
            assert f.is_empty == g.is_empty
            assert f.hausdorff_distance(g) <= 1e-12 * model.l_max if not g.is_empty else True


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_fast_polygons_equal_reference_polygons(model: cap.GaitModel) -> None:
    rng = np.random.default_rng(4)
    states = _scaled(model, random_batch(rng, 12, cap.Lunge.available()))
    captured = captured_batch(model, rng, 6, cap.Lunge.used() if model.has_reaction_mass else cap.Lunge.available())
    for s in [states[i] for i in range(12)] + [captured[i] for i in range(6)]:
        _polygons_equal(model, s)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=st.floats(-1.5, 1.5), y=st.floats(-1.5, 1.5), vx=st.floats(-3, 3), vy=st.floats(-3, 3), yaw=st.floats(-math.pi, math.pi),
       tss=st.sampled_from([0.0, 0.1, 0.3, 1.0]), lunge=st.sampled_from(["available", "used"]), which=st.integers(0, len(MODELS) - 1))
def test_single_state_property(x: float, y: float, vx: float, vy: float, yaw: float, tss: float, lunge: str, which: int) -> None:
    model = MODELS[which]
    z = model.z0
    s = cap.State(com=(x * z, y * z), com_velocity=(vx * z * model.omega0 / 3, vy * z * model.omega0 / 3), foot_yaw=yaw,
                  time_since_step=tss * model.dt_step, lunge=cap.Lunge(lunge))  # type: ignore[arg-type]
    r = model.capture_regions(s)
    np.testing.assert_allclose(r.margins, numpy_margins(model, s, 4), rtol=0, atol=_tol(model))
    assert np.all(np.diff(r.margins) >= -_tol(model))  # nested regions


def test_numpy_path_geometry_unchanged_when_forced(monkeypatch: pytest.MonkeyPatch) -> None:
    s = cap.State(com=(0.0, 0.0), com_velocity=(0.9, -0.4), time_since_step=0.1)
    fast = ANTHRO.capture_regions(s)
    monkeypatch.setenv("CAPTURABILITY_NO_NUMBA", "1")
    monkeypatch.setattr(rg, "_FAST", None)
    slow = ANTHRO.capture_regions(s)
    assert slow._data_ is not None
    for n in slow.n_values:
        assert fast[n].symmetric_difference(slow[n]).area <= 1e-9


def _general_path_margins(model: cap.GaitModel, s: cap.State, n_max: int) -> np.ndarray:
    """The margins of the general compiled path (validation and kernel inputs by _fast_capture.region_margins)."""
    from capturability._fast_capture import region_margins

    return region_margins(model, s, rg._n_values(n_max))[0][0]


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_lean_single_state_path_equals_general_path_and_numpy(model: cap.GaitModel) -> None:
    """The lean single-state path (regions._single_margins) gives the general compiled path's numbers
    exactly and numpy's to 1e-12, on random, 0-step capturable (edge, vertex, inside), far and at-the-limit
    states; states it does not take (a CoP, a lunge in progress) still get the reference's numbers."""
    rng = np.random.default_rng(21)
    lg = cap.Lunge.used() if model.has_reaction_mass else cap.Lunge.available()
    rand = _scaled(model, random_batch(rng, 30, cap.Lunge.available()))
    capt = captured_batch(model, rng, 20, lg)
    dist = model.l_max + model._d_no_lunge(1)  # exactly at the 2-step limit (point-like ICP, step allowed)
    edge = [cap.State(com=(dist, 0.0), com_velocity=(0.0, 0.0), time_since_step=model.dt_step, lunge=cap.Lunge.used()),
            cap.State(com=(1e200, 0.0), com_velocity=(0.0, 0.0)), cap.State(com=(0.0, 0.0), com_velocity=(1e300, -1e300))]
    states = [rand[i] for i in range(30)] + [capt[i] for i in range(20)] + edge
    for s in states:
        for n_max in (1, 4):
            lean = rg._single_margins(model, s, rg._n_values(n_max))
            assert lean is not None
            got = model.capture_regions(s, n_max=n_max)
            np.testing.assert_array_equal(got.margins, lean)
            np.testing.assert_array_equal(lean, _general_path_margins(model, s, n_max))
            np.testing.assert_allclose(lean, numpy_margins(model, model._tame_far_states(s), n_max).reshape(-1),
                                       rtol=0, atol=_tol(model))
    # not taken by the lean path: the general path answers (same numbers as numpy)
    others = [cap.State(com=(0.01, 0.0), com_velocity=(0.2, 0.1), cop=(0.0, 0.0))]
    if model.has_reaction_mass:
        others.append(cap.State(com=(0.0, 0.0), com_velocity=(0.9, -0.4), lunge=cap.Lunge.in_progress(0.0, 0.4), time=0.1))
    for s in others:
        assert rg._single_margins(model, s, rg._n_values(4)) is None
        np.testing.assert_allclose(model.capture_regions(s).margins, numpy_margins(model, s, 4), rtol=0, atol=_tol(model))


def test_lean_path_respects_the_forced_numpy_path(monkeypatch: pytest.MonkeyPatch) -> None:
    s = cap.State(com=(0.0, 0.0), com_velocity=(0.9, -0.4), time_since_step=0.1)
    assert ANTHRO.capture_regions(s)._data_ is None  # compiled (the lean path's constants now cached)
    monkeypatch.setattr(rg, "_FAST", False)
    assert ANTHRO.capture_regions(s)._data_ is not None  # numpy reference
    monkeypatch.setattr(rg, "_FAST", None)
    monkeypatch.setenv("CAPTURABILITY_NO_NUMBA", "1")
    assert ANTHRO.capture_regions(s)._data_ is not None


def test_lean_path_validates_like_the_general_path() -> None:
    with pytest.raises(cap.CapturabilityError, match="state"):
        ANTHRO.capture_regions("not a state")  # type: ignore[arg-type]
    with pytest.raises(cap.CapturabilityError, match="lunge"):  # a lunge in progress on a model without reaction mass
        ANTHRO.without_reaction_mass().capture_regions(
            cap.State(com=(0.0, 0.0), com_velocity=(0.9, -0.4), lunge=cap.Lunge.in_progress(0.0, 0.4), time=0.1))


@pytest.mark.parametrize("lo,hi,r,tol", [(0.0, 2 * math.pi, 1.0, 1e-4), (0.3, 1.9, 0.37, 1e-6), (-2.0, -1.999, 2.0, 1e-4),
                                         (1.0, 4.0, 1e-3, 1e-9)])
def test_arc_samples_by_rotation_equal_direct_evaluation(lo: float, hi: float, r: float, tol: float) -> None:
    """The display arcs (samples by rotating the radius vector) against cos/sin of each sample angle
    (the reference's arc_samples), to round-off, with the same count."""
    from capturability import _arcgeom as ag
    from capturability import _fast

    pts = np.zeros((200_000, 2))
    c = _fast._put_arc(pts, 0, 0.3, -0.2, r, lo, hi, tol)
    th = ag.arc_samples(lo, hi, r, tol)
    assert c == len(th)
    want = np.stack([0.3 + r * np.cos(th), -0.2 + r * np.sin(th)], -1)
    assert np.max(np.abs(pts[:c] - want)) <= 1e-12 * max(r, 1.0)
    np.testing.assert_array_equal(pts[c - 1], [0.3 + r * math.cos(hi), -0.2 + r * math.sin(hi)])  # the end exactly


# -- edge classes of the batch kernel's shortcuts (the crossings' order and side, the circle's term by one
# product, the far part of the wedge trimmed, the fan from unit vectors or, for wide cones, by angles) --------
def _outward(model: cap.GaitModel, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Points of the foot's boundary (foot frame; vertices and edge points) and their outward unit directions."""
    foot = model.foot_or_none
    if foot is None:
        ang = rng.uniform(-math.pi, math.pi, n)
        return np.zeros((n, 2)), np.stack([np.cos(ang), np.sin(ang)], -1)
    v = foot.vertices
    nxt = np.roll(v, -1, axis=0)
    e = nxt - v
    nrm = np.stack([e[:, 1], -e[:, 0]], -1) / np.linalg.norm(e, axis=1, keepdims=True)  # CCW: outward on the right
    i = rng.integers(0, len(v), n)
    t = rng.choice([0.0, 0.5, 0.9], n)
    pts = v[i] + t[:, None] * e[i]
    out = nrm[i].copy()
    at_vertex = t == 0.0  # a vertex: between the normals of its two edges
    mid = nrm[i] + np.roll(nrm, 1, axis=0)[i]
    out[at_vertex] = mid[at_vertex] / np.linalg.norm(mid[at_vertex], axis=1, keepdims=True)
    return pts, out


def _world(model: cap.GaitModel, local: np.ndarray, ankle: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return ankle + np.stack([c * local[:, 0] - s * local[:, 1], s * local[:, 0] + c * local[:, 1]], -1)


def _batch_equals_numpy_and_single(model: cap.GaitModel, s: cap.State, n_max: int = 4, singles: int = 12) -> np.ndarray:
    got = model.capture_regions(s, n_max=n_max).margins
    np.testing.assert_allclose(got, numpy_margins(model, model._tame_far_states(s), n_max), rtol=0, atol=_tol(model))
    for i in np.linspace(0, len(s.com) - 1, singles).astype(int):  # the single-state path: the batch's numbers exactly
        np.testing.assert_array_equal(model.capture_regions(s[int(i)], n_max=n_max).margins, got[i])
    return got


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_icp_just_outside_the_foot_equals_numpy(model: cap.GaitModel) -> None:
    """Effective ICPs just outside the foot (gaps from 1e-9 to 0.3 of the foot's size, beyond vertices and
    edge points): cones of lines of sight close to a half-plane (the fan by angles), narrow ones, lunge disks
    that just miss or just meet the foot; at rest and with a step pending."""
    rng = np.random.default_rng(31)
    n = 160
    foot = model.foot_or_none
    size = 1.0 if foot is None else float(np.ptp(foot.vertices, axis=0).max())
    local, out = _outward(model, rng, n)
    gap = size * 10.0 ** rng.uniform(-9, math.log10(0.3), n)
    if model.has_reaction_mass:  # about the lunge radius too: the disk just meets / just misses the foot
        r = float(model.lunge_offset_max)
        near = rng.uniform(0, 1, n) < 0.3
        gap[near] = r * (1.0 + rng.choice([-1e-9, 1e-9, -1e-4, 1e-4], int(near.sum())))
    ankle = rng.normal(0, 0.3 * model.z0, (n, 2))
    yaw = rng.uniform(-math.pi, math.pi, n)
    com = _world(model, local + gap[:, None] * out, ankle, yaw)
    for lg in ([cap.Lunge.available(), cap.Lunge.used()] if model.has_reaction_mass else [cap.Lunge.available()]):
        s = cap.State(com=com, com_velocity=np.zeros((n, 2)), ankle=ankle, foot_yaw=yaw,
                      time_since_step=rng.choice([0.0, 0.5 * model.dt_step, model.dt_step], n), lunge=lg)
        got = _batch_equals_numpy_and_single(model, s)
        assert np.all(np.diff(got, axis=1) >= -_tol(model))  # nested regions


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_near_the_limits_d_n_equals_numpy(model: cap.GaitModel) -> None:
    """Point-like ICPs (step allowed, k = 0) at l_max + d_{N-1} from the ankle and 1e-13 to 1e-3 (relative)
    inside or beyond it, for every level: the region touches the step circle (a tangency: crossings at one
    angle), just crosses it (a tiny lens: the circle's term near 0) or just misses it."""
    rng = np.random.default_rng(5)
    foot = model.foot_or_none
    rows = []
    for n in (1, 2, 3, 4, math.inf):
        dist = model.l_max + model._d_no_lunge(n - 1)
        for rel in (0.0, 1e-13, -1e-13, 1e-9, -1e-9, 1e-6, -1e-6, 1e-3, -1e-3):
            yaw = rng.uniform(-math.pi, math.pi)
            ankle = rng.normal(0, 0.3 * model.z0, 2)
            if foot is None:
                u = rng.normal(size=2)
                u /= np.linalg.norm(u)
                local = u * dist * (1 + rel)
            else:  # beyond the farthest vertex along its direction: region A's nearest point is that vertex
                v = foot.vertices[int(np.argmax(np.linalg.norm(foot.vertices, axis=1)))]
                u = v / np.linalg.norm(v)
                local = v + u * (dist * (1 + rel) - float(np.linalg.norm(v)))
            rows.append((_world(model, local[None, :], ankle[None, :], np.array([yaw]))[0], ankle, yaw))
    com = np.array([r[0] for r in rows])
    s = cap.State(com=com, com_velocity=np.zeros_like(com), ankle=np.array([r[1] for r in rows]),
                  foot_yaw=np.array([r[2] for r in rows]), time_since_step=model.dt_step, lunge=cap.Lunge.used())
    _batch_equals_numpy_and_single(model, s, singles=len(rows))


@pytest.mark.parametrize("model", MODELS, ids=IDS)
def test_large_and_small_magnitudes_equal_numpy(model: cap.GaitModel) -> None:
    """Fields from 1e-9 to 1e3 times the model's scale in one batch (broadcast yaw): tiny velocities and offsets
    (0-step capturable, on the foot's boundary up to round-off), far states (zero margins), and everything between."""
    rng = np.random.default_rng(17)
    n = 240
    z, w = model.z0, model.omega0
    mag = 10.0 ** rng.uniform(-9, 3, (n, 1))
    s = cap.State(com=rng.normal(0, 1, (n, 2)) * mag * z, com_velocity=rng.normal(0, 1, (n, 2)) * mag[::-1] * z * w,
                  ankle=rng.normal(0, 0.2 * z, (n, 2)), foot_yaw=0.3, time_since_step=rng.uniform(0, 1.5 * model.dt_step, n))
    got = _batch_equals_numpy_and_single(model, s)
    assert np.all(got >= 0) and np.all(got <= math.pi * model.l_max**2 * (1 + 1e-12))


@pytest.mark.parametrize("model", [m for m in MODELS if m.has_foot], ids=[i for m, i in zip(MODELS, IDS, strict=True) if m.has_foot])
def test_dense_random_batch_equals_numpy(model: cap.GaitModel) -> None:
    """A larger random batch (the benchmark's scale: every state class in proportion) in one call."""
    rng = np.random.default_rng(99)
    lg = cap.Lunge.available() if model.has_reaction_mass else cap.Lunge.used()
    _batch_equals_numpy_and_single(model, _scaled(model, random_batch(rng, 1500, lg)), singles=20)


@pytest.mark.parametrize(("poly", "rhos"), [
    # a sharp vertex at 0.9 R pointing away from the centre: its arc's ends are inside the step circle
    # at every level, its middle (farthest point, direction p) outside
    ([(0.9, 0.0), (-0.5, 0.05), (-0.5, -0.05)], [0.12, 0.15, 0.16, 0.14]),
    # a sharp vertex at 1.1 R pointing at the centre: its arc's ends are outside at every level, its
    # middle (nearest point, direction -p) inside
    ([(1.1, 0.0), (2.5, -0.05), (2.5, 0.05)], [0.12, 0.15, 0.2, 0.13]),
])
def test_vertex_arcs_crossing_only_in_their_middle(poly: list[tuple[float, float]], rhos: list[float]) -> None:
    """The areas kernel's classification of vertex arcs for all levels at once (inside or outside the
    step circle at every level by their ends) against shapely buffers of the polygon (2048 segments a
    quarter circle: area error ~1e-7 R^2; a wrong class would miss ~1e-2 R^2)."""
    from capturability import _fast

    p = np.array(poly)
    r = np.array(rhos)
    out = np.empty(len(r))
    _fast._areas(p, r, 1.0, max(1.0, float(np.abs(p).max())), _fast._scratch(len(p), len(r))[1], out)
    disk = Point(0.0, 0.0).buffer(1.0, quad_segs=2048)
    ref = [Polygon(poly).buffer(rho, quad_segs=2048).intersection(disk).area for rho in rhos]
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-5)


@pytest.mark.parametrize("n", [3, 4, 7, 40])
def test_polygon_inside_the_step_circle_at_every_level_steiner(n: int) -> None:
    """The areas kernel with every piece inside the step circle at every level (the vertex arcs summed
    by runs, each run's turn by one atan2; a run must not turn by pi or more) against Steiner's
    formula area(P ⊕ disk(rho)) = A + perimeter rho + pi rho^2 of a regular n-gon."""
    from capturability import _fast

    ang = 0.3 + 2.0 * math.pi * np.arange(n) / n
    p = 0.2 * np.column_stack([np.cos(ang), np.sin(ang)]) + [0.05, -0.03]
    r = np.array([0.1, 0.3, 0.5, 0.0, 0.2])
    out = np.empty(len(r))
    _fast._areas(p, r, 1.0, 1.0, _fast._scratch(n, len(r))[1], out)
    area = 0.5 * n * 0.2**2 * math.sin(2.0 * math.pi / n)
    perimeter = n * 2.0 * 0.2 * math.sin(math.pi / n)
    np.testing.assert_allclose(out, area + perimeter * r + math.pi * r**2, rtol=0, atol=1e-14)


def _near_cases(model: cap.GaitModel, rng: np.random.Generator, n: int) -> list[tuple[np.ndarray, np.ndarray, float, float]]:
    """Effective ICPs (ankle at the origin, foot rotated by a random yaw), k and lunge radius: random ones about the
    foot (narrow and wide cones of lines of sight), just outside its edges (cones near a half-plane: the fan by
    angles), on the line of an edge beyond a vertex (two vertices on an edge of the cone, so that an edge of region A
    is parallel to it), far away (a needle cone); k 0, 1e-9 or from 1e-3 to 5."""
    foot = model.foot_or_none
    assert foot is not None
    v = foot.vertices
    size = float(np.ptp(v, axis=0).max())
    radii = [0.0] + ([float(model.lunge_offset_max)] if model.has_reaction_mass else [])
    cases = []
    for i in range(n):
        yaw = rng.uniform(-math.pi, math.pi)
        c, s = math.cos(yaw), math.sin(yaw)
        rot = np.array([[c, -s], [s, c]])
        feet = np.ascontiguousarray(v @ rot.T)
        kind = i % 4
        j = int(rng.integers(len(v)))
        a, b = feet[j], feet[(j + 1) % len(v)]
        e = (b - a) / np.linalg.norm(b - a)
        out = np.array([e[1], -e[0]])  # outward normal of a CCW polygon's edge
        if kind == 0:
            xi = rng.normal(0, 1.5 * model.l_max, 2)
        elif kind == 1:
            xi = a + rng.uniform(0.05, 0.95) * (b - a) + size * 10.0 ** rng.uniform(-6, -0.5) * out
        elif kind == 2:
            xi = b + size * 10.0 ** rng.uniform(-3, 1) * e  # beyond vertex b on the edge's line
        else:
            xi = 10.0 ** rng.uniform(0.5, 2) * model.l_max * np.array([c, s])
        k = float(rng.choice([0.0, 1e-9, 10.0 ** rng.uniform(-3, math.log10(5.0))]))
        cases.append((np.ascontiguousarray(xi), feet, k, float(rng.choice(radii))))
    return cases


def _definition_areas(model: cap.GaitModel, xi: np.ndarray, feet: np.ndarray, k: float, radius: float,
                      rhos: np.ndarray) -> np.ndarray:
    """Areas of (W ⊕ disk(rho)) ∩ disk(0, l_max) by the definitions, with shapely (ankle at the origin): region
    A = (1 + k) xi - k F; the cone of lines of sight from the foot's vertices through the lunge disk about xi (the
    tangents to it), by angles about the direction from the foot's mean to xi; W the convex hull of A plus a fan of
    400 directions of that cone, 50 m long (the step disk is about 1 m); the offset and the disk 2048-gons."""
    base = math.atan2(xi[1] - feet[:, 1].mean(), xi[0] - feet[:, 0].mean())
    angs = []
    for f in feet:
        w = xi - f
        a = math.atan2(w[1], w[0])
        half = math.asin(min(radius / float(np.linalg.norm(w)), 1.0)) if radius > 0 else 0.0
        angs += [(a + sg * half - base + math.pi) % (2 * math.pi) - math.pi for sg in (-1.0, 1.0)]
    fan = [np.zeros(2)] + [50.0 * np.array([math.cos(t), math.sin(t)]) for t in base + np.linspace(min(angs), max(angs), 400)]
    region_a = (1.0 + k) * xi - k * feet
    w_def = MultiPoint([a + f for a in region_a for f in fan]).convex_hull
    disk = Point(0.0, 0.0).buffer(model.l_max, quad_segs=512)
    return np.array([w_def.buffer(float(r), quad_segs=512).intersection(disk).area for r in rhos])


@pytest.mark.parametrize("model", [m for m in MODELS if m.has_foot], ids=[i for m, i in zip(MODELS, IDS, strict=True) if m.has_foot])
def test_near_wedge_areas_equal_the_definitions(model: cap.GaitModel) -> None:
    """The margins' kernel builds only the near part of the wedge W = A ⊕ fan (``_fast._near_wedge``: the chain of
    region A next to the cone's apex and four far points). Its exact areas, offset by every level's rho and clipped
    to the step disk, against the definitions (:func:`_definition_areas`, shapely; tessellation error ~1e-6 of the
    disk) on the edge classes of :func:`_near_cases`. Among them, ICPs on the line of a foot edge with k = 1e-9
    (a step allowed 0.3 ns from now): region A is 1e-9 of the foot, and one of its edges is parallel to the cone's
    edge. There the wedge built whole (``near=False``: edges merged by angle, vertices by running sums) has near
    vertices off by the round-off of the far ones, and its areas were wrong by up to 2 m² in 19 of 1,440 such
    cases (the numpy reference's too); this polygon's areas are those of the definitions. Most cases must take the
    near path (else the test would check nothing)."""
    from capturability import _fast, _fast_capture

    n_values = model.capture_regions(cap.State(com=(0.0, 0.0), com_velocity=(0.3, 0.0))).n_values
    _, offsets, q = _fast_capture.region_params(model, n_values)
    l_max, z0 = model.l_max, model.z0
    near_used = 0
    cases = _near_cases(model, np.random.default_rng(5), 120)
    cases += [c for c in _near_cases(model, np.random.default_rng(6), 480)[2::4] if c[2] == 1e-9]  # more on-line, tiny A
    for xi, feet, k, radius in cases:
        ankle = np.zeros(2)
        whole = _fast._scratch(len(feet), len(offsets))
        bufs = _fast._scratch(len(feet), len(offsets))
        plane, w, delta = _fast._prepare(xi, radius, ankle, feet, k, z0, q[_fast.Q_WINDOW], q[_fast.Q_TOLB], whole[0], False)
        plane_p, p, delta_p = _fast._prepare(xi, radius, ankle, feet, k, z0, q[_fast.Q_WINDOW], q[_fast.Q_TOLB], bufs[0], True)
        assert plane == plane_p and delta == delta_p
        if plane:
            continue
        p = np.array(p)
        if len(p) != len(w) or not np.array_equal(p, np.array(w)):
            near_used += 1
        rhos = np.ascontiguousarray(delta + offsets)
        out = np.empty(len(rhos))
        pt, scale = _fast._trim(p, l_max + float(rhos.max()), bufs[1][5])
        _fast._areas(np.ascontiguousarray(pt), rhos, l_max, max(l_max, scale), bufs[1], out)
        want = _definition_areas(model, xi, feet, k, radius, rhos)
        assert np.max(np.abs(out - want)) <= 2e-5 * math.pi * l_max**2, (xi, k, radius, out, want)
    assert near_used >= 0.5 * len(cases), near_used


@pytest.mark.parametrize("model", [m for m in MODELS if m.has_foot], ids=[i for m, i in zip(MODELS, IDS, strict=True) if m.has_foot])
def test_icp_on_an_edge_line_with_a_step_just_allowed_equals_the_definitions(model: cap.GaitModel) -> None:
    """States whose effective ICP lies on the line of a foot edge beyond its vertex, 0.3 ns before the step is
    allowed (k = 1e-9: region A is 1e-9 of the foot, one of its edges parallel to the cone's). The numpy reference
    (its Minkowski sum summed the edges one after another) and the compiled path (the whole wedge, as the display
    polygons use it) gave margins off by up to 2 m², not nested, in 19 of 1,440 such cases; margins (reference and
    compiled) and the display polygons now equal the definitions (:func:`_definition_areas`)."""
    rng = np.random.default_rng(8)
    cases = [c for c in _near_cases(model, rng, 160)[2::4]]  # kind 2: on the line of an edge beyond a vertex
    v = model.foot_or_none.vertices  # type: ignore[union-attr]
    com, yaw = [], []
    for xi, feet, _, _ in cases:
        com.append(xi)
        yaw.append(math.atan2(feet[0, 1], feet[0, 0]) - math.atan2(v[0, 1], v[0, 0]))
    tss = model.dt_step - math.log1p(1e-9) / model.omega0
    k = math.expm1(model.omega0 * (model.dt_step - tss))
    lunge = cap.Lunge.used() if model.has_reaction_mass else cap.Lunge.available()
    s = cap.State(com=np.array(com), com_velocity=np.zeros((len(com), 2)), ankle=np.zeros((len(com), 2)),
                  foot_yaw=np.array(yaw), time_since_step=np.full(len(com), tss), lunge=lunge)
    regions = model.capture_regions(s)
    ref = numpy_margins(model, s, 4)
    n_values = regions.n_values
    offsets = np.array([model._d_no_lunge(n - 1) for n in n_values])
    tol = 2e-5 * math.pi * model.l_max**2
    for i, (xi, feet, _, _) in enumerate(cases):
        want = _definition_areas(model, xi, feet, k, 0.0, offsets)
        assert np.max(np.abs(ref[i] - want)) <= tol, (i, ref[i], want)
        assert np.max(np.abs(regions.margins[i] - want)) <= tol, (i, regions.margins[i], want)
    for i in range(0, len(cases), 5):  # the display polygons (compiled and numpy): their areas, to the chord tolerance
        one = model.capture_regions(s[i])
        want = _definition_areas(model, cases[i][0], cases[i][1], k, 0.0, offsets)
        for j, n in enumerate(n_values):
            assert abs(one[n].area - want[j]) <= tol + one[n].length * one.chord_tol * 1.000001, (i, n)
        _polygons_equal(model, s[i])

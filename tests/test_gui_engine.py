"""The explorer's session logic (capturability.gui.engine), without a browser.

Reference values come from independent computations: the ICP closed form (eq. 13) for the
CoM closed form the engine uses, a numerical ODE integration (scipy) of eq. (29a) for the
lunge, the general-state theory (``steps_to_capture``) for automatic capture, and hand
calculations for pushes and steps.
"""

from __future__ import annotations

import io
import json
import math

import numpy as np
import pytest

pytest.importorskip("panel")

import capturability as cap  # noqa: E402
from capturability import presets  # noqa: E402
from capturability.dynamics import icp_evolution  # noqa: E402
from capturability.errors import CapturabilityError, InvalidParameterError, LungeConstraintError  # noqa: E402
from capturability.gui.engine import MODEL_KINDS, Explorer, Parameters, kind_from_flags  # noqa: E402

KINDS = tuple(MODEL_KINDS)


def explorer(kind: str = "reaction_mass", preset: str = "anthropomorphic") -> Explorer:
    return Explorer(Parameters.from_preset(preset), kind)


def test_flags_map_to_the_four_models() -> None:
    assert {kind_from_flags(f, r) for f in (False, True) for r in (False, True)} == set(KINDS)
    for kind in KINDS:
        m = explorer(kind).model
        assert m.name == kind
        assert (m.has_foot, m.has_reaction_mass) == MODEL_KINDS[kind]


def test_presets_reproduce_the_library_presets() -> None:
    a = Parameters.from_preset("anthropomorphic").build("reaction_mass")
    ref = presets.anthropomorphic()
    # d_inf = 0.664 m of Sec. 8, computed independently by the library's closed form (45b)
    assert a.capture_limit(math.inf) == pytest.approx(ref.capture_limit(math.inf), rel=1e-12)
    assert a.capture_limit(math.inf) == pytest.approx(0.664, abs=5e-4)


@pytest.mark.parametrize("kind", KINDS)
def test_free_motion_matches_the_icp_closed_form(kind: str) -> None:
    """Many small frames equal eq. (13) for a constant CMP (CoP at the ankle)."""
    ex = explorer(kind)
    xi0, cop = ex.icp(), ex.sim.cop.copy()
    for _ in range(37):
        ex.advance(0.25 * ex.model.dt_step / 37)
    expected = icp_evolution(xi0, cop, 0.25 * ex.model.dt_step, ex.omega0)
    np.testing.assert_allclose(ex.icp(), expected, rtol=0, atol=1e-12)


def test_lunge_matches_numerical_integration() -> None:
    """CoM under the bang-bang CMP (Sec. 7.2) vs. RK45 integration of eq. (29a)."""
    from scipy.integrate import solve_ivp

    ex = explorer("reaction_mass")
    m = ex.model
    ex.options.optimal_lunge = False
    ex.options.lunge_angle = 0.4
    com0, vel0, cop = ex.sim.com.copy(), ex.sim.vel.copy(), ex.sim.cop.copy()
    assert ex.start_lunge()
    assert not ex.start_lunge()  # only once
    T = 2 * m.dt_rm_max + 0.05
    for _ in range(50):
        ex.advance(T / 50)
    w = m.omega0
    off = m.tau_hip_max / (m.mass * m.g) * np.array([math.cos(0.4), math.sin(0.4)])

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        cmp = cop + (off if t < m.dt_rm_max else (-off if t < 2 * m.dt_rm_max else 0.0))
        return np.concatenate([y[2:], w**2 * (y[:2] - cmp)])

    sol = solve_ivp(rhs, (0, T), np.concatenate([com0, vel0]), rtol=1e-11, atol=1e-12,
                    t_eval=[T], max_step=m.dt_rm_max / 50)
    np.testing.assert_allclose(ex.sim.com, sol.y[:2, -1], atol=1e-7)
    np.testing.assert_allclose(ex.sim.vel, sol.y[2:, -1], atol=1e-6)
    assert ex.sim.lunge.status == "used"
    # the lunge's net effect on the ICP is -Δr_CMP* e^{ω t} (eq. 38-40)
    no_lunge = icp_evolution(com0 + vel0 / w, cop, T, w)
    shift = no_lunge - ex.icp()
    np.testing.assert_allclose(shift, m.lunge_offset_max * np.exp(w * T) * off / np.linalg.norm(off), atol=1e-9)


def test_step_waits_for_the_minimum_step_time_and_respects_l_max() -> None:
    ex = explorer("finite_foot")
    m = ex.model
    ex.advance(0.1)
    assert not ex.request_step((m.l_max * 1.01, 0.0))
    assert "refused" in ex.message and "l_max" in ex.message
    target = (0.3, 0.1)
    assert ex.request_step(target)
    assert ex.sim.stance == 1  # not yet: dt_step has not passed
    for _ in range(10):
        ex.advance(0.05)
    assert ex.sim.stance == 2
    np.testing.assert_allclose(ex.sim.ankle, target)
    assert ex.sim.t_step == pytest.approx(m.dt_step, abs=1e-12)  # exactly at the earliest step time
    np.testing.assert_allclose(ex.sim.cop, target)  # CoP reset to the new ankle
    assert len(ex.sim.footprints) == 1


def test_cop_inside_foot_only_and_optimal_cop() -> None:
    ex = explorer("finite_foot")
    assert ex.set_cop((0.1, 0.0))
    np.testing.assert_allclose(ex.cmp(), (0.1, 0.0))
    assert not ex.set_cop((0.5, 0.5))
    assert "outside" in ex.message
    ex.options.optimal_cop = True
    ex._apply_optimal_cop()
    # nearest foot point to the ICP: no foot point is closer (dense sampling of the foot)
    foot = ex.foot_world()
    u = np.random.default_rng(0).dirichlet(np.ones(len(foot)), 4000)
    samples = u @ foot
    best = np.min(np.linalg.norm(samples - ex.icp(), axis=1))
    assert np.linalg.norm(ex.sim.cop - ex.icp()) <= best + 1e-12
    pt = explorer("point_foot")
    assert not pt.set_cop((0.01, 0.0))


def test_push_changes_velocity_by_impulse_over_mass() -> None:
    ex = explorer("reaction_mass")
    v0 = ex.sim.vel.copy()
    ex.push(math.pi / 2, 14.0)  # 14 N s on 70 kg: 0.2 m/s
    np.testing.assert_allclose(ex.sim.vel - v0, (0.0, 0.2), atol=1e-12)
    with pytest.raises(InvalidParameterError):
        ex.push(0.0, -1.0)


@pytest.mark.parametrize("preset", ["anthropomorphic", "paper_figures"])
@pytest.mark.parametrize("kind", KINDS)
def test_automatic_capture_stops_in_steps_to_capture(kind: str, preset: str) -> None:
    """MinimumStepCapture drives the live simulation; it stops in exactly steps_to_capture steps."""
    if preset == "paper_figures" and presets.find_shared_data() is None:
        pytest.skip("shared data (GUI foot outline) not found")
    ex = explorer(kind, preset)
    expected = ex.steps_needed()
    assert isinstance(expected, int) and expected >= 1
    ex.options.auto_capture = True
    steps_at_capture = None
    for _ in range(int(8 * ex.model.dt_step * 60)):
        ex.advance(1 / 60)
        if steps_at_capture is None and ex._zero_step_capturable(1e-9) and ex.sim.lunge.status != "in_progress":
            steps_at_capture = ex.sim.stance - 1
    assert steps_at_capture == expected
    assert ex.sim.stance - 1 == expected  # and stays put
    assert ex.steps_needed() in (0, 1) and ex._zero_step_capturable(1e-6)


def test_lunge_constraint_is_reported_and_allow_long_lunge_accepts() -> None:
    p = Parameters.from_preset("anthropomorphic")
    bad = Parameters.from_dict({"allow_long_lunge": "false"}, base=p)
    with pytest.raises(LungeConstraintError, match="allow_long_lunge"):
        bad.build("reaction_mass")
    bad.build("finite_foot")  # models without reaction mass do not care
    ex = explorer("reaction_mass")
    with pytest.raises(LungeConstraintError):
        ex.set_params(bad)
    assert ex.params == p  # unchanged


def test_parameter_errors_name_the_parameter() -> None:
    p = Parameters.from_preset("anthropomorphic")
    with pytest.raises(InvalidParameterError, match="z0"):
        Parameters.from_dict({"z0": "-1"}, base=p)
    with pytest.raises(InvalidParameterError, match="l_max"):
        Parameters.from_dict({"l_max": "abc"}, base=p)
    with pytest.raises(InvalidParameterError, match="unknown"):
        Parameters.from_dict({"zz": 1}, base=p)


def test_query_round_trip_reproduces_the_view() -> None:
    ex = explorer("finite_foot")
    ex.request_step((0.2, 0.1))
    ex.advance(0.35)
    ex.add_foothold([(0.5, -0.2), (0.8, -0.2), (0.8, 0.2), (0.5, 0.2)])
    ex.set_params(Parameters.from_dict({"l_max": 0.8}, base=ex.params))
    q = ex.to_query()
    ex2 = Explorer.from_query({k: [v.encode()] for k, v in q.items()})  # as Bokeh hands them over
    assert ex2.kind == "finite_foot" and ex2.params == ex.params
    s1, s2 = ex.state(), ex2.state()
    for f in ("com", "com_velocity", "ankle", "foot_yaw", "time_since_step"):
        np.testing.assert_allclose(getattr(s2, f), getattr(s1, f), atol=1e-8)
    np.testing.assert_allclose(ex2.footholds[0], ex.footholds[0])
    assert ex2.regions().margins[1] == pytest.approx(ex.regions().margins[1], rel=1e-6)


@pytest.mark.parametrize("query, name", [
    ({"model": "flying"}, "model"),
    ({"state": "{not json"}, "state"),
    ({"state": json.dumps({"com": [0, 0]})}, "com_velocity"),
    ({"z0": "nan"}, "z0"),
    ({"footholds": "[[1, 2]]"}, "stepping stone"),
    ({"bogus": "1"}, "unknown"),
])
def test_malformed_query_raises_typed_errors(query: dict[str, str], name: str) -> None:
    with pytest.raises(CapturabilityError, match=name):
        Explorer.from_query(query)


def test_state_json_round_trip_and_bad_files() -> None:
    ex = explorer("reaction_mass")
    ex.start_lunge()
    ex.advance(0.1)
    data = json.loads(ex.to_json())
    ex2 = explorer("point_foot")
    ex2.load_dict(data)
    assert ex2.kind == "reaction_mass"
    assert ex2.state().lunge == ex.state().lunge
    np.testing.assert_allclose(ex2.state().com, ex.state().com)
    with pytest.raises(CapturabilityError):
        ex2.load_dict({"state": {"com": [0, 0], "com_velocity": [0, 0], "cop": [5, 5]}})
    assert ex2.kind == "reaction_mass"  # unchanged after a failed load


def test_regions_clipped_to_footholds() -> None:
    ex = explorer("reaction_mass")
    full = ex.regions().margins[math.inf]
    stone = [(0.1, -0.1), (0.3, -0.1), (0.3, 0.1), (0.1, 0.1)]
    ex.add_foothold(stone)
    clipped = ex.regions().margins[math.inf]
    assert 0 < clipped <= 0.04 + 1e-12 < full  # at most the stone's area, 0.2 m x 0.2 m
    assert not ex.request_step((0.6, 0.3))
    assert "stepping stone" in ex.message
    assert ex.request_step((0.2, 0.0))


@pytest.mark.parametrize("kind", ["finite_foot", "reaction_mass"])
def test_regions_are_kept_while_the_icp_stays_and_recomputed_when_it_moves(kind: str) -> None:
    """The regions depend on the ICP (eq. 8), not on the CoM and its velocity apart: a state with the same ICP
    keeps the drawn regions (they equal the library's for that state), a moved ICP or a finer tolerance recomputes."""
    ex = explorer(kind, "paper_figures")  # omega0 = 1 and dyadic offsets: the same ICP to the last bit
    ex.display_tol = 1e-3
    first = ex.regions()
    icp, com0 = ex.icp().copy(), ex.sim.com.copy()
    new_com = com0 + np.array([0.0625, -0.03125])
    ex.set_com(new_com, (icp - new_com) * ex.omega0)
    st = ex.state()
    assert np.array_equal(st.com + st.com_velocity / ex.model.omega0, icp) and not np.allclose(st.com, com0)
    R = ex.model.capture_regions(st, n_max=4)
    kept = ex.regions()
    assert kept is first  # not recomputed
    for n in (1, 2, 4, math.inf):
        assert kept.margins[n] == pytest.approx(R.margin(n), rel=1e-9, abs=1e-12)
    ex.push(0.0, 0.2)
    moved = ex.regions()
    assert moved is not kept
    R2 = ex.model.capture_regions(ex.state(), n_max=4)
    assert moved.margins[1] == pytest.approx(R2.margin(1), rel=1e-9, abs=1e-12) and moved.margins[1] != kept.margins[1]
    ex.display_tol = 1e-4
    finer = ex.regions()
    assert finer is not moved
    count = sum(len(r[0]) for poly in finer.polygons[1] for r in poly)
    assert count > sum(len(r[0]) for poly in moved.polygons[1] for r in poly)


def test_steps_needed_respects_stepping_stones() -> None:
    """Issue 8 item 11 in the explorer: with stones, "steps needed" counts only steps onto them.

    A stone far beyond the step circle leaves no region: not capturable on the stones although
    the model alone (no stones) says a number; a stone on the ICP gives the count of the
    library's clipped regions, which here equals the model's.
    """
    ex = explorer("finite_foot")
    free = ex.steps_needed()
    assert free is not None
    ex.add_foothold([(5.0, 5.0), (5.2, 5.0), (5.2, 5.2), (5.0, 5.2)])  # > l_max away: unreachable
    assert ex.regions().margins[math.inf] == 0.0
    assert ex.steps_needed() is None
    from shapely.geometry import Polygon

    ex2 = explorer("finite_foot")
    c = np.asarray(ex2.model.icp(ex2.state()), dtype=float)
    ex2.add_foothold([tuple(c + d) for d in ((-0.2, -0.2), (0.2, -0.2), (0.2, 0.2), (-0.2, 0.2))])
    regs = ex2.model.capture_regions(ex2.state(), n_max=4, footholds=[Polygon(ex2.footholds[0])])
    assert ex2.steps_needed() == regs.steps_to_capture == free


def test_export_png_svg() -> None:
    from PIL import Image

    from capturability.gui.export import render_view

    ex = explorer("reaction_mass")
    png = render_view(ex, (-1, 1), (-1, 1), "png")
    img = Image.open(io.BytesIO(png))
    assert img.format == "PNG" and img.size[0] > 400
    svg = render_view(ex, (-1, 1), (-1, 1), "svg").decode()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg and "ICP" in svg


def test_figure_state_is_the_initial_state() -> None:
    if presets.find_shared_data() is None:
        pytest.skip("shared data (GUI foot outline) not found")
    ex = explorer("reaction_mass", "paper_figures")
    s = presets.figure_state()
    np.testing.assert_allclose(ex.sim.com, s.com)
    np.testing.assert_allclose(ex.icp(), cap.instantaneous_capture_point(s.com, s.com_velocity, 1.0))


def test_optimal_foot_orientation_points_the_toe_at_the_icp() -> None:
    """Footnote 6: with the option on, the new foot's toe points at the (effective) ICP at the step."""
    for optimal in (True, False):
        ex = explorer("finite_foot")
        ex.options.optimal_yaw = optimal
        yaw0 = ex.sim.yaw
        ex.request_step((0.2, -0.1))
        ex.advance(ex.model.dt_step + 1e-6)
        assert ex.sim.stance == 2
        foot = ex.model.foot_or_none
        assert foot is not None
        d = ex.icp() - ex.sim.ankle  # 1e-6 s after the step: the direction has not moved measurably
        toe = ex.sim.yaw + foot.toe_angle
        if optimal:
            assert math.remainder(toe - math.atan2(d[1], d[0]), 2 * math.pi) == pytest.approx(0.0, abs=1e-5)
        else:
            assert ex.sim.yaw == yaw0


def test_gui_command_prints_url_and_serves_locally() -> None:
    """``capturability gui --json`` prints the URL; the page and its scripts come from the server itself."""
    import re
    import subprocess
    import sys
    import urllib.request

    proc = subprocess.Popen([sys.executable, "-m", "capturability.cli", "gui", "--no-browser", "--port", "0", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        url = json.loads(proc.stdout.readline())["url"]
        assert url.startswith("http://127.0.0.1:") and url.endswith("/explorer")
        page = urllib.request.urlopen(url, timeout=30).read().decode()
        scripts = re.findall(r'<script[^>]+src="([^"]+)"', page)
        assert scripts and all(not s.startswith(("http:", "https:", "//")) for s in scripts), scripts  # relative: same server
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    bad = subprocess.run([sys.executable, "-m", "capturability.cli", "gui", "--port", "70000", "--no-browser"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--port" in bad.stderr


def test_steps_needed_beyond_n_max_on_stones_every_step() -> None:
    """With every step on a stone, a state capturable only in more than 4 steps reads "5–N", not "not capturable".

    Scene of tests/test_stone_regions_inf.py (hand calculation, eq. 22 unrolled): point stones every
    0.98 m, ICP 0.571 m ahead; 4 steps on the stones cannot capture, the limit can (part of stone 1).
    """
    from shapely.geometry import box

    from capturability.gui.app import _steps_text
    from capturability.gui.regions_layer import MoreSteps, compute_regions, footholds_geometry

    model = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
    st = cap.State(com=(0.0, 0.0), com_velocity=(0.571, 0.0))
    stones = [np.asarray(box(0.98 * k - 0.005, -0.005, 0.98 * k + 0.005, 0.005).exterior.coords[:-1]) for k in range(1, 15)]
    view = compute_regions(model, st, stones, constrain="all")
    regs = model.capture_regions(st, n_max=4, footholds=footholds_geometry(stones), constrain="all")
    assert regs.steps_to_capture is None and regs.margin(math.inf) > 0.0
    (steps,) = view.steps
    assert steps == MoreSteps(5, regs.inf_depth) and _steps_text(steps) == f"5–{regs.inf_depth}"
    # with the next step only constrained the count is the library's (the later steps land anywhere)
    nxt = compute_regions(model, st, stones, constrain="next")
    assert nxt.steps == (model.capture_regions(st, n_max=4, footholds=footholds_geometry(stones)).steps_to_capture,)

"""The paper's figures: what each one shows, checked against the paper's numbers and formulas.

Hand values: Figure 4's state (caption) gives the ICP (0.3, 0.1) by eq. (7); the d_N of
Figure 5 follow recursion (16) with l_max = dt_s = 1; Figure 10's boundary case ends at the
CoP by eq. (38); the Sec. 8 d_inf values are printed in the paper to three decimals.
"""

from __future__ import annotations

import math
import re

import matplotlib

matplotlib.use("Agg")
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from PIL import Image  # noqa: E402
from shapely.geometry import Point, Polygon  # noqa: E402

import capturability as cap  # noqa: E402
from capturability import figures as F  # noqa: E402
from capturability import plotting, presets  # noqa: E402

from .conftest import paper_figures_model  # noqa: E402

E = math.exp(-1.0)


def hand_d(n: int, r: float = 0.0, lunge: float = 0.0) -> float:
    """Recursion (16)/(26a) with l_max = 1, dt_s' = 1; plus the one-off lunge margin."""
    d = r
    for _ in range(n):
        d = (1.0 - r + d) * E + r
    return d + lunge


def legend_texts(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


# ----------------------------------------------------------------------------- Figure 4
def test_figure_4_icp_moves_away_on_the_line_and_com_obeys_eq_5():
    fig = F.figure_4(t_max=1.0)
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0
    (icp,) = plotting.find_artists(ax, "icp")
    assert (icp.get_xdata()[0], icp.get_ydata()[0]) == pytest.approx((0.3, 0.1), abs=1e-12)  # eq. (7)
    (tr,) = plotting.find_artists(ax, "icp_trajectory")
    xy = np.column_stack([tr.get_xdata(), tr.get_ydata()])
    # Theorem 1: on the line through the foot (origin) and the ICP, away from it, |r_ic| grows as e^t
    assert np.abs(xy[:, 0] * 0.1 - xy[:, 1] * 0.3).max() < 1e-12
    assert np.linalg.norm(xy[-1]) / np.linalg.norm(xy[0]) == pytest.approx(math.e, rel=1e-12)
    (cm,) = plotting.find_artists(ax, "com_trajectory")
    c = np.column_stack([cm.get_xdata(), cm.get_ydata()])
    h = 1.0 / (len(c) - 1)
    acc = (c[2:] - 2 * c[1:-1] + c[:-2]) / h**2
    assert np.abs(acc - c[1:-1]).max() < 1e-3  # eq. (5): r'' = r - r_ankle, finite differences
    assert c[0] == pytest.approx((-0.4, 0.4)) and (c[1] - c[0]) / h == pytest.approx((0.7, -0.3), abs=5e-3)
    texts = legend_texts(ax)
    assert {"CoM trajectory (eq. 4)", "ICP trajectory (eq. 13)", "CoM", "ICP", "ankle"} <= set(texts)


# ----------------------------------------------------------------------------- Figure 5
def test_figure_5_evolution_is_three_step_capturable_and_levels_follow_16():
    ev = F.figure_5_evolution()
    d = [hand_d(n) for n in range(4)]
    assert d[2] < ev["d0"] <= d[3]
    assert ev["steps"] == 3 and ev["step_times"] == pytest.approx([1.0, 2.0, 3.0])
    # caption: after the first step 2-step capturable, after the second 1-step, after the third captured
    a = ev["after"]
    assert d[1] < a[0] <= d[2] and d[0] < a[1] <= d[1] and a[2] == 0.0
    assert ev["before"][0] > 1.0  # "the distance at dt_s is larger than l_max"
    assert ev["before"][0] == pytest.approx(ev["d0"] * math.e, rel=1e-12)  # eq. (13)
    fig = F.figure_5()
    ax = fig.axes[0]
    for n in range(4):
        (h,) = plotting.find_artists(ax, f"d_{n}")
        assert h.get_ydata()[0] == pytest.approx(d[n], abs=1e-12)
    (hinf,) = plotting.find_artists(ax, "d_inf")
    assert hinf.get_ydata()[0] == pytest.approx(E / (1 - E), abs=1e-12)  # eq. (17b)
    assert "3-step capture" in ax.get_title()
    # the library agrees that a just-stepped state at that distance needs 3 steps
    m = F.unit_point_foot()
    assert m.steps_to_capture(cap.State(com=(ev["d0"], 0.0), com_velocity=(0.0, 0.0))) == 3


def test_figure_5_evolution_matches_the_simulation():
    sim = pytest.importorskip("capturability.simulation")
    ctl = pytest.importorskip("capturability.controllers")
    ev = F.figure_5_evolution()
    m = F.unit_point_foot()
    traj = sim.simulate(m, cap.State(com=(ev["d0"], 0.0), com_velocity=(0.0, 0.0)), ctl.MinimumStepCapture(), 3.5)
    assert traj.captured and traj.n_steps == 3
    assert [t for t, _ in traj.steps] == pytest.approx(ev["step_times"], abs=1e-9)
    for (t, pos), after in zip(traj.steps, ev["after"], strict=True):
        i = int(np.nonzero(np.isclose(traj.times, t))[0][-1])  # the sample just after the step
        assert np.linalg.norm(traj.icp[i] - np.asarray(pos)) == pytest.approx(after, abs=1e-9)


def test_figure_5_rejects_a_distance_beyond_d_inf():
    with pytest.raises(cap.errors.InvalidParameterError, match="distance"):
        F.figure_5_evolution(distance=0.6)


# ----------------------------------------------------------------------------- Figure 10
def test_figure_10_boundary_case_ends_at_the_cop():
    m = paper_figures_model()
    p = F.figure_10_profile(m)
    u = 0.5  # tau_hip,max / (m g) with the caption's values
    t_rm = math.sqrt(1.0 * 0.125 / 0.5)  # eq. (32): 2 dt_RM = 1 (caption of Figure 11)
    assert p["offset"] == pytest.approx(u) and p["t_rm"] == pytest.approx(0.5)
    r = m.r_max
    lunge = u * (1 - math.exp(-t_rm)) ** 2  # eq. (39d)
    assert p["d0"] == pytest.approx(r + lunge, abs=1e-12)  # eq. (41)
    icp = p["icp"]
    assert icp[-1] == pytest.approx(p["cop"], abs=1e-12)  # ends exactly at the CoP (Figure 10b)
    assert p["cop"] == pytest.approx((r, 0.0), abs=1e-12)
    low = r + u + (lunge - u) * math.exp(t_rm)  # end of the first bang, eq. (36)
    assert icp[p["split"], 0] == pytest.approx(low, abs=1e-12)
    assert 0.0 < low < r  # pulled inside the foot
    fig = F.figure_10(m)
    assert len(fig.axes) == 3
    assert all(ax.get_aspect() == 1.0 for ax in fig.axes[:2])
    (end_b,) = plotting.find_artists(fig.axes[1], "icp_end")
    assert (end_b.get_xdata()[0], end_b.get_ydata()[0]) == pytest.approx((r, 0.0), abs=1e-12)
    (cmp_a,) = plotting.find_artists(fig.axes[0], "cmp")
    assert cmp_a.get_xdata()[0] == pytest.approx(r + u)
    assert {"base of support", "CoP", "CMP", "ICP path"} <= set(legend_texts(fig.axes[0]))


# ----------------------------------------------------------------------------- regions
def _check_region_axes(ax, m, R):
    assert ax.get_aspect() == 1.0
    (icp,) = plotting.find_artists(ax, "icp")
    assert (icp.get_xdata()[0], icp.get_ydata()[0]) == pytest.approx((0.3, 0.1), abs=1e-12)
    (circle,) = plotting.find_artists(ax, "step_circle")
    assert tuple(circle.center) == (0.0, 0.0) and circle.radius == 1.0
    assert plotting.find_artists(ax, "icp_line")
    texts = legend_texts(ax)
    for n, lab in zip(R.n_values, ("1-step", "2-step", "3-step", "4-step", "\u221e-step"), strict=True):
        assert any(t.startswith(lab) and f"({R.margin(n):.3g} $z_0^2$)" in t for t in texts), (lab, texts)
    assert "x' (units of $z_0$)" == ax.get_xlabel()


def test_figure_6_point_foot():
    m0 = paper_figures_model()
    fig = F.figure_6(m0)
    ax = fig.axes[0]
    m = m0.point_foot()
    R = m.capture_regions(presets.figure_state())
    _check_region_axes(ax, m, R)
    (ra,) = plotting.find_artists(ax, "region_a")
    assert (ra.get_xdata()[0], ra.get_ydata()[0]) == pytest.approx((0.3 * math.e, 0.1 * math.e), abs=1e-9)  # eq. (13)
    (seg,) = plotting.find_artists(ax, "region_1")  # the 1-step region is a segment of the ray
    xy = np.column_stack([seg.get_xdata(), seg.get_ydata()])
    assert np.abs(xy[:, 0] * 0.1 - xy[:, 1] * 0.3).max() < 1e-9
    assert np.linalg.norm(xy, axis=1).max() == pytest.approx(1.0, abs=1e-9)


def test_figure_8_region_a_and_cops():
    m0 = paper_figures_model()
    fig = F.figure_8(m0)
    ax = fig.axes[0]
    m = m0.without_reaction_mass()
    s = presets.figure_state()
    R = m.capture_regions(s)
    _check_region_axes(ax, m, R)
    foot = m.foot.placed((0.0, 0.0), presets.FIGURE_FOOT_YAW)
    k = math.e - 1
    icp = np.array([0.3, 0.1])
    (a,) = plotting.find_artists(ax, "region_a")
    expected = Polygon((1 + k) * icp - k * foot)  # scaled point reflection of the foot (Sec. 6.6.1)
    assert Polygon(a.get_path().vertices[:-1]).symmetric_difference(expected).area < 1e-10
    fpoly = Polygon(foot)
    for i in (1, 2, 3):
        (c,) = plotting.find_artists(ax, f"cop_{i}")
        (q,) = plotting.find_artists(ax, f"icp_at_step_{i}")
        cp = np.array([c.get_xdata()[0], c.get_ydata()[0]])
        qp = np.array([q.get_xdata()[0], q.get_ydata()[0]])
        assert qp == pytest.approx(math.e * icp - k * cp, abs=1e-12)  # eq. (22)
        assert fpoly.buffer(1e-9).contains(Point(*cp))  # the CoPs lie in the foot
    (c2,) = plotting.find_artists(ax, "cop_2")
    closest = fpoly.exterior.interpolate(fpoly.exterior.project(Point(*icp)))
    assert (c2.get_xdata()[0], c2.get_ydata()[0]) == pytest.approx((closest.x, closest.y), abs=1e-9)
    # CoPs 1 and 3 are in line of sight: the line through CoP and ICP does not cut the foot
    for i in (1, 3):
        (c,) = plotting.find_artists(ax, f"cop_{i}")
        cp = np.array([c.get_xdata()[0], c.get_ydata()[0]])
        d = (icp - cp) / np.linalg.norm(icp - cp)
        side = (foot - cp) @ np.array([-d[1], d[0]])
        assert side.min() > -1e-12 or side.max() < 1e-12
    assert "lines of sight" in legend_texts(ax)


def test_figure_11_reaction_mass():
    m = paper_figures_model()
    fig = F.figure_11(m)
    ax = fig.axes[0]
    R = m.capture_regions(presets.figure_state())
    _check_region_axes(ax, m, R)
    texts = legend_texts(ax)
    assert "region B (A offset by $\\delta$)" in texts and "region C (reachable ICPs)" in texts
    delta = 0.5 * (1 - math.exp(-0.5)) ** 2 * math.e  # delta = |dr_CMP*|_max e^{dt_s'} (Sec. 7.6.1)
    note = [t.get_text() for t in ax.texts if "delta" in t.get_text()]
    assert note and f"{delta:.4f}" in note[0]
    (b,) = plotting.find_artists(ax, "region_b")
    (a,) = plotting.find_artists(ax, "region_a")
    pb = Polygon(b.get_path().vertices[:-1])
    pa = Polygon(a.get_path().vertices[:-1])
    # region B = region A offset by delta: its area is A + perimeter * delta + pi delta^2 (Steiner)
    assert pb.area == pytest.approx(pa.area + pa.length * delta + math.pi * delta**2, rel=1e-3)


def test_figure_12_superimposes_nested_infinity_regions_with_margins():
    fig = F.figure_12()
    ax = fig.axes[0]
    assert ax.get_aspect() == 1.0
    rm = presets.anthropomorphic()
    s = F.figure_12_state(rm)
    # the figure state in SI units: positions times z0, velocities times omega0 z0
    assert np.asarray(s.com) == pytest.approx((-0.4 * 0.95, 0.4 * 0.95))
    assert np.asarray(s.com_velocity) == pytest.approx(np.array([0.7, -0.3]) * math.sqrt(9.81 * 0.95))
    texts = legend_texts(ax)
    polys = {}
    for m in (rm.point_foot(), rm.without_reaction_mass(), rm):
        margin = m.capture_regions(s, n_max=1).margin(math.inf)
        d_inf = {"point_foot": "0.431", "finite_foot": "0.631", "reaction_mass": "0.664"}[m.name]  # Sec. 8
        assert any(f"margin {margin:.4f} m\u00b2" in t and d_inf in t for t in texts), (m.name, texts)
        (patch,) = plotting.find_artists(ax, f"inf_{m.name}")
        polys[m.name] = Polygon(patch.get_path().vertices[:-1])
        assert polys[m.name].area == pytest.approx(margin, rel=1e-3)
    # more balance mechanisms, larger regions (Sec. 8): nested, up to the display polygons' chord tolerance
    tol = 2e-4 * rm.l_max
    assert polys["finite_foot"].buffer(tol).contains(polys["point_foot"])
    assert polys["reaction_mass"].buffer(tol).contains(polys["finite_foot"])
    assert fig._capturability_margins["reaction_mass"] > fig._capturability_margins["finite_foot"] > \
        fig._capturability_margins["point_foot"] > 0


# ----------------------------------------------------------------------------- Sec. 8 table
def test_dinf_table_matches_section_8():
    rows = {r["model"]: r for r in F.dinf_table()}
    e = math.exp(-math.sqrt(9.81 / 0.95) * 0.3)
    step = 0.7 * e / (1 - e)  # eq. (47), first term
    assert rows["point_foot"]["d_inf"] == pytest.approx(step, rel=1e-12)
    assert rows["finite_foot"]["d_inf"] == pytest.approx(step + 0.2, rel=1e-12)
    for name, paper in (("point_foot", 0.431), ("finite_foot", 0.631), ("reaction_mass", 0.664)):
        assert abs(rows[name]["d_inf"] - paper) <= 5e-4  # the paper prints three decimals
        r = rows[name]
        assert r["stepping_term"] + r["foot_term"] + r["reaction_mass_term"] == pytest.approx(r["d_inf"], rel=1e-12)


# ----------------------------------------------------------------------------- writing
def test_write_figures_png_svg_and_table(tmp_path):
    man = F.write_figures(tmp_path, which=["4", "5"], dpi=50)
    assert set(man["figures"]) == {"4", "5", "table_dinf"}
    for n, (w, h) in (("4", (6.4, 5.2)), ("5", (7.0, 4.6))):
        png = tmp_path / f"figure_{n}.png"
        with Image.open(png) as im:
            assert im.size == (round(w * 50), round(h * 50))
            a = np.asarray(im.convert("L"), dtype=float)
        assert a.std() > 10 and (a < 128).mean() > 0.005  # not blank: dark ink on white
        svg = (tmp_path / f"figure_{n}.svg").read_text()
        assert f"Figure {n}" in svg
    assert "ICP trajectory (eq. 13)" in (tmp_path / "figure_4.svg").read_text()
    md = (tmp_path / "table_dinf.md").read_text()
    assert re.search(r"\| point_foot \| .* \| 0\.431 \|", md)
    assert (tmp_path / "table_dinf.csv").read_text().splitlines()[0].startswith("model,stepping_term")


def test_write_figures_skips_gui_foot_figures_without_shared_data(tmp_path, monkeypatch):
    monkeypatch.setattr(presets, "find_shared_data", lambda: None)
    man = F.write_figures(tmp_path, which=["4", "8", "10"], dpi=40, table=False)
    assert set(man["figures"]) == {"4"}
    assert set(man["skipped"]) == {"8", "10"} and "koolen2010_gui_foot_outline.csv" in man["skipped"]["8"]


def test_write_figures_rejects_unknown_numbers(tmp_path):
    with pytest.raises(cap.errors.InvalidParameterError, match="which must list figure numbers"):
        F.write_figures(tmp_path, which=["7"])

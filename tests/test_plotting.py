"""What the plots show: limits bars, capture-region top views (artists and rendered pixels).

Expected values are computed here by hand from the paper's formulas (eq. 8, 13, 16, 17)
or from the region result's exact margins, never read back from the drawing code.
"""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from shapely.geometry import LineString, Point, Polygon  # noqa: E402

import capturability as cap  # noqa: E402
from capturability import plotting  # noqa: E402

E = math.exp(-1.0)


def rect_model(reaction_mass: bool = False) -> cap.GaitModel:
    foot = cap.Foot.rectangle(front=0.2, back=0.06, width=0.1)
    if reaction_mass:
        return cap.LIPMReactionMass(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0, foot=foot, mass=1.0, inertia=1.0,
                                    theta_max=0.125, tau_hip_max=0.5)
    return cap.LIPMFiniteFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0, foot=foot)


FIG_STATE = cap.State(com=(-0.4, 0.4), com_velocity=(0.7, -0.3), ankle=(0.0, 0.0), foot_yaw=0.1)


def legend_texts(ax) -> list[str]:
    leg = ax.get_legend()
    assert leg is not None, "the plot has no legend"
    return [t.get_text() for t in leg.get_texts()]


def shoelace(xy: np.ndarray) -> float:
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * abs(float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)))


def render(fig) -> np.ndarray:
    fig.canvas.draw()
    return np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(float) / 255.0


def pixel_at(fig, ax, xy) -> np.ndarray:
    img = render(fig)
    px, py = ax.transData.transform(xy)
    row = int(round(img.shape[0] - py))
    col = int(round(px))
    return img[row - 1:row + 2, col - 1:col + 2].reshape(-1, 3).mean(axis=0)


# ----------------------------------------------------------------------------- limits
def test_capture_limits_bars_follow_recursion_16():
    m = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
    ax = m.capture_limits(4).plot()
    heights = [b.get_height() for b in plotting.find_artists(ax, "d_n")]
    # eq. (16) by hand: d_0 = 0, d_N = (d_{N-1} + l_max) e^{-dt}
    d, expected = 0.0, [0.0]
    for _ in range(4):
        d = (d + 1.0) * E
        expected.append(d)
    assert heights == pytest.approx(expected, abs=1e-12)
    (line,) = plotting.find_artists(ax, "d_inf")
    assert line.get_ydata()[0] == pytest.approx(E / (1 - E), abs=1e-12)  # eq. (17b)
    texts = legend_texts(ax)
    assert any("d_\\infty" in t and "0.582" in t for t in texts)
    assert ax.get_xlabel() == "number of steps N"


# ----------------------------------------------------------------------------- regions
def test_region_plot_artists_match_the_state_and_the_exact_margins():
    m = rect_model()
    R = m.capture_regions(FIG_STATE, n_max=4)
    ax = R.plot()
    assert ax.get_aspect() == 1.0  # equal axes
    # ICP marker at eq. (8) by hand (omega0 = 1)
    (icp,) = plotting.find_artists(ax, "icp")
    assert (icp.get_xdata()[0], icp.get_ydata()[0]) == pytest.approx((0.3, 0.1), abs=1e-12)
    (com,) = plotting.find_artists(ax, "com")
    assert (com.get_xdata()[0], com.get_ydata()[0]) == pytest.approx((-0.4, 0.4), abs=1e-12)
    (arrow,) = plotting.find_artists(ax, "com_velocity")
    tail, tip = arrow._posA_posB  # data coordinates: from the CoM to the ICP (Figure 4)
    assert tail == pytest.approx((-0.4, 0.4), abs=1e-12)
    assert tip == pytest.approx((0.3, 0.1), abs=1e-12)
    (circle,) = plotting.find_artists(ax, "step_circle")
    assert tuple(circle.center) == (0.0, 0.0) and circle.radius == 1.0
    (icp_line,) = plotting.find_artists(ax, "icp_line")
    x, y = icp_line.get_xdata(), icp_line.get_ydata()
    assert (x[0], y[0]) == (0.0, 0.0)
    assert x[1] * 0.1 - y[1] * 0.3 == pytest.approx(0.0, abs=1e-12)  # through the ICP (Theorem 1)
    (foot,) = plotting.find_artists(ax, "foot")
    rot = np.array([[math.cos(0.1), -math.sin(0.1)], [math.sin(0.1), math.cos(0.1)]])
    corners = np.array([(-0.06, -0.05), (0.2, -0.05), (0.2, 0.05), (-0.06, 0.05)]) @ rot.T
    drawn = foot.get_xy()[:4]
    assert Polygon(drawn).symmetric_difference(Polygon(corners)).area == pytest.approx(0.0, abs=1e-12)
    # the drawn polygons have the exact margins within the chord tolerance
    for n in R.n_values:
        (patch,) = plotting.find_artists(ax, plotting._gid(n))
        area = shoelace(patch.get_path().vertices[:-1])
        assert area == pytest.approx(R.margin(n), rel=1e-3)
    # smaller N drawn on top, so that every nested band stays visible
    z = [plotting.find_artists(ax, plotting._gid(n))[0].get_zorder() for n in R.n_values]
    assert z == sorted(z, reverse=True)
    texts = legend_texts(ax)
    for n, lab in zip(R.n_values, ("1-step", "2-step", "3-step", "4-step", "\u221e-step"), strict=True):
        assert any(t.startswith(lab) and f"{R.margin(n):.3g}" in t for t in texts), (lab, texts)
    for lab in ("ICP", "CoM", "foot", "ankle", "max. step length", "ICP line", "region A (ICPs at $\\Delta t_s$)"):
        assert lab in texts


def test_region_a_outline_is_the_scaled_point_reflection_of_the_foot():
    m = rect_model()
    R = m.capture_regions(FIG_STATE, n_max=1)
    ax = R.plot()
    (a,) = plotting.find_artists(ax, "region_a")
    drawn = Polygon(a.get_path().vertices[:-1])
    k = math.e - 1.0  # e^{dt_s'} - 1, just after a step (Sec. 6.6.1)
    foot = cap.Foot.rectangle(0.2, 0.06, 0.1).placed((0.0, 0.0), 0.1)
    expected = Polygon((1 + k) * np.array([0.3, 0.1]) - k * foot)
    assert drawn.symmetric_difference(expected).area == pytest.approx(0.0, abs=1e-10)


def test_point_foot_one_step_region_is_the_ray_segment_inside_the_step_circle():
    m = cap.LIPMPointFoot(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0)
    R = m.capture_regions(FIG_STATE, n_max=2)
    ax = R.plot()
    (seg,) = plotting.find_artists(ax, "region_1")
    xy = np.column_stack([seg.get_xdata(), seg.get_ydata()])
    start = np.array([0.3, 0.1]) * math.e  # eq. (13) at dt_s' = 1 from the ankle at the origin
    end = start / np.linalg.norm(start)  # where the ray leaves the unit step circle
    ends = sorted(map(tuple, xy[[0, -1]]), key=lambda p: np.hypot(*p))
    assert ends[0] == pytest.approx(tuple(start), abs=1e-9)
    assert ends[1] == pytest.approx(tuple(end), abs=1e-9)
    (ra,) = plotting.find_artists(ax, "region_a")  # region A is the single point r_ic(dt_s)
    assert (ra.get_xdata()[0], ra.get_ydata()[0]) == pytest.approx(tuple(start), abs=1e-9)


def test_rendered_pixels_show_the_regions_and_the_icp():
    m = rect_model()
    R = m.capture_regions(FIG_STATE, n_max=4)
    fig, ax = plt.subplots(figsize=(5, 5), dpi=100)
    R.plot(ax=ax, legend=False, labels=False, construction=False)
    img = render(fig)
    assert img.shape == (500, 500, 3)
    assert img.std() > 0.1  # not blank
    # a point of the 2-step band far from every line: its pixel has the 2-step colour
    band = R[2].difference(R[1].buffer(0.04)).difference(LineString([(0, 0), (3, 1)]).buffer(0.05))
    band = band.difference(Point(0, 0).buffer(1.0).exterior.buffer(0.04)).buffer(-0.02)
    p = band.representative_point()
    assert R[2].contains(p) and not R[1].contains(p)
    assert pixel_at(fig, ax, (p.x, p.y)) == pytest.approx(to_rgb(plotting.REGION_COLOURS[2]), abs=0.02)
    # outside the infinity-step region but inside the circle: white background
    q = Point(-0.6, -0.5)
    assert not R[math.inf].contains(q)
    assert pixel_at(fig, ax, (q.x, q.y)) == pytest.approx((1.0, 1.0, 1.0), abs=0.02)
    # the ICP marker is drawn in the ICP colour at eq. (8)
    assert pixel_at(fig, ax, (0.3, 0.1)) == pytest.approx(to_rgb(plotting.ICP_COLOUR), abs=0.06)


def test_reaction_mass_plot_shows_regions_b_and_c():
    m = rect_model(reaction_mass=True)
    R = m.capture_regions(FIG_STATE, n_max=2)
    ax = R.plot()
    texts = legend_texts(ax)
    assert "region B (A offset by $\\delta$)" in texts and "region C (reachable ICPs)" in texts
    (b,) = plotting.find_artists(ax, "region_b")
    assert shoelace(b.get_path().vertices[:-1]) == pytest.approx(R.region_b.area, rel=1e-9)
    (c,) = plotting.find_artists(ax, "region_c")
    assert shoelace(c.get_path().vertices[:-1]) == pytest.approx(R.region_c.area, rel=1e-9)


def test_finite_foot_region_c_is_the_wedge_of_lines_of_sight():
    m = rect_model()
    R = m.capture_regions(FIG_STATE, n_max=1)
    ax = R.plot()
    (c,) = plotting.find_artists(ax, "region_c")  # a filled wedge (Sec. 6.6.2), not a line
    wedge = Polygon(c.get_path().vertices[:-1])
    assert wedge.area == pytest.approx(R.region_c.area, rel=1e-9) and wedge.area > 0.05
    # it holds region A (inside the step circle) and lies inside the 1-step region (offset d_0 = r_max >= 0)
    a = R.region_a.intersection(Point(0, 0).buffer(0.999, quad_segs=128))
    assert wedge.buffer(1e-9).contains(a)
    assert R[1].buffer(2e-4).contains(wedge)  # up to the chord tolerance on the shared circle


def test_captured_state_draws_the_whole_step_disk_without_construction():
    m = rect_model()
    s = cap.State(com=(0.05, 0.0), com_velocity=(0.0, 0.0))  # ICP inside the foot: 0-step capturable
    R = m.capture_regions(s, n_max=1)
    ax = R.plot()
    (patch,) = plotting.find_artists(ax, "region_1")
    assert shoelace(patch.get_path().vertices[:-1]) == pytest.approx(math.pi, rel=1e-3)
    assert plotting.find_artists(ax, "region_a") == [] and plotting.find_artists(ax, "region_c") == []


def test_svg_keeps_the_labels_as_text(tmp_path):
    m = rect_model()
    R = m.capture_regions(FIG_STATE, n_max=2)
    fig, ax = plt.subplots()
    R.plot(ax=ax)
    path = tmp_path / "r.svg"
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        fig.savefig(path)
    svg = path.read_text()
    for lab in ("1-step", "2-step", "\u221e-step", "ICP", "max. step length", "x (m)"):
        assert lab in svg


def test_draw_geometry_respects_holes():
    fig, ax = plt.subplots(figsize=(3, 3), dpi=100)
    ring = Polygon([(-1, -1), (1, -1), (1, 1), (-1, 1)], holes=[[(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]])
    plotting.draw_geometry(ax, ring, facecolor="#0000ff", edgecolor="none")
    ax.set_xlim(-1.2, 1.2)
    ax.set_ylim(-1.2, 1.2)
    assert pixel_at(fig, ax, (0.0, 0.0)) == pytest.approx((1, 1, 1), abs=0.02)  # the hole is empty
    assert pixel_at(fig, ax, (0.75, 0.0)) == pytest.approx((0, 0, 1), abs=0.02)


def test_region_colours_beyond_four_interpolate():
    c5 = np.array(to_rgb(plotting.region_colour(5)))
    c4, ci = np.array(to_rgb(plotting.REGION_COLOURS[4])), np.array(to_rgb(plotting.REGION_COLOURS[math.inf]))
    t = 1 - 4 / 5
    assert c5 == pytest.approx(c4 + (ci - c4) * t, abs=1 / 255)
    assert plotting.region_label(math.inf) == "\u221e-step" and plotting.region_label(3.0) == "3-step"

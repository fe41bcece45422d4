"""End-to-end tests of the capture-region explorer in headless Chromium (Playwright, sync API).

One server (``capturability gui --no-browser --port 0`` in a subprocess, loopback only)
serves all tests; every test gets a fresh browser context. Expected values are computed
here independently with the library (capture limits, capture regions, ICP eq. 8) for the
state that the page is asked to show, and compared with what the page displays.

Screenshot baseline: ``tests/baselines/gui_initial.png``. To regenerate it after an
intended change of the view, run::

    CAPTURABILITY_REGEN_BASELINES=1 .venv/bin/python -m pytest -q tests/test_gui.py -k baseline

and look at the new PNG before committing it.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import urlencode

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gui_helpers as gh  # noqa: E402

gh.require_browser()

from playwright.sync_api import expect  # noqa: E402
from shapely.geometry import Polygon  # noqa: E402

import capturability as cap  # noqa: E402
from capturability.gui.engine import Parameters, initial_state  # noqa: E402

pytestmark = pytest.mark.gui
# Playwright's expect waits 5 s by default; on a loaded machine a redraw with a capture plan can take longer
expect.set_options(timeout=20_000)

BASELINE = Path(__file__).resolve().parent / "baselines" / "gui_initial.png"
ANTHRO = {"preset": "anthropomorphic"}
TIMEOUT = 20_000


@pytest.fixture()
def open_page(server: str, browser: Any) -> Iterator[Any]:
    contexts: list[Any] = []

    def _open(query: dict[str, str] | None = None, external: list[str] | None = None) -> Any:
        ctx = browser.new_context(viewport={"width": 1600, "height": 1150}, accept_downloads=True)
        contexts.append(ctx)

        def route(r: Any) -> None:
            if gh.is_loopback(r.request.url):
                r.continue_()
            else:
                if external is not None:
                    external.append(r.request.url)
                r.abort()

        ctx.route("**/*", route)
        page = ctx.new_page()
        page.set_default_timeout(TIMEOUT)
        page.goto(server + ("?" + urlencode(query) if query else ""), timeout=120_000)  # a fresh server loads its kernels
        gh.wait_ready(page)
        return page

    yield _open
    for c in contexts:
        c.close()


def anthro_model(kind: str) -> cap.GaitModel:
    return Parameters.from_preset("anthropomorphic").build(kind)


def anthro_state() -> cap.State:
    return initial_state(Parameters.from_preset("anthropomorphic"))


def margin_shown(page: Any, key: str) -> float:
    return float(page.locator(f"#margin-{key}").get_attribute("data-value"))


def point(page: Any, name: str) -> np.ndarray:
    d = gh.source(page, name)
    return np.array([d["x"][0], d["y"][0]], dtype=float)


def click_data(page: Any, x: float, y: float, modifiers: list[str] | None = None) -> None:
    px, py = gh.data_to_page(page, x, y)
    for k in modifiers or []:
        page.keyboard.down(k)
    page.mouse.click(px, py)
    for k in reversed(modifiers or []):
        page.keyboard.up(k)


def m_per_px(page: Any) -> float:
    return float(page.evaluate(gh.JS_FRAME)["m_per_px"])


# ----------------------------------------------------------------------------- loading

def test_page_loads_offline_and_shows_the_regions(open_page: Any) -> None:
    external: list[str] = []
    page = open_page(ANTHRO, external)
    page.wait_for_load_state("networkidle")
    assert external == [], f"the page asked for non-loopback resources: {external}"
    model, state = anthro_model("reaction_mass"), anthro_state()
    R = model.capture_regions(state, n_max=4)
    expect(page.locator("#region-count")).to_have_text(str(sum(not R[n].is_empty for n in (1, 2, 3, 4, math.inf))))
    for n, key in ((1, "1"), (2, "2"), (3, "3"), (4, "4"), (math.inf, "inf")):
        assert margin_shown(page, key) == pytest.approx(R.margin(n), rel=1e-6)
    d = model.capture_limits(4)
    for i, di in enumerate(d.d_n):
        assert float(page.locator(f"#d-{i}").inner_text()) == pytest.approx(di, abs=5e-5)
    assert float(page.locator("#d-inf").inner_text()) == pytest.approx(0.664, abs=5e-4)  # Sec. 8
    # markers: CoM and ICP (eq. 8) where the state says
    np.testing.assert_allclose(point(page, "com"), state.com, atol=1e-9)
    np.testing.assert_allclose(point(page, "icp"), model.icp(state), atol=1e-9)
    steps = model.steps_to_capture(state)
    expect(page.locator("#steps-needed")).to_have_text(str(steps))


def test_screenshot_matches_baseline(open_page: Any) -> None:
    """The plot as a person sees it, against a stored PNG (tolerance: see below)."""
    from PIL import Image, ImageChops

    page = open_page(ANTHRO)
    page.wait_for_load_state("networkidle")
    page.evaluate("() => document.fonts.ready")
    fr = page.evaluate(gh.JS_FRAME)["canvas"]
    png = page.screenshot(clip=fr)
    img = Image.open(io.BytesIO(png)).convert("RGB")
    if os.environ.get("CAPTURABILITY_REGEN_BASELINES"):
        BASELINE.parent.mkdir(parents=True, exist_ok=True)
        img.save(BASELINE)
        pytest.skip(f"baseline regenerated: {BASELINE}")
    if not BASELINE.exists():
        pytest.fail(f"baseline {BASELINE} missing; regenerate with CAPTURABILITY_REGEN_BASELINES=1")
    ref = Image.open(BASELINE).convert("RGB")
    assert abs(img.size[0] - ref.size[0]) <= 2 and abs(img.size[1] - ref.size[1]) <= 2, (img.size, ref.size)
    img = img.resize(ref.size)
    diff = np.asarray(ImageChops.difference(img, ref).convert("L"), dtype=float)
    # tolerance: anti-aliasing and font hinting move a few pixels (same machine: 0 %); a wrong view moves many more
    # (measured: the finite-foot model instead of the reaction-mass one differs in 1.8 % of the pixels, mean 2.9)
    frac = float(np.mean(diff > 48))
    assert frac < 0.004, f"{100 * frac:.2f} % of the pixels differ from the baseline by more than 48/255"
    assert float(diff.mean()) < 1.0


# ----------------------------------------------------------------------------- model selection

@pytest.mark.parametrize("foot, rm, kind", [(False, False, "point_foot"), (True, False, "finite_foot"),
                                            (False, True, "reaction_mass_point_foot"), (True, True, "reaction_mass")])
def test_select_each_model(open_page: Any, foot: bool, rm: bool, kind: str) -> None:
    page = open_page({**ANTHRO, "model": "point_foot" if kind == "reaction_mass" else "reaction_mass"})
    for cls, want in (("foot", foot), ("rm", rm)):
        box = page.locator(f".cap-{cls} input")
        if box.is_checked() != want:
            box.click()
    expect(page.locator("#model-name")).to_have_attribute("data-kind", kind)
    model, state = anthro_model(kind), anthro_state()
    try:
        expect(page.locator("#d-inf")).to_have_text(f"{model.capture_limit(math.inf):.4f}")
    except AssertionError:
        page.screenshot(path="/tmp/gdev/fail.png")
        raise
    R = model.capture_regions(state, n_max=4)
    for n, key in ((1, "1"), (math.inf, "inf")):
        expect(page.locator(f"#margin-{key}")).to_have_text(f"{R.margin(n):.4f}")
    count = sum(not R[n].is_empty for n in (1, 2, 3, 4, math.inf))
    expect(page.locator("#region-count")).to_have_text(str(count))
    for n, key in ((1, "1"), (2, "2"), (math.inf, "inf")):
        g = R[n]
        polys = gh.source(page, f"region_{key}")["xs"]
        lines = gh.source(page, f"region_line_{key}")["xs"]
        if g.is_empty:
            assert polys == [] and lines == []
        elif g.geom_type in ("LineString", "MultiLineString"):  # point foot, 1 step: a segment of the ICP line
            assert polys == [] and len(lines) >= 1
        else:
            assert len(polys) == 1 and len(polys[0]) == (len(g.geoms) if hasattr(g, "geoms") else 1)
    if not rm:
        expect(page.locator("#lunge-status")).to_have_text("—")
        expect(page.locator(".cap-lunge button")).to_be_disabled()


# ----------------------------------------------------------------------------- stepping, CoP, lunge

def test_click_to_step_and_refused_click(open_page: Any) -> None:
    page = open_page({**ANTHRO, "model": "finite_foot"})
    model = anthro_model("finite_foot")
    click_data(page, 1.2 * model.l_max, 0.0)
    expect(page.get_by_text("Step refused")).to_be_visible()
    target = (0.25, 0.15)
    click_data(page, *target)
    expect(page.get_by_text("Next step at")).to_be_visible()
    pend = point(page, "pending")
    tol = 1.5 * m_per_px(page)
    np.testing.assert_allclose(pend, target, atol=tol)
    page.locator(".cap-start button").click()
    expect(page.locator("#clock")).to_have_attribute("data-stance", "2")
    page.locator(".cap-start button").click()
    ankle = np.array(gh.source(page, "step_circle")["x"] + gh.source(page, "step_circle")["y"])
    np.testing.assert_allclose(ankle, pend, atol=1e-9)
    t_shown = float(page.locator("#clock").get_attribute("data-time"))
    assert t_shown >= model.dt_step  # never before the minimum step time
    assert len(gh.source(page, "footprints")["xs"]) == 1  # the earlier footprint is drawn
    # the address bar holds the view (updated by its own message after the pause: waited for)
    expect(page).to_have_url(re.compile(r"(?=.*state=)(?=.*model=finite_foot)"))
    page.locator(".cap-reset button").click()
    expect(page.locator("#clock")).to_have_attribute("data-stance", "1")
    np.testing.assert_allclose(gh.source(page, "step_circle")["x"] + gh.source(page, "step_circle")["y"], (0.0, 0.0))


def test_modifier_click_sets_cop(open_page: Any) -> None:
    page = open_page({**ANTHRO, "model": "finite_foot"})
    before = margin_shown(page, "1")
    click_data(page, 0.1, 0.0, modifiers=["Shift"])
    expect(page.get_by_text("CoP set to")).to_be_visible()
    cop = point(page, "cop")
    np.testing.assert_allclose(cop, (0.1, 0.0), atol=1.5 * m_per_px(page))
    np.testing.assert_allclose(point(page, "cmp"), cop, atol=1e-12)  # no lunge: CMP = CoP
    model = anthro_model("finite_foot")
    expected = model.capture_regions(anthro_state().replace(cop=cop), n_max=4).margin(1)
    assert margin_shown(page, "1") == pytest.approx(expected, rel=1e-6)
    assert before == pytest.approx(expected, rel=1e-6)  # Theorem 2: the current CoP does not change the regions
    click_data(page, 0.6, 0.6, modifiers=["Shift"])
    expect(page.get_by_text("CoP refused")).to_be_visible()
    # right click does the same
    px, py = gh.data_to_page(page, -0.02, 0.01)
    page.mouse.click(px, py, button="right")
    expect(page.get_by_text("CoP set to (-0.02")).to_be_visible()
    np.testing.assert_allclose(point(page, "cop"), (-0.02, 0.01), atol=1.5 * m_per_px(page))


def test_lunge_once(open_page: Any) -> None:
    page = open_page({**ANTHRO, "model": "reaction_mass"})
    page.locator(".cap-opt-lunge input").click()  # use the slider: 0 rad
    lunge = page.locator(".cap-lunge button")
    lunge.click()
    expect(page.locator("#lunge-status")).to_have_text("in_progress")
    expect(lunge).to_be_disabled()
    model = anthro_model("reaction_mass")
    off = point(page, "cmp") - point(page, "cop")
    np.testing.assert_allclose(off, (model.tau_hip_max / (model.mass * model.g), 0.0), atol=1e-12)  # eq. (30b)
    st = anthro_state().replace(lunge=cap.Lunge.in_progress(0.0, 0.0))
    R = model.capture_regions(st, n_max=4)
    assert margin_shown(page, "inf") == pytest.approx(R.margin(math.inf), rel=1e-6)
    page.locator(".cap-start button").click()
    expect(page.locator("#lunge-status")).to_have_text("used", timeout=TIMEOUT)
    expect(lunge).to_be_disabled()


@pytest.mark.parametrize("kind", ["point_foot", "reaction_mass"])
def test_automatic_capture(open_page: Any, kind: str) -> None:
    page = open_page({**ANTHRO, "model": kind})
    model, state = anthro_model(kind), anthro_state()
    expected = model.steps_to_capture(state)
    page.locator(".cap-auto input").click()
    page.locator(".cap-start button").click()
    expect(page.locator("#steps-needed")).to_have_text("0", timeout=TIMEOUT)
    expect(page.locator("#clock")).to_have_attribute("data-stance", str(1 + expected))
    # at rest over the CoP once a lunge (reaction mass) has ended: wait for it (the panels refresh 4 times a second,
    # the plot every frame, so "0 steps" can show while the lunge still moves the ICP)
    page.wait_for_function("""() => { const g = (n) => { const s = Bokeh.documents[0].get_model_by_name(n);
        const d = s.data instanceof Map ? s.data : new Map(Object.entries(s.data)); return [d.get('x')[0], d.get('y')[0]]; };
        const a = g('icp'), b = g('cop'); return Math.hypot(a[0] - b[0], a[1] - b[1]) < 1e-6; }""", timeout=TIMEOUT)
    icp, cop = point(page, "icp"), point(page, "cop")
    assert np.linalg.norm(icp - cop) < 1e-6
    page.locator(".cap-start button").click()


# ----------------------------------------------------------------------------- parameters, push

def test_change_parameter_and_lunge_constraint(open_page: Any) -> None:
    page = open_page({**ANTHRO, "model": "reaction_mass"})
    field = page.locator(".cap-param-l_max input")
    field.fill("0.8")
    field.press("Enter")
    page.locator(".cap-apply button").click()
    m = Parameters.from_dict({"l_max": 0.8}, base=Parameters.from_preset("anthropomorphic")).build("reaction_mass")
    expect(page.locator("#d-inf")).to_have_text(f"{m.capture_limit(math.inf):.4f}")
    page.locator(".cap-long input").click()
    page.locator(".cap-apply button").click()
    expect(page.get_by_text("Lunge constraint violated")).to_be_visible()
    expect(page.get_by_text("tau_hip_max >=").first).to_be_visible()
    expect(page.locator("#d-inf")).to_have_text(f"{m.capture_limit(math.inf):.4f}")  # old model kept


def test_push(open_page: Any) -> None:
    page = open_page({**ANTHRO, "model": "finite_foot"})
    model = anthro_model("finite_foot")
    icp0 = point(page, "icp")
    page.locator(".cap-push-mag input").fill("14")
    page.locator(".cap-push-mag input").press("Enter")
    page.evaluate("() => 0")
    page.locator(".cap-push button").click()
    expect(page.get_by_text("Push of 14")).to_be_visible()
    # direction 0 rad, 14 N s on 70 kg: Δv = 0.2 m/s, ICP moves by Δv/ω0 (eq. 8)
    np.testing.assert_allclose(point(page, "icp") - icp0, (0.2 / model.omega0, 0.0), atol=1e-9)


# ----------------------------------------------------------------------------- drag, stones

def test_drag_com(open_page: Any) -> None:
    page = open_page({**ANTHRO, "model": "finite_foot"})
    com0, icp0 = point(page, "com"), point(page, "icp")
    x0, y0 = gh.data_to_page(page, *com0)
    page.mouse.move(x0, y0)
    page.mouse.down()
    for k in range(1, 6):
        page.mouse.move(x0 + 8 * k, y0)
    page.mouse.up()
    expect(page.get_by_text("CoM set to")).to_be_visible()
    moved = point(page, "com") - com0
    assert moved[0] == pytest.approx(40 * m_per_px(page), rel=0.1) and abs(moved[1]) < 3 * m_per_px(page)
    # the velocity arrow moved along: velocity unchanged, ICP shifted with the CoM
    np.testing.assert_allclose(point(page, "icp") - icp0, moved, atol=1e-9)
    # drag the arrow's tip (CoM + velocity/omega0, i.e. the ICP) 30 px down: the velocity changes, the CoM stays
    com1, tip1 = point(page, "com"), point(page, "icp")
    x1, y1 = gh.data_to_page(page, *tip1)
    page.wait_for_timeout(350)  # not a double tap
    page.mouse.move(x1, y1)
    page.mouse.down()
    for k in range(1, 4):
        page.mouse.move(x1, y1 + 10 * k)
    page.mouse.up()
    page.wait_for_function("([x, y]) => { const s = Bokeh.documents[0].get_model_by_name('icp'); "
                           "return Math.abs(s.data.y[0] - y) > 1e-6; }", arg=[float(tip1[0]), float(tip1[1])])
    np.testing.assert_allclose(point(page, "com"), com1, atol=1e-12)
    tip2 = point(page, "icp")
    assert tip2[1] - tip1[1] == pytest.approx(-30 * m_per_px(page), rel=0.1)
    model = anthro_model("finite_foot")
    vel = (tip2 - com1) * model.omega0  # the page shows the velocity that puts the ICP at the tip (eq. 8)
    assert page.locator("#icp-pos").inner_text() == f"{tip2[0]:.4f}, {tip2[1]:.4f}"
    assert np.all(np.isfinite(vel))


def test_stepping_stones_clip_regions(open_page: Any) -> None:
    page = open_page({**ANTHRO, "model": "reaction_mass"})
    page.locator(".cap-mode button", has_text="stone").click()
    size = 0.2
    page.locator(".cap-stone-size input").fill(str(size))
    page.locator(".cap-stone-size input").press("Enter")
    click_data(page, 0.3, 0.1)
    expect(page.get_by_text("Stepping stone added")).to_be_visible()
    stones = gh.source(page, "footholds")
    assert len(stones["xs"]) == 1
    assert margin_shown(page, "inf") <= size**2 * (1 + 1e-9)
    xs, ys = np.array(stones["xs"][0]), np.array(stones["ys"][0])
    stone = np.column_stack([xs, ys])
    R = anthro_model("reaction_mass").capture_regions(anthro_state(), n_max=4, footholds=[Polygon(stone)])
    assert margin_shown(page, "inf") == pytest.approx(R.margin(math.inf), rel=1e-6)


def test_draw_polygon_stepping_stone(open_page: Any) -> None:
    page = open_page({**ANTHRO, "model": "finite_foot"})
    page.locator(".cap-mode button", has_text="polygon").click()
    page.locator(".cap-finish-stone button").click()  # nothing clicked yet: refused with a message
    expect(page.get_by_text("needs at least 3 vertices")).to_be_visible()
    verts = [(0.15, -0.25), (0.55, -0.2), (0.5, 0.3), (0.2, 0.2)]
    for x, y in verts:
        click_data(page, x, y)
        expect(page.get_by_text(f"Stone vertex {verts.index((x, y)) + 1} at")).to_be_visible()
    page.locator(".cap-finish-stone button").click()
    expect(page.get_by_text("Stepping stone added with 4 vertices")).to_be_visible()
    stones = gh.source(page, "footholds")
    assert len(stones["xs"]) == 1
    stone = np.column_stack([stones["xs"][0], stones["ys"][0]])
    # the clicked points land within 1.5 px of the requested data coordinates
    for v in verts:
        assert np.min(np.linalg.norm(stone - np.array(v), axis=1)) < 0.02
    R = anthro_model("finite_foot").capture_regions(anthro_state(), n_max=4, footholds=[Polygon(stone)])
    assert margin_shown(page, "inf") == pytest.approx(R.margin(math.inf), rel=1e-6)
    assert margin_shown(page, "inf") <= Polygon(stone).area * (1 + 1e-9)


def test_load_stepping_stones_file(open_page: Any, tmp_path: Path) -> None:
    page = open_page({**ANTHRO, "model": "finite_foot"})
    stones = [[[0.2, -0.3], [0.5, -0.3], [0.5, 0.0], [0.2, 0.0]], [[0.3, 0.2], [0.6, 0.2], [0.45, 0.5]]]
    f = tmp_path / "stones.json"
    f.write_text(json.dumps({"footholds": stones}))
    page.locator(".cap-load-stones input[type=file]").set_input_files(str(f))
    expect(page.get_by_text("2 stepping stones loaded")).to_be_visible()
    R = anthro_model("finite_foot").capture_regions(anthro_state(), n_max=4, footholds=[Polygon(p) for p in stones])
    for n, key in ((1, "1"), (math.inf, "inf")):
        assert margin_shown(page, key) == pytest.approx(R.margin(n), rel=1e-6)
    assert margin_shown(page, "inf") <= 0.09 + 0.045 + 1e-9  # at most the stones' areas (0.3 x 0.3 and a triangle)
    page.locator(".cap-clear-stones button").click()
    expect(page.locator("#margin-inf")).to_have_text(f"{anthro_model('finite_foot').capture_regions(anthro_state()).margin(math.inf):.4f}")


# ----------------------------------------------------------------------------- export / load / URL

def test_export_png_svg_json_and_load(open_page: Any, tmp_path: Path) -> None:
    from PIL import Image

    page = open_page({**ANTHRO, "model": "reaction_mass"})
    for label, check in (("png", lambda b: Image.open(io.BytesIO(b)).format == "PNG"),
                         ("svg", lambda b: b"<svg" in b[:2000]),
                         ("json", lambda b: "state" in json.loads(b))):
        with page.expect_download() as dl:
            page.locator(f".cap-{label} button").click()
        data = Path(dl.value.path()).read_bytes()
        assert check(data), label
    state = cap.State.from_dict(json.loads(data)["state"])
    np.testing.assert_allclose(state.com, point(page, "com"), atol=1e-12)
    # load a different state from a file
    new = {"state": {"com": [0.1, -0.05], "com_velocity": [0.3, 0.2], "ankle": [0.0, 0.0]}, "model": "finite_foot"}
    f = tmp_path / "state.json"
    f.write_text(json.dumps(new))
    page.locator(".cap-load input[type=file]").set_input_files(str(f))
    expect(page.get_by_text("State loaded")).to_be_visible()
    expect(page.locator("#model-name")).to_have_attribute("data-kind", "finite_foot")
    np.testing.assert_allclose(point(page, "com"), (0.1, -0.05), atol=1e-12)
    bad = tmp_path / "bad_state.json"  # another name: a browser does not re-send the same file
    bad.write_text("{not json")
    page.locator(".cap-load input[type=file]").set_input_files(str(bad))
    expect(page.get_by_text("Could not load the state")).to_be_visible()


def test_url_holds_state_and_bad_url_is_reported(open_page: Any, server: str) -> None:
    st = {"com": [0.05, 0.02], "com_velocity": [0.6, 0.1], "ankle": [0.0, 0.0], "foot_yaw": 0.1}
    page = open_page({**ANTHRO, "model": "finite_foot", "l_max": "0.9", "state": json.dumps(st)})
    expect(page.locator("#model-name")).to_have_attribute("data-kind", "finite_foot")
    np.testing.assert_allclose(point(page, "com"), st["com"], atol=1e-12)
    m = Parameters.from_dict({"l_max": 0.9}, base=Parameters.from_preset("anthropomorphic")).build("finite_foot")
    expect(page.locator("#d-inf")).to_have_text(f"{m.capture_limit(math.inf):.4f}")
    share = page.locator(".cap-share input").input_value()
    assert "model=finite_foot" in share and "l_max=0.9" in share
    # the share link reproduces the view
    page2 = open_page(dict(kv.split("=", 1) for kv in __import__("urllib.parse").parse.unquote_plus(share[1:]).split("&")))
    np.testing.assert_allclose(point(page2, "com"), st["com"], atol=1e-8)
    for bad, word in (({"state": "{oops"}, "state"), ({"z0": "-3"}, "z0"), ({"model": "wheel"}, "model")):
        p = open_page(bad)
        expect(p.get_by_text("Could not use the URL")).to_be_visible()
        expect(p.get_by_text(word).first).to_be_visible()
        expect(p.locator("#region-count")).to_have_text("5")  # defaults shown, server alive


# ----------------------------------------------------------------------------- many sessions

def test_twenty_sessions_keep_their_own_state(server: str, browser: Any) -> None:
    """20 pages (4 browser contexts x 5 pages; each page is its own Bokeh session) on one server.

    Five of them animate (automatic capture) while the other fifteen are pushed one after
    the other; every paused session must show exactly its own state, every animated one
    must keep running.
    """
    n = 20
    animated = set(range(0, n, 4))
    ctxs = [browser.new_context(viewport={"width": 1400, "height": 1000}) for _ in range(4)]
    try:
        pages = []
        for i in range(n):
            c = ctxs[i % len(ctxs)]
            if i < len(ctxs):
                c.route("**/*", lambda r: r.continue_() if gh.is_loopback(r.request.url) else r.abort())
            pg = c.new_page()
            pg.set_default_timeout(60_000)
            st = {"com": [0.01 * i, 0.0], "com_velocity": [0.2, 0.1]}
            pg.goto(server + "?" + urlencode({**ANTHRO, "model": "finite_foot", "state": json.dumps(st)}))
            pages.append(pg)
        for pg in pages:
            gh.wait_ready(pg, timeout=90_000)
        for i in sorted(animated):
            pages[i].locator(".cap-auto input").check()
            pages[i].locator(".cap-start button").click()
        latencies = []
        for i, pg in enumerate(pages):  # one push each, all of different size; bounded loop
            if i in animated:
                continue
            pg.bring_to_front()  # the page a person looks at (background tabs are throttled)
            pg.locator(".cap-push-mag input").fill(str(1 + i))
            pg.locator(".cap-push-mag input").press("Enter")
            t0 = time.perf_counter()
            pg.locator(".cap-push button").click()
            expect(pg.get_by_text(f"Push of {1 + i:.3g} N s")).to_be_visible(timeout=30_000)
            latencies.append(time.perf_counter() - t0)
        model = anthro_model("finite_foot")
        for i, pg in enumerate(pages):
            if i in animated:
                pg.bring_to_front()
                expect(pg.locator("#clock")).not_to_have_attribute("data-time", "0.000000")  # it runs
                assert pg.locator(".cap-start button").inner_text().startswith("❚❚")
                continue
            np.testing.assert_allclose(point(pg, "com"), (0.01 * i, 0.0), atol=1e-12)
            vel = (0.2 + (1 + i) / model.mass, 0.1)
            np.testing.assert_allclose(point(pg, "icp"), np.array([0.01 * i, 0.0]) + np.array(vel) / model.omega0, atol=1e-9)
        # every session answered (no pile-up that never drains); the latency itself is measured by
        # bench/gui.py --sessions 20 (speed targets are benchmarks, not timed tests: the machine is shared)
        assert max(latencies) < 30.0, latencies
    finally:
        for c in ctxs:
            c.close()

"""The explorer's redraw path in headless Chromium: one message per redraw, regions drawn to a pixel.

Issue 9 (GUI: where the time goes) and issue 8, item 9: a redraw reaches the browser as one
message that carries every changed source and panel text, the region polygons have as many
vertices as the screen needs (a fraction of a pixel from the exact boundary, finer after a
zoom), and what the page shows is the library's regions of the state it was asked to show.
Expected values are computed here with the library (``capture_regions`` at its default
chord tolerance, 1e-4 l_max; the push by hand, Δv = J / m) and compared in screen pixels.
"""

from __future__ import annotations

import json
import math
import sys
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
from shapely.geometry import MultiPolygon, Point, Polygon  # noqa: E402
from shapely.ops import polylabel  # noqa: E402

import capturability as cap  # noqa: E402
from capturability.gui.engine import Parameters, initial_state  # noqa: E402
from capturability.gui.export import REGION_COLORS  # noqa: E402

pytestmark = pytest.mark.gui

QUERY = {"preset": "anthropomorphic", "model": "reaction_mass"}
TIMEOUT = 20_000
PUSH = 14.0  # N s along +x


@pytest.fixture()
def page_and_frames(server: str, browser: Any) -> Iterator[tuple[Any, list[str]]]:
    """A fresh page of the explorer and the text frames its websocket received."""
    ctx = browser.new_context(viewport={"width": 1600, "height": 1150})
    ctx.route("**/*", lambda r: r.continue_() if gh.is_loopback(r.request.url) else r.abort())
    page = ctx.new_page()
    page.set_default_timeout(TIMEOUT)
    frames: list[str] = []
    page.on("websocket", lambda ws: ws.on("framereceived", lambda p: frames.append(p) if isinstance(p, str) else None))
    page.goto(server + "?" + urlencode(QUERY), timeout=120_000)  # a fresh server's first page loads its kernels
    gh.wait_ready(page, timeout=120_000)
    yield page, frames
    ctx.close()


def model_and_state() -> tuple[cap.GaitModel, cap.State]:
    params = Parameters.from_preset("anthropomorphic")
    return params.build("reaction_mass"), initial_state(params)


def drawn(page: Any, key: str) -> MultiPolygon | Polygon:
    """The region the page draws for N = ``key``, from its data source in the browser (m)."""
    d = gh.source(page, f"region_{key}")
    polys = []
    for pxs, pys in zip(d["xs"], d["ys"], strict=True):  # one multi-polygon: polygons, each a list of rings
        for rings_x, rings_y in zip(pxs, pys, strict=True):
            rings = [np.column_stack([rx, ry]) for rx, ry in zip(rings_x, rings_y, strict=True)]
            polys.append(Polygon(rings[0], rings[1:]))
    return MultiPolygon(polys) if len(polys) != 1 else polys[0]


def pixel_rgb(png: bytes, x: float, y: float) -> np.ndarray:
    import io

    from PIL import Image

    img = Image.open(io.BytesIO(png)).convert("RGB")
    return np.asarray(img, dtype=float)[int(round(y)), int(round(x))]


def hex_rgb(color: str) -> np.ndarray:
    return np.array([int(color[i:i + 2], 16) for i in (1, 3, 5)], dtype=float)


def test_a_push_arrives_as_one_message_and_shows_the_librarys_regions(page_and_frames: tuple[Any, list[str]]) -> None:
    page, frames = page_and_frames
    model, state = model_and_state()
    page.evaluate(gh.JS_WATCH, ["region_inf"])
    page.locator(".cap-push-mag input").fill(f"{PUSH:g}")
    page.locator(".cap-push-mag input").press("Enter")
    page.wait_for_timeout(300)
    frames.clear()
    page.locator(".cap-push button").click()
    expect(page.get_by_text(f"Push of {PUSH:g}")).to_be_visible()
    page.wait_for_function("() => window.__changes['region_inf'] > 0")
    page.wait_for_timeout(300)
    # the pushed state, by hand: the CoM velocity changes by J / m (an impulse), nothing else
    pushed = state.replace(com_velocity=np.asarray(state.com_velocity) + np.array([PUSH / model.mass_value, 0.0]))
    np.testing.assert_allclose(gh.source(page, "icp")["x"][0], model.icp(pushed)[0], atol=1e-9)

    # one message carried the plot's sources and the panel: no source was sent on its own
    changes = [json.loads(f) for f in frames if f.startswith('{"events"')]
    per_source = [e for msg in changes for e in msg["events"] if e.get("kind") == "ColumnDataChanged"]
    assert len(per_source) == 1, [e.get("model") for e in per_source]
    body = json.loads(per_source[0]["data"]["entries"][0][1][0])  # the frame source's one JSON text
    assert {"region_inf", "region_1", "icp", "velocity", "handles"} <= set(body["src"])
    assert not {"com", "foot", "step_circle", "footholds"} & set(body["src"])  # unchanged by a push: not resent
    assert "info" in body["text"]

    # what is drawn is the library's region, to a fraction of a pixel, with far fewer vertices than the library's
    R = model.capture_regions(pushed, n_max=4)
    m_px = float(page.evaluate(gh.JS_FRAME)["m_per_px"])
    for n, key in ((1, "1"), (2, "2"), (math.inf, "inf")):
        exact, shown = R[n], drawn(page, key)
        assert exact.hausdorff_distance(shown) / m_px < 0.5, (key, exact.hausdorff_distance(shown) / m_px)
        n_exact = len(exact.exterior.coords) if isinstance(exact, Polygon) else sum(len(g.exterior.coords) for g in exact.geoms)
        n_shown = len(shown.exterior.coords) if isinstance(shown, Polygon) else sum(len(g.exterior.coords) for g in shown.geoms)
        assert n_shown < n_exact / 2, (key, n_shown, n_exact)
    expect(page.locator("#margin-1")).to_have_text(f"{R.margin(1):.4f}")

    # as a person sees it: the 1-step colour deep inside the 1-step region, background outside the ∞-step region
    page.mouse.move(5, 5)  # no hover tooltip over the plot
    png = page.screenshot()
    inside = polylabel(R[1], tolerance=m_px)
    rgb = pixel_rgb(png, *gh.data_to_page(page, inside.x, inside.y))
    assert np.max(np.abs(rgb - hex_rgb(REGION_COLORS[1]))) < 50, rgb
    disk = Point(state.ankle).buffer(model.l_max * 0.97)
    outside = disk.difference(R[math.inf].buffer(8 * m_px))
    assert not outside.is_empty
    far = polylabel(outside if isinstance(outside, Polygon) else max(outside.geoms, key=lambda g: g.area), tolerance=m_px)
    rgb = pixel_rgb(png, *gh.data_to_page(page, far.x, far.y))
    assert rgb.min() > 200, rgb  # white or a light grid line, no region colour


def test_zooming_in_redraws_the_regions_finer(page_and_frames: tuple[Any, list[str]]) -> None:
    page, _frames = page_and_frames
    model, state = model_and_state()
    R = model.capture_regions(state, n_max=4)
    exact = R[1]
    before = drawn(page, "1")
    page.evaluate(gh.JS_WATCH, ["region_1"])
    # zoom in 8 times about the 1-step region, as the wheel-zoom tool does (it sets the plot's ranges)
    c = exact.centroid
    half = (float(page.evaluate("() => { const m = Bokeh.documents[0].get_model_by_name('plot'); return m.x_range.end - m.x_range.start; }"))
            / 16)
    page.evaluate("([x, y, h]) => { const m = Bokeh.documents[0].get_model_by_name('plot');"
                  " m.x_range.setv({start: x - h, end: x + h}); m.y_range.setv({start: y - h, end: y + h}); }", [c.x, c.y, half])
    page.wait_for_function("() => window.__changes['region_1'] > 0")
    page.wait_for_timeout(300)
    after = drawn(page, "1")
    m_px = float(page.evaluate(gh.JS_FRAME)["m_per_px"])
    assert exact.hausdorff_distance(before) / m_px > 0.5  # the coarse polygon would show at this scale
    assert exact.hausdorff_distance(after) / m_px < 0.5
    assert len(after.exterior.coords) > len(before.exterior.coords)
    # the panels still show the exact margins (areas do not depend on the drawing tolerance)
    expect(page.locator("#margin-1")).to_have_text(f"{R.margin(1):.4f}")


def test_the_trail_grows_while_animating_and_restarts_on_reset(page_and_frames: tuple[Any, list[str]]) -> None:
    """The CoM trail is sent by its new points only; what is drawn is the whole path, ending at the CoM."""
    page, frames = page_and_frames
    _model, state = model_and_state()
    page.locator(".cap-auto input").check()
    frames.clear()
    page.locator(".cap-start button").click()
    page.wait_for_function("() => { const s = Bokeh.documents[0].get_model_by_name('trail');"
                           " return (s.data instanceof Map ? s.data.get('x') : s.data.x).length >= 15; }", timeout=60_000)
    page.locator(".cap-start button").click()  # pause
    expect(page.locator(".cap-start button")).to_have_text("▶ Start")
    page.wait_for_timeout(500)
    trail, com = gh.source(page, "trail"), gh.source(page, "com")
    xy = np.column_stack([trail["x"], trail["y"]])
    assert len(xy) >= 15
    np.testing.assert_allclose(xy[0], state.com, atol=1e-12)  # it starts where the state started
    np.testing.assert_allclose(xy[-1], (com["x"][0], com["y"][0]), atol=1e-12)  # and ends at the CoM shown
    assert float(np.linalg.norm(xy[-1] - xy[0])) > 0.05  # the CoM moved (the path, not one repeated point)
    # frames carried the new points, not the whole trail each time
    bodies = [json.loads(e["data"]["entries"][0][1][0]) for f in frames if f.startswith('{"events"')
              for e in json.loads(f)["events"] if e.get("kind") == "ColumnDataChanged"]
    streamed = [len(b["stream"]["trail"]["x"]) for b in bodies if "trail" in b.get("stream", {})]
    assert streamed and sum(streamed) >= len(xy) - 1 and max(streamed) < len(xy) / 2, streamed
    page.locator(".cap-reset button").click()
    page.wait_for_function("() => { const s = Bokeh.documents[0].get_model_by_name('trail');"
                           " return (s.data instanceof Map ? s.data.get('x') : s.data.x).length === 1; }")
    np.testing.assert_allclose(np.array([gh.source(page, "trail")["x"][0], gh.source(page, "trail")["y"][0]]), state.com,
                               atol=1e-12)

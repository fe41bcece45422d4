"""Browser tests of the explorer's hardening (issue 8, items 1–8): what a hostile or careless URL, file or
field does to the page, offline assets under concurrent loads, the right click, and the layout at two window sizes.

One server (``capturability gui`` in a subprocess, loopback only) and one browser for the module. Every
page blocks all non-loopback requests. Screenshots of the two viewports are written to
``CAPTURABILITY_GUI_SHOTS`` (default: pytest's temporary folder) for a person to look at.
"""

from __future__ import annotations

import json
import math
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl, quote, urlencode

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gui_helpers as gh  # noqa: E402

gh.require_browser()

from playwright.sync_api import expect  # noqa: E402

from capturability.gui.engine import MAX_NUMBER_CHARS  # noqa: E402

pytestmark = pytest.mark.gui

TIMEOUT = 30_000
XSS = "<img src=x onerror=alert(1)>"

#: JavaScript: all text of the page, shadow roots included.
JS_ALL_TEXT = """() => { const out = [];
  const walk = (root) => { for (const el of root.querySelectorAll('*')) { if (el.shadowRoot) walk(el.shadowRoot); }
    if (root.textContent) out.push(root.textContent); };
  walk(document); return out.join('\\n'); }"""
#: JavaScript: elements that only injected markup would create (an <img src=x>, any <script> or onerror attribute
#: outside the document head).
JS_INJECTED = """() => { let n = 0;
  const walk = (root) => { for (const el of root.querySelectorAll('*')) {
      if (el.shadowRoot) walk(el.shadowRoot);
      if ((el.tagName === 'IMG' && (el.getAttribute('src') || '') === 'x') || el.hasAttribute('onerror')) n += 1; } };
  walk(document); return n; }"""
#: JavaScript: every stylesheet link of the page (document and shadow roots): its URL and whether it loaded.
JS_STYLESHEETS = """() => { const out = [];
  const walk = (root) => { for (const el of root.querySelectorAll('*')) {
      if (el.shadowRoot) walk(el.shadowRoot);
      if (el.tagName === 'LINK' && el.rel === 'stylesheet') out.push([el.href, el.sheet !== null]); } };
  walk(document); return out; }"""
#: JavaScript: bounding box (page pixels) of the first element matching a selector, shadow roots included.
JS_BOX = """(sel) => { const find = (root) => { const e = root.querySelector(sel); if (e) return e;
    for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const r = find(el.shadowRoot); if (r) return r; } return null; };
  const e = find(document); if (!e) return null; const r = e.getBoundingClientRect();
  return {x: r.left + window.scrollX, y: r.top + window.scrollY, width: r.width, height: r.height}; }"""
JS_MESSAGE = """(cls) => { for (const m of Bokeh.documents[0].all_models) if (m.css_classes && m.css_classes.includes(cls))
  return [m.text, m.visible]; return null; }"""


class Pages:
    """Browser contexts that abort every non-loopback request and record JavaScript dialogs."""

    def __init__(self, server: str, browser: Any) -> None:
        self.server, self.browser = server, browser
        self.contexts: list[Any] = []
        self.dialogs: list[str] = []
        self.external: list[str] = []

    def context(self, width: int = 1600, height: int = 1150) -> Any:
        ctx = self.browser.new_context(viewport={"width": width, "height": height})
        self.contexts.append(ctx)

        def route(r: Any) -> None:
            if gh.is_loopback(r.request.url):
                r.continue_()
            else:
                self.external.append(r.request.url)
                r.abort()

        ctx.route("**/*", route)
        return ctx

    def open(self, query: str | dict[str, str] = "", ctx: Any = None, wait: bool = True) -> Any:
        page = (ctx or self.context()).new_page()
        page.set_default_timeout(TIMEOUT)
        page.on("dialog", lambda d: (self.dialogs.append(d.message), d.dismiss()))
        q = urlencode(query) if isinstance(query, dict) else query
        # many pages at once: the server builds each session in turn (under a loaded machine that takes longer)
        page.goto(self.server + ("?" + q if q else ""), wait_until="load" if wait else "commit",
                  timeout=TIMEOUT if wait else 120_000)
        if wait:
            gh.wait_ready(page)
        return page

    def close(self) -> None:
        for c in self.contexts:
            c.close()


@pytest.fixture()
def pages(server: str, browser: Any) -> Iterator[Pages]:
    p = Pages(server, browser)
    yield p
    p.close()


def message(page: Any, cls: str = "cap-error") -> str:
    m = page.evaluate(JS_MESSAGE, cls)
    assert m is not None, cls
    return str(m[0]) if m[1] else ""


def default_view_shown(page: Any) -> None:
    expect(page.locator("#region-count")).to_have_text("5")
    expect(page.locator("#model-name")).to_have_attribute("data-kind", "reaction_mass")


def no_server_details(page: Any) -> None:
    text = page.evaluate(JS_ALL_TEXT)
    for bad in ("Traceback", "File \"", ".py\"", "/site-packages/", str(gh.ROOT)):
        assert bad not in text, f"the page shows {bad!r}"


# ----------------------------------------------------------------------------- 1. script injection

def test_no_user_text_becomes_markup(pages: Pages, tmp_path: Path) -> None:
    """Every URL parameter, JSON field and key, and a loaded file quoting markup: no dialog, no element, shown as text."""
    good_state = {"com": [0.0, 0.0], "com_velocity": [0.1, 0.0]}
    # the list; the other keys (footholds, options, stance, footprints, lunge) are checked to quote the
    # markup in their messages in test_gui_engine, and every message takes the same text-only path (_Message)
    queries = [
        {"z0": XSS}, {"model": XSS}, {"preset": XSS}, {"allow_long_lunge": XSS}, {XSS: "1"},
        {"state": json.dumps({"com": [XSS, 0], "com_velocity": [0, 0]})},
        {"state": json.dumps({**good_state, XSS: 1})},
    ]
    page = pages.open("")
    for q in queries:
        page.goto(pages.server + "?" + urlencode(q))
        gh.wait_ready(page)
        expect(page.get_by_text("Could not use the URL").first).to_be_visible()
        assert "<img src=x" in message(page), (q, message(page))  # shown as the text the user gave
        assert page.evaluate(JS_INJECTED) == 0, q
        default_view_shown(page)
    # a loaded state file and a stones file quoting markup
    for i, (cls, content) in enumerate(((".cap-load", {"com": XSS.replace("1", "2"), "com_velocity": [0, 0]}),
                                        (".cap-load", {"state": {"com": [0, 0], "com_velocity": [0, 0]}, XSS: 1}),
                                        (".cap-load-stones", [[[XSS, 0], [1, 0], [0, 1]]]))):
        f = tmp_path / f"evil_{i}.json"
        f.write_text(json.dumps(content))
        page.locator(f"{cls} input[type=file]").set_input_files(str(f))
        expect(page.get_by_text("Could not load").first).to_be_visible()
        assert "<img src=x" in message(page)
    assert page.evaluate(JS_INJECTED) == 0
    page.wait_for_timeout(300)  # a late onerror would fire by now
    assert pages.dialogs == [], f"a script ran: {pages.dialogs}"
    assert pages.external == []


# ----------------------------------------------------------------------------- 2. offline assets, concurrent loads

def test_twenty_parallel_loads_are_styled_offline(pages: Pages) -> None:
    """20 pages loaded at once with every non-loopback request aborted: all stylesheets local and loaded."""
    ctxs = [pages.context() for _ in range(4)]
    opened = [pages.open("", ctxs[i % 4], wait=False) for i in range(20)]
    for page in opened:
        gh.wait_ready(page, timeout=120_000)
    for page in opened:
        page.wait_for_load_state("networkidle", timeout=120_000)
        sheets = page.evaluate(JS_STYLESHEETS)
        assert len(sheets) > 5, sheets
        assert all(gh.is_loopback(href) for href, _ in sheets), [h for h, _ in sheets if not gh.is_loopback(h)]
        assert all(ok for _, ok in sheets), [h for h, ok in sheets if not ok]
        # Panel's widget stylesheet is applied: its slider handle and the Push button's rounded corners
        radius = page.evaluate("""() => { const find = (root) => { const e = root.querySelector('.cap-push');
            if (e) return e; for (const el of root.querySelectorAll('*')) if (el.shadowRoot) { const r = find(el.shadowRoot);
            if (r) return r; } return null; }; const host = find(document); const b = host.shadowRoot.querySelector('button');
            return getComputedStyle(b).borderTopLeftRadius; }""")
        assert radius not in ("", "0px"), radius
    assert pages.external == [], f"asked for non-loopback resources: {sorted(set(pages.external))[:5]}"


# ----------------------------------------------------------------------------- 3./4. values that break the model, sizes

BREAKING = [("z0=1e308", "z0"), ("z0=1e-308", "z0"), ("g=1e308", "g"), ("dt_step=1e308", "dt_step"),
            ("g=1000&dt_step=1000&z0=0.001", "ω0·Δt_s"),
            ("z0=" + "1" * 5000, f"at most {MAX_NUMBER_CHARS}"), ("l_max=" + "1" * 5000, f"at most {MAX_NUMBER_CHARS}"),
            ("state=" + quote('{"com":[' + "9" * 5000 + ',0],"com_velocity":[0,0]}'), "state"),
            ("state=" + quote("[" * 3000 + "]" * 3000), "state"), ("preset=" + "p" * 5000, "preset")]


def test_breaking_url_values_give_a_message_and_the_default_view(pages: Pages) -> None:
    page = pages.open("")
    for query, word in BREAKING:
        resp = page.goto(pages.server + "?" + query)
        assert resp is not None and resp.status == 200, query[:40]
        gh.wait_ready(page)
        msg = message(page)
        assert msg.startswith("Could not use the URL") and word in msg, msg
        assert len(msg) <= 400
        box = page.evaluate(JS_BOX, ".cap-error")
        assert box is not None and box["width"] <= 600 and box["height"] <= 160, box  # the message stays in its box
        no_server_details(page)
        default_view_shown(page)


def test_breaking_values_typed_in_the_fields_are_refused(pages: Pages) -> None:
    page = pages.open({"preset": "anthropomorphic"})
    d_inf = page.locator("#d-inf").inner_text()
    for field, value, word in (("z0", "1e308", "z0"), ("z0", "1e-308", "z0"), ("g", "1e308", "g"),
                               ("dt_step", "1e308", "dt_step"), ("dt_step", "900", "ω0·Δt_s")):
        inp = page.locator(f".cap-param-{field} input")
        old = inp.input_value()
        inp.fill(value)
        inp.press("Enter")
        page.locator(".cap-apply button").click()
        expect(page.locator(".cap-error")).to_contain_text(word)
        no_server_details(page)
        expect(page.locator("#d-inf")).to_have_text(d_inf)  # the model is unchanged
        inp.fill(old)
        inp.press("Enter")
        # apply the restored value and wait until the server has it: the next value starts from a clean state
        expect(inp).to_have_value(old)
        page.locator(".cap-apply button").click()
        expect(page.locator(".cap-error")).to_be_hidden()
    # the session still works: a push changes the state and is reported
    page.locator(".cap-push button").click()
    expect(page.get_by_text("Push of").first).to_be_visible()
    page.locator(".cap-apply button").click()
    expect(page.get_by_text("Parameters applied")).to_be_visible()


# ----------------------------------------------------------------------------- 5. right click

def test_right_click_sets_cop_without_a_menu_and_keeps_the_next_click(pages: Pages) -> None:
    page = pages.open({"preset": "anthropomorphic", "model": "finite_foot"})
    px, py = gh.data_to_page(page, 0.05, 0.01)
    page.mouse.click(px, py, button="right")
    expect(page.get_by_text("CoP set to (").first).to_be_visible()
    m = float(page.evaluate(gh.JS_FRAME)["m_per_px"])
    cop = gh.source(page, "cop")
    np.testing.assert_allclose([cop["x"][0], cop["y"][0]], (0.05, 0.01), atol=1.5 * m)
    menus = page.evaluate("""() => { let n = 0; const walk = (root) => { for (const el of root.querySelectorAll('*')) {
        if (el.shadowRoot) walk(el.shadowRoot); const c = el.className; if (typeof c === 'string' && c.includes('bk-menu')
        && el.getBoundingClientRect().width > 0) n += 1; } }; walk(document); return n; }""")
    assert menus == 0, "Bokeh's tool menu opened on the right click"
    # the very next left click is a step (not swallowed)
    sx, sy = gh.data_to_page(page, 0.35, 0.1)
    page.mouse.click(sx, sy)
    expect(page.get_by_text("Next step at (0.35").first).to_be_visible()
    # dragging the CoM still works (the drag tool stayed active)
    active = page.evaluate("() => { const p = Bokeh.documents[0].get_model_by_name('plot'); const t = p.toolbar.active_drag;"
                           " return t == null ? null : t.type; }")
    assert active == "PointDrawTool"


# ----------------------------------------------------------------------------- 6. refused fields, huge states

def test_negative_push_and_stone_size_are_refused_with_a_message(pages: Pages, tmp_path: Path) -> None:
    page = pages.open({"preset": "anthropomorphic"})
    for cls, bad, word in ((".cap-push-mag", "-5", "push impulse"), (".cap-stone-size", "-0.1", "stone size"),
                           (".cap-push-mag", "1e308", "push impulse")):
        inp = page.locator(f"{cls} input")
        old = inp.input_value()
        inp.fill(bad)
        inp.press("Enter")
        expect(page.locator(".cap-error")).to_contain_text(f"Refused: the {word}")
        expect(inp).to_have_value(old)
    # a state file with huge values is refused, readable and bounded; nothing shows garbage
    f = tmp_path / "huge.json"
    f.write_text(json.dumps({"com": [1e308, 0], "com_velocity": [1e308, 1e308]}))
    page.locator(".cap-load input[type=file]").set_input_files(str(f))
    expect(page.get_by_text("Could not load the state").first).to_be_visible()
    msg = message(page)
    assert "at most" in msg and len(msg) < 300, msg
    steps = page.locator("#steps-needed").inner_text()
    assert steps in ("not capturable", "∞", "—") or 0 <= int(steps) < 100, steps
    for key in ("1", "2", "3", "4", "inf"):
        assert math.isfinite(float(page.locator(f"#margin-{key}").get_attribute("data-value")))
    assert len(page.locator(".cap-share input").input_value()) < 2000


# ----------------------------------------------------------------------------- 7. layout at two window sizes

@pytest.mark.parametrize("width, height", [(1280, 800), (1920, 1080)])
def test_layout_fits_the_window(pages: Pages, width: int, height: int, tmp_path: Path) -> None:
    page = pages.open({"preset": "anthropomorphic"}, pages.context(width, height))
    page.wait_for_load_state("networkidle")
    out = Path(os.environ.get("CAPTURABILITY_GUI_SHOTS", tmp_path))
    out.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(out / f"gui_{width}x{height}.png"))
    # nothing cut off sideways: no horizontal scrolling
    assert page.evaluate("() => document.documentElement.scrollWidth") <= width
    # without scrolling: the plot, Push and the tables of limits and margins are in the window
    for sel in (".cap-push", "#d-inf", "#margin-inf", "#steps-needed", ".cap-start", ".cap-auto", ".cap-hint"):
        b = page.evaluate(JS_BOX, sel)
        assert b is not None and b["width"] > 0, sel
        assert b["x"] >= 0 and b["y"] >= 0 and b["x"] + b["width"] <= width and b["y"] + b["height"] <= height, (sel, b)
    fr = page.evaluate(gh.JS_FRAME)
    assert fr["x"] >= 0 and fr["x"] + fr["width"] <= width and fr["y"] + fr["height"] <= height, fr
    # the parameters are reachable (below or beside) and usable
    apply_btn = page.locator(".cap-apply button")
    apply_btn.scroll_into_view_if_needed()
    apply_btn.click()
    expect(page.get_by_text("Parameters applied")).to_be_visible()


# ----------------------------------------------------------------------------- 8. the shared link reproduces the view

def test_share_link_restores_options_stance_footprints_and_time(pages: Pages) -> None:
    page = pages.open({"preset": "anthropomorphic", "model": "finite_foot"})
    for cls in (".cap-opt-cop", ".cap-opt-yaw", ".cap-auto"):
        page.locator(f"{cls} input").click()  # optimal CoP on, optimal yaw off, automatic capture on
    # automatic capture steps by itself: run until the second stance, then pause
    page.locator(".cap-start button").click()
    expect(page.locator("#clock")).to_have_attribute("data-stance", "2", timeout=TIMEOUT)
    expect(page.locator(".cap-start button")).to_contain_text("Pause")
    page.locator(".cap-start button").click()
    expect(page.locator(".cap-start button")).to_contain_text("Start")
    page.wait_for_timeout(300)
    clock = page.locator("#clock")
    t, stance = clock.get_attribute("data-time"), clock.get_attribute("data-stance")
    assert float(t) > 0
    share = page.locator(".cap-share input").input_value()
    q = dict(parse_qsl(share[1:]))
    assert {"options", "stance", "footprints"} <= set(q), sorted(q)
    page2 = pages.open(share[1:])
    c2 = page2.locator("#clock")
    assert float(c2.get_attribute("data-time")) == pytest.approx(float(t), abs=1e-6)
    assert c2.get_attribute("data-stance") == stance
    assert page2.locator(".cap-opt-cop input").is_checked() and not page2.locator(".cap-opt-yaw input").is_checked()
    assert page2.locator(".cap-auto input").is_checked()
    fp1, fp2 = gh.source(page, "footprints"), gh.source(page2, "footprints")
    assert len(fp2["xs"]) == len(fp1["xs"]) == int(stance) - 1
    np.testing.assert_allclose(np.array(fp2["xs"][0]), np.array(fp1["xs"][0]), atol=1e-8)
    for name in ("com", "icp", "cop"):
        np.testing.assert_allclose(np.array([gh.source(page2, name)["x"][0], gh.source(page2, name)["y"][0]]),
                                   np.array([gh.source(page, name)["x"][0], gh.source(page, name)["y"][0]]), atol=1e-7)
    # the speed too
    page3 = pages.open({"preset": "anthropomorphic", "options": json.dumps({"speed": 0.5})})
    expect(page3.locator(".cap-speed")).to_contain_text("0.5")
    assert "speed" in dict(parse_qsl(page3.locator(".cap-share input").input_value()[1:]))["options"]

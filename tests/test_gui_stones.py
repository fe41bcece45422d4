"""Explorer in headless Chromium: the "stones constrain" switch and the planned step sequence (issue 13).

Loopback only (every other request is aborted), Debian's /usr/bin/chromium. Expected values
come from the library for the state and stones the page is asked to show.
"""

from __future__ import annotations

import json
import math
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

from playwright.sync_api import sync_playwright  # noqa: E402
from shapely.geometry import Polygon  # noqa: E402

import capturability as cap  # noqa: E402
from capturability.gui.engine import Parameters, initial_state  # noqa: E402

pytestmark = pytest.mark.gui

# stone A: a 1-step capture stone ahead (along the ICP); stone B: 0.5 m off at 90 degrees, in the
# "next step only" 3-step region, but farther than l_max from A (no second stone: not with "every step")
STONES = [[[0.4418, 0.0939], [0.6018, 0.0939], [0.6018, 0.2539], [0.4418, 0.2539]],
          [[-0.2381, 0.3943], [-0.0781, 0.3943], [-0.0781, 0.5543], [-0.2381, 0.5543]]]


@pytest.fixture(scope="module")
def page() -> Iterator[Any]:
    with gh.gui_server() as url, sync_playwright() as pw:
        browser = gh.launch(pw)
        ctx = browser.new_context(viewport={"width": 1600, "height": 1150})
        ctx.route("**/*", lambda r: r.continue_() if gh.is_loopback(r.request.url) else r.abort())
        pg = ctx.new_page()
        pg.set_default_timeout(60_000)
        pg.goto(url + "?" + urlencode({"preset": "anthropomorphic", "model": "finite_foot", "footholds": json.dumps(STONES)}))
        gh.wait_ready(pg, timeout=60_000)
        yield pg
        ctx.close()
        browser.close()


def margin_shown(page: Any, key: str) -> float:
    return float(page.locator(f"#margin-{key}").get_attribute("data-value"))


def wait_margin(page: Any, key: str, value: float, timeout: float = 60.0) -> None:
    """Wait until the panel shows ``value`` (m², relative 1e-6) as the margin of level ``key``.

    Polled through Playwright's locator (the panel lives in Panel's shadow DOM, out of reach of
    ``document.querySelector``)."""
    t_end = time.monotonic() + timeout
    shown = math.nan
    while time.monotonic() < t_end:
        loc = page.locator(f"#margin-{key}")
        if loc.count():
            shown = float(loc.get_attribute("data-value"))
            if abs(shown - value) <= 1e-6 * value:
                return
        page.wait_for_timeout(100)
    raise AssertionError(f"margin {key} shown {shown!r}, expected {value!r}")


def test_switch_changes_the_regions_and_the_plan_is_drawn(page: Any) -> None:
    model = Parameters.from_preset("anthropomorphic").build("finite_foot")
    state = initial_state(Parameters.from_preset("anthropomorphic"))
    stones = [np.array(s) for s in STONES]
    nxt = model.capture_regions(state, n_max=4, footholds=[Polygon(s) for s in stones])
    every = model.capture_regions(state, n_max=4, footholds=stones, constrain="all")
    assert every.margin(3) < nxt.margin(3) - 1e-3  # the two settings differ for this state
    plan = cap.plan_capture(model, state, stones, n_max=4)
    assert plan is not None
    assert margin_shown(page, "3") == pytest.approx(nxt.margin(3), rel=1e-6)
    page.locator(".cap-stones-constrain button", has_text="every step").click()
    wait_margin(page, "3", every.margin(3))
    assert margin_shown(page, "3") == pytest.approx(every.margin(3), rel=1e-6)
    drawn = gh.source(page, "plan")
    assert drawn["label"] == [""] + [str(i + 1) for i in range(plan.n_steps)]
    np.testing.assert_allclose(np.column_stack([drawn["x"], drawn["y"]])[1:], plan.footholds, atol=1e-9)
    # and back: the next-step-only regions again
    page.locator(".cap-stones-constrain button", has_text="next step only").click()
    wait_margin(page, "3", nxt.margin(3))

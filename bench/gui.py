"""Benchmark of the capture-region explorer in a real browser (headless Debian chromium).

Measures, in the page:

* the time from an interaction (a push button click, a model switch) to the redrawn
  capture regions: from ``performance.now()`` just before the mouse click is dispatched to
  the first animation frame after the regions' data source changed (p50 / p95 / max);
* the animation frame rate while the simulation runs: distinct animation frames of the page
  that showed a new state (a change of the CoM source), per second.

Targets (issue 5): p95 <= 100 ms and >= 30 frames per second. Prints the numbers and the
ratios to the targets. Everything runs on loopback; the server is ``capturability gui``.

Run: ``.venv/bin/python bench/gui.py [--interactions 40] [--seconds 4]``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
import gui_helpers as gh  # noqa: E402

JS_BUTTON_CENTER = """(cls) => { function find(root) { const el = root.querySelector(cls); if (el) return el;
  for (const n of root.querySelectorAll('*')) if (n.shadowRoot) { const r = find(n.shadowRoot); if (r) return r; } return null; }
  const host = find(document); const b = host.shadowRoot ? host.shadowRoot.querySelector('button, input') : host;
  const r = (b || host).getBoundingClientRect(); return [r.left + r.width / 2, r.top + r.height / 2]; }"""


def percentile(xs: list[float], q: float) -> float:
    s = sorted(xs)
    k = (len(s) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(s) - 1)
    return s[lo] + (s[hi] - s[lo]) * (k - lo)


def measure_latency(page: Any, cls: str, n: int, watch: str = "region_inf") -> list[float]:
    """Click the element ``cls`` n times; ms from the click to the frame after ``watch`` changed."""
    x, y = page.evaluate(JS_BUTTON_CENTER, cls)
    out = []
    for _ in range(n):
        before = page.evaluate(f"() => window.__changes['{watch}']")
        t0 = page.evaluate("() => performance.now()")
        page.mouse.click(x, y)
        page.wait_for_function(f"([w, b]) => window.__changes[w] > b && window.__changed_at[w] !== undefined "
                               f"&& window.__changed_at[w] > {t0}", arg=[watch, before], timeout=10_000)
        t1 = page.evaluate(f"() => window.__changed_at['{watch}']")
        out.append(float(t1) - float(t0))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interactions", type=int, default=40, help="interactions per kind (default: %(default)s)")
    ap.add_argument("--seconds", type=float, default=4.0, help="animation time measured (default: %(default)s s)")
    args = ap.parse_args(argv)
    if not gh.chromium_available():
        print("bench/gui.py: /usr/bin/chromium is missing (make system-deps)", file=sys.stderr)
        return 2
    from playwright.sync_api import sync_playwright

    with gh.gui_server() as url, sync_playwright() as pw:
        browser = gh.launch(pw)
        ctx = browser.new_context(viewport={"width": 1600, "height": 1150})
        ctx.route("**/*", lambda r: r.continue_() if gh.is_loopback(r.request.url) else r.abort())
        page = ctx.new_page()
        page.goto(url + "?preset=anthropomorphic&model=reaction_mass")
        gh.wait_ready(page)
        page.evaluate(gh.JS_WATCH, ["region_inf", "region_1", "com"])
        # a push, then a reset (both redraw the regions), so that the state stays bounded
        page.locator(".cap-push-mag input").fill("5")
        page.locator(".cap-push-mag input").press("Enter")
        lat_push: list[float] = []
        lat_reset: list[float] = []
        for _ in range(args.interactions):
            lat_push += measure_latency(page, ".cap-push", 1)
            lat_reset += measure_latency(page, ".cap-reset", 1)
        lat_model = measure_latency(page, ".cap-foot", args.interactions)
        allv = lat_push + lat_reset + lat_model
        print(f"interaction -> redrawn regions ({len(allv)} interactions: {len(lat_push)} pushes, {len(lat_reset)} resets, "
              f"{len(lat_model)} model switches)")
        for name, xs in (("push", lat_push), ("reset", lat_reset), ("model switch", lat_model), ("all", allv)):
            print(f"  {name:13s} p50 {percentile(xs, 0.5):7.1f} ms   p95 {percentile(xs, 0.95):7.1f} ms   max {max(xs):7.1f} ms")
        p95 = percentile(allv, 0.95)
        print(f"  p95 / target (100 ms) = {p95 / 100:.2f}  ({'met' if p95 <= 100 else 'NOT met'})")

        # animation frame rate: the figures' unit set (omega0 = 1 1/s, slow enough to watch), automatic capture on,
        # so that the CoM keeps moving (it converges to the captured rest point) for the whole measurement
        page.goto(url + "?preset=paper_figures&model=reaction_mass")
        gh.wait_ready(page)
        page.locator(".cap-auto input").set_checked(True)
        page.evaluate("() => { window.__frames = []; const s = Bokeh.documents[0].get_model_by_name('com');"
                      "s.connect(s.properties.data.change, () => requestAnimationFrame((t) => window.__frames.push(t))); }")
        page.locator(".cap-start button").click()
        t_start = time.perf_counter()
        page.wait_for_timeout(int(args.seconds * 1000))
        frames = page.evaluate("() => window.__frames")
        page.locator(".cap-start button").click()
        wall = time.perf_counter() - t_start
        updates = [f for f in frames if f - frames[0] <= args.seconds * 1000] if frames else []
        # updates that land in the same animation frame are displayed once: count distinct frames
        frames = sorted(set(updates))
        span = (frames[-1] - frames[0]) / 1000 if len(frames) > 1 else float("nan")
        fps = (len(frames) - 1) / span if len(frames) > 1 else 0.0
        gaps = [b - a for a, b in zip(frames[:-1], frames[1:], strict=True)]
        print(f"animation: {len(updates)} state updates, {len(frames)} distinct displayed frames in {span:.2f} s "
              f"(wall {wall:.2f} s): {fps:.1f} frames/s"
              + (f", frame interval p50 {percentile(gaps, 0.5):.1f} ms p95 {percentile(gaps, 0.95):.1f} ms" if gaps else ""))
        print(f"  fps / target (30) = {fps / 30:.2f}  ({'met' if fps >= 30 else 'NOT met'})")
        browser.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

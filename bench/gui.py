"""Benchmark of the capture-region explorer in a real browser (headless Debian chromium).

Measures, in the page:

* the time from an interaction (a push button click, a reset, a model switch) to the redrawn
  capture regions: from the click event in the page (a capture-phase listener, before any widget
  sees it) to the end of BokehJS's repaint of the plot canvas that shows the change (p50 / p95 /
  max). Both ends are the page's own clock: the driver's round trips (Playwright -> Chromium, the
  polling of ``wait_for_function``) are not counted;
* where that time goes, leg by leg, from the page's and the server's stamps (one clock: loopback
  on one machine; the server runs with ``CAPTURABILITY_GUI_TIMING=1``, which adds its stamps to
  each redraw message): click -> the server's input handler (browser send, network, Bokeh and
  Panel dispatch), handler -> redraw start (scheduling, document lock), the redraw (regions,
  the message's JSON), message built -> applied in the page (Bokeh's serialisation and send,
  network, the browser's receive and Bokeh's patch), applying it (the frame code: sources and
  texts), applied -> canvas repainted (BokehJS's 60 Hz paint throttle, animation frame, paint);
* the animation frame rate: repaints of the canvas that show a new state, per second.

Targets (issue 9): p95 <= 50 ms and >= 30 frames per second. Prints the numbers and the
ratios to the targets, and to a baseline measured in the same run: a trivial round trip
(the "Apply parameters" button with a refused value: the server only validates and shows a
message). Since the machine is shared (the load average is printed), it also prints the
server's CPU time per interaction and per animation frame (from ``/proc``), which depends
much less on the load. ``--nagle`` runs the server with Nagle's algorithm left on (the old
behaviour) for comparison. Everything runs on loopback; the server is ``capturability gui``.

Multi-session mode (issue 8, item 9: ``--sessions 19 --animating 5``): that many other sessions are
open on one server, ``--animating`` of them run the animation (automatic capture), and one more
session, a real Chromium page, is measured as above (push / reset -> redrawn regions; target p95
<= 100 ms). What is simulated: the other sessions are light pages (``tests/gui_helpers.LightPage``,
``bokeh.client``): each opens a real server session (same app, document, websocket protocol as a
browser), reports it ready, receives and applies every message and acknowledges every animation
frame as the page's frame code does, but renders nothing, as users whose browsers run on their own
machines. It also fires bursts of clicks without waiting (queued input must be coalesced: the time
until the page shows the state after the whole burst is printed) and the server's resident memory
before the sessions, with them open, after they closed and after ``--rounds`` more rounds of the
same sessions (a leak grows from round to round; memory that the allocator keeps for reuse does not).
The server runs as ``capturability gui`` does, with Python's objects in the C heap (it restarts itself with
``PYTHONMALLOC=malloc``, see ``capturability.gui.server``); ``--pymalloc`` keeps Python's own allocator
(``CAPTURABILITY_GUI_MALLOC=0``: faster, but closed sessions' memory stays in the process), for comparison.

Run: ``.venv/bin/python bench/gui.py [--interactions 40] [--seconds 4] [--sessions 19 --animating 5]``
"""

from __future__ import annotations

import argparse
import os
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


#: JavaScript (bench only): the page's own clock for each leg. ``window.__in``: epoch ms of every click event
#: (capture phase, so before any widget sees it); ``window.__paint``: end of every repaint of the plot's canvas
#: (BokehJS ``PlotView.repaint``, which its 60 Hz throttle calls in an animation frame); ``window.__chg[name]``:
#: epoch ms of each change of a watched source. ``window.__cap_timing`` (filled by the app's frame code in timing
#: mode): per redraw message, the server's stamps and the page's receive / applied times.
JS_PROBE = """(names) => { const o = performance.timeOrigin; const now = () => o + performance.now();
  window.__in = []; window.__paint = []; window.__chg = {}; window.__cap_timing = window.__cap_timing || [];
  window.addEventListener('click', () => window.__in.push(now()), true);
  const doc = Bokeh.documents[0]; const v = Bokeh.index.find_one(doc.get_model_by_name('plot'));
  const rp = v.repaint.bind(v); v.repaint = () => { rp(); window.__paint.push(now()); };
  for (const name of names) { const s = doc.get_model_by_name(name); window.__chg[name] = [];
    const bump = () => window.__chg[name].push(now());
    s.connect(s.properties.data.change, bump); s.connect(s.streaming, bump); s.connect(s.patching, bump); } }"""
JS_CLEAR = "() => { window.__in.length = 0; window.__paint.length = 0; window.__cap_timing.length = 0; " \
           "for (const k of Object.keys(window.__chg)) window.__chg[k].length = 0; }"
#: JavaScript: done when the watched source changed after a click and the canvas was repainted after that change.
JS_DONE = """(w) => window.__in.length > 0 && window.__chg[w].length > 0 && window.__chg[w][0] >= window.__in[0]
  && window.__paint.some((t) => t >= window.__chg[w][0])"""
JS_RESULT = """(w) => ({click: window.__in[0], change: window.__chg[w][0],
  paint: window.__paint.find((t) => t >= window.__chg[w][0]), timing: window.__cap_timing.slice()})"""

#: The legs of one interaction, in order (ms each; see :func:`legs_of`).
LEGS = ("click -> server input handler", "server: handler -> redraw starts", "server: redraw (regions, message)",
        "message built -> applied in the page", "page: applying it", "applied -> canvas repainted")


def legs_of(r: dict[str, Any]) -> tuple[float, ...] | None:
    """The legs of an interaction from the page's and the server's stamps (same clock: loopback, one machine)."""
    recs = [t for t in r["timing"] if t["applied"] <= r["paint"] + 1e-6]
    if not recs:
        return None
    t = recs[0]
    t_in, t_flush, t_built = t["ts"]
    return (t_in - r["click"], t_flush - t_in, t_built - t_flush, t["recv"] - t_built, t["applied"] - t["recv"],
            r["paint"] - t["applied"])


def measure_latency(page: Any, cls: str, n: int, watch: str = "region_inf",
                    legs: list[tuple[float, ...]] | None = None) -> list[float]:
    """Click the element ``cls`` n times; ms from the click event in the page to the canvas repainted with the change.

    Both ends are the page's clock (the click listener and BokehJS's repaint), so the driver's own round trips
    (Playwright -> Chromium) are not counted. ``legs``: appended the legs of each (timing mode).
    """
    x, y = page.evaluate(JS_BUTTON_CENTER, cls)
    out = []
    for _ in range(n):
        page.wait_for_timeout(60)  # let the previous interaction's follow-up messages (address bar) settle
        page.evaluate(JS_CLEAR)
        page.mouse.click(x, y)
        page.wait_for_function(JS_DONE, arg=watch, timeout=20_000)
        r = page.evaluate(JS_RESULT, watch)
        out.append(float(r["paint"]) - float(r["click"]))
        if legs is not None:
            lg = legs_of(r)
            if lg is not None:
                legs.append(lg)
    return out


def print_legs(legs: list[tuple[float, ...]], indent: str = "  ") -> None:
    if not legs:
        return
    cols = list(zip(*legs, strict=True))
    print(f"{indent}where the time goes ({len(legs)} interactions; p50 / p95 ms; page and server stamps, one clock):")
    for name, col in zip(LEGS, cols, strict=True):
        print(f"{indent}  {name:38s} {percentile(list(col), 0.5):6.1f} / {percentile(list(col), 0.95):6.1f}")


JS_WATCH_TEXT = """(names) => { window.__changes = window.__changes || {}; window.__changed_at = window.__changed_at || {};
  for (const name of names) { const doc = Bokeh.documents[0];
    const m = doc.get_model_by_name(name) || [...doc.all_models].find((x) => x.css_classes && x.css_classes.includes(name));
    window.__changes[name] = 0;
    m.connect(m.properties.text.change, () => { window.__changes[name] += 1;
      requestAnimationFrame(() => { window.__changed_at[name] = performance.now(); }); }); } }"""


def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far (s, from /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def measure_baseline(page: Any, n: int) -> list[float]:
    """A trivial round trip: "Apply parameters" with a refused z0 (validation and a message); ms to the shown message."""
    page.evaluate(JS_WATCH_TEXT, ["cap-error"])
    x, y = page.evaluate(JS_BUTTON_CENTER, ".cap-apply")
    field = page.locator(".cap-param-z0 input")
    out = []
    for i in range(n):
        field.fill(f"-{i + 1}")
        field.press("Enter")
        page.wait_for_timeout(100)
        before = page.evaluate("() => window.__changes['cap-error']")
        page.evaluate(JS_CLEAR)
        page.mouse.click(x, y)
        page.wait_for_function("(b) => window.__in.length > 0 && window.__changes['cap-error'] > b "
                               "&& window.__changed_at['cap-error'] > window.__in[0] - performance.timeOrigin", arg=before, timeout=20_000)
        out.append(float(page.evaluate("() => window.__changed_at['cap-error'] + performance.timeOrigin - window.__in[0]")))
    return out


def gc_pauses(lines: list[str], start: int, seconds: float) -> str:
    """The server's garbage-collection pauses of >= 2 ms (timing mode) among its output lines from ``start`` on."""
    import re

    by_gen: dict[str, list[float]] = {}
    for ln in lines[start:]:
        m = re.search(r"capturability-timing gc generation=(\d+) ms=([\d.]+)", ln)
        if m:
            by_gen.setdefault(m.group(1), []).append(float(m.group(2)))
    if not by_gen:
        return "no garbage-collection pause of 2 ms or more in the server"
    parts = [f"generation {g}: {len(v)} x, max {max(v):.0f} ms" for g, v in sorted(by_gen.items())]
    total = sum(sum(v) for v in by_gen.values())
    return f"server garbage-collection pauses >= 2 ms: {'; '.join(parts)} ({total / seconds / 10:.1f} % of the time)"


def load_average() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def multi_session(args: argparse.Namespace) -> int:
    """One measured browser session while ``args.sessions`` other sessions are open, ``args.animating`` of them animating.

    The other sessions are :class:`gui_helpers.LightPage` clients (``bokeh.client``): each opens a real server
    session (the same app, document and websocket protocol as a browser), reports it ready, receives and applies
    every message and acknowledges every animation frame as the page's frame code does, but renders nothing.
    That is the server's load from users whose browsers run on their own machines; the measured session is a
    real headless Chromium page on this machine.
    """
    from playwright.sync_api import sync_playwright

    info: dict[str, Any] = {}
    query = {"preset": "anthropomorphic", "model": "finite_foot"}
    with gh.gui_server(info=info) as url, sync_playwright() as pw:
        pid = int(info["pid"])
        browser = gh.launch(pw)
        # warm up (first imports, compiled kernels) with one session, then close it and let the server discard it
        warm = gh.LightPage(url, query)
        warm.close()
        time.sleep(args.discard_wait)
        rss0 = gh.rss_mb(pid)
        t0 = time.perf_counter()
        others = [gh.LightPage(url, query) for _ in range(args.sessions)]
        print(f"{args.sessions} light sessions (bokeh.client: every message received and applied, animation frames "
              f"acknowledged, nothing rendered) open in {time.perf_counter() - t0:.1f} s")
        for p in others[: args.animating]:
            p.set("cap-auto", active=True)
            p.set("cap-start", active=True)
        ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
        ctx.route("**/*", lambda r: r.continue_() if gh.is_loopback(r.request.url) else r.abort())
        page = ctx.new_page()
        page.set_default_timeout(60_000)
        page.goto(url + "?preset=anthropomorphic&model=reaction_mass")
        gh.wait_ready(page)
        page.evaluate(JS_PROBE, ["region_inf", "com"])
        page.locator(".cap-push-mag input").fill("5")
        page.locator(".cap-push-mag input").press("Enter")
        measure_latency(page, ".cap-push", 2)
        measure_latency(page, ".cap-reset", 1)
        rss_open = gh.rss_mb(pid)
        m0 = [p.messages for p in others[: args.animating]]
        c0, b0, w0 = cpu_seconds(pid), os.times(), time.perf_counter()
        gc0 = len(info["output"])
        lat: list[float] = []
        legs: list[tuple[float, ...]] = []
        for _ in range(args.interactions):
            lat += measure_latency(page, ".cap-push", 1, legs=legs)
            lat += measure_latency(page, ".cap-reset", 1, legs=legs)
        c1, b1, w1 = cpu_seconds(pid), os.times(), time.perf_counter()
        rss_open = max(rss_open, gh.rss_mb(pid))
        fps_others = [(p.messages - m) / (w1 - w0) for p, m in zip(others[: args.animating], m0, strict=True)]
        print(f"one browser session's push/reset -> redrawn regions (click event -> canvas repainted) with {args.sessions} "
              f"other sessions open, {args.animating} animating ({len(lat)} interactions; load average {load_average()}):")
        print(f"  p50 {percentile(lat, 0.5):7.1f} ms   p95 {percentile(lat, 0.95):7.1f} ms   max {max(lat):7.1f} ms   "
              f"p95 / target (100 ms) = {percentile(lat, 0.95) / 100:.2f}  ({'met' if percentile(lat, 0.95) <= 100 else 'NOT met'})")
        print_legs(legs)
        print("  " + gc_pauses(info["output"], gc0, w1 - w0))
        if fps_others:
            print(f"  the animating sessions meanwhile: {min(fps_others):.1f}-{max(fps_others):.1f} frames/s each received; "
                  f"server CPU {(c1 - c0) / (w1 - w0) * 100:.0f} % of a core; the light clients' process "
                  f"{((b1.user + b1.system) - (b0.user + b0.system)) / (w1 - w0) * 100:.0f} % of a core")
        # bursts: ten pushes clicked without waiting; every push is applied, the redraws coalesced (latest state wins)
        from capturability.gui.engine import Parameters

        model = Parameters.from_preset("anthropomorphic").build("reaction_mass")
        step = 5.0 / model.mass_value / model.omega0  # ICP shift of one push of 5 N s along x (eq. 8)
        x, y = page.evaluate(JS_BUTTON_CENTER, ".cap-push")
        settle = []
        for _ in range(max(1, args.interactions // 8)):
            page.locator(".cap-reset button").click()
            page.wait_for_timeout(500)
            icp0 = gh.source(page, "icp")["x"][0]
            page.evaluate(JS_CLEAR)
            for _ in range(10):
                page.mouse.click(x, y)
            page.wait_for_function("([x0, d]) => { const s = Bokeh.documents[0].get_model_by_name('icp');"
                                   " const v = (s.data instanceof Map ? s.data.get('x') : s.data.x)[0];"
                                   " return Math.abs(v - (x0 + 10 * d)) < 1e-9; }", arg=[icp0, step], timeout=60_000)
            settle.append(float(page.evaluate("() => performance.timeOrigin + performance.now() - window.__in[0]")))
        print(f"  bursts of 10 push clicks: all 10 applied and shown {percentile(settle, 0.5):.0f} ms (p50) / "
              f"{max(settle):.0f} ms (max) after the first click")
        ctx.close()
        for p in others:
            p.close()
        t_closed = time.perf_counter()
        time.sleep(args.discard_wait)
        rss_after = gh.rss_mb(pid)
        print(f"server allocator: {gh.allocator_of(pid)}")
        print(f"server memory (RSS): {rss0:.0f} MB before the sessions, {rss_open:.0f} MB with {args.sessions + 1} open, "
              f"{rss_after:.0f} MB {time.perf_counter() - t_closed:.0f} s after they closed (the server destroys a session "
              f"30-35 s after its page closed, then collects and trims its heap)")
        for rnd in range(2, args.rounds + 1):  # the same sessions again: is the memory reused (no growth) or leaked?
            again = [gh.LightPage(url, query) for _ in range(args.sessions + 1)]
            for p in again[: args.animating]:
                p.set("cap-auto", active=True)
                p.set("cap-start", active=True)
            time.sleep(5)
            rss_open = gh.rss_mb(pid)
            for p in again:
                p.close()
            time.sleep(args.discard_wait)
            print(f"  round {rnd} ({args.sessions + 1} light sessions, {args.animating} animating): {rss_open:.0f} MB open, "
                  f"{gh.rss_mb(pid):.0f} MB {args.discard_wait:.0f} s after they closed")
        browser.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--interactions", type=int, default=40, help="interactions per kind (default: %(default)s)")
    ap.add_argument("--seconds", type=float, default=4.0, help="animation time measured (default: %(default)s s)")
    ap.add_argument("--sessions", type=int, default=0, help="multi-session mode: other sessions open (e.g. 20)")
    ap.add_argument("--animating", type=int, default=5, help="multi-session mode: of them animating (default: %(default)s)")
    ap.add_argument("--rounds", type=int, default=2, help="multi-session mode: open and close the sessions this many times "
                    "(server memory after each; default: %(default)s)")
    ap.add_argument("--nagle", action="store_true", help="keep Nagle's algorithm on the websockets (the old default, to compare)")
    ap.add_argument("--pymalloc", action="store_true",
                    help="the server with Python's own allocator (CAPTURABILITY_GUI_MALLOC=0: faster, memory not returned; to compare)")
    ap.add_argument("--discard-wait", type=float, default=45.0,
                    help="multi-session mode: wait for the server to discard closed sessions (default: %(default)s s)")
    args = ap.parse_args(argv)
    if not gh.chromium_available():
        print("bench/gui.py: /usr/bin/chromium is missing (make system-deps)", file=sys.stderr)
        return 2
    print(f"load average at start: {load_average()}")
    os.environ["CAPTURABILITY_GUI_TIMING"] = "1"  # the server stamps its redraw messages (a few bytes each)
    if args.nagle:
        os.environ["CAPTURABILITY_GUI_NAGLE"] = "1"
    if args.pymalloc:
        os.environ["CAPTURABILITY_GUI_MALLOC"] = "0"
    if args.sessions > 0:
        return multi_session(args)
    from playwright.sync_api import sync_playwright

    info: dict[str, Any] = {}
    with gh.gui_server(info=info) as url, sync_playwright() as pw:
        pid = int(info["pid"])
        browser = gh.launch(pw)
        ctx = browser.new_context(viewport={"width": 1600, "height": 1150})
        ctx.route("**/*", lambda r: r.continue_() if gh.is_loopback(r.request.url) else r.abort())
        page = ctx.new_page()
        page.set_default_navigation_timeout(180_000)  # a fresh server's first page loads its compiled kernels
        page.goto(url + "?preset=anthropomorphic&model=reaction_mass")
        gh.wait_ready(page)
        page.evaluate(JS_PROBE, ["region_inf", "com"])
        # a push, then a reset (both redraw the regions), so that the state stays bounded
        page.locator(".cap-push-mag input").fill("5")
        page.locator(".cap-push-mag input").press("Enter")
        measure_latency(page, ".cap-push", 2)  # warm up (every model kind once: their kernels load on first use)
        measure_latency(page, ".cap-reset", 1)
        measure_latency(page, ".cap-foot", 4)
        lat_push: list[float] = []
        lat_reset: list[float] = []
        legs: list[tuple[float, ...]] = []
        c0, w0, gc0 = cpu_seconds(pid), time.perf_counter(), len(info["output"])
        for _ in range(args.interactions):
            lat_push += measure_latency(page, ".cap-push", 1, legs=legs)
            lat_reset += measure_latency(page, ".cap-reset", 1, legs=legs)
        c1 = cpu_seconds(pid)
        lat_model = measure_latency(page, ".cap-foot", args.interactions, legs=legs)
        c2 = cpu_seconds(pid)
        allv = lat_push + lat_reset + lat_model
        load = load_average()
        print(f"interaction -> redrawn regions, from the click event in the page to the canvas repainted with the new "
              f"regions ({len(allv)} interactions: {len(lat_push)} pushes, {len(lat_reset)} resets, {len(lat_model)} model "
              f"switches; {'Nagle on (CAPTURABILITY_GUI_NAGLE=1)' if args.nagle else 'TCP_NODELAY'}; load average {load})")
        for name, xs in (("push", lat_push), ("reset", lat_reset), ("model switch", lat_model), ("all", allv)):
            print(f"  {name:13s} p50 {percentile(xs, 0.5):7.1f} ms   p95 {percentile(xs, 0.95):7.1f} ms   max {max(xs):7.1f} ms")
        p95 = percentile(allv, 0.95)
        print(f"  p95 / target (50 ms) = {p95 / 50:.2f}  ({'met' if p95 <= 50 else 'NOT met'})")
        cpu_pr = (c1 - c0) * 1000 / (2 * args.interactions)
        cpu_model = (c2 - c1) * 1000 / args.interactions
        print(f"  server CPU time per interaction (/proc): push/reset {cpu_pr:.1f} ms, model switch {cpu_model:.1f} ms")
        print_legs(legs)
        print("  " + gc_pauses(info["output"], gc0, time.perf_counter() - w0))
        base = measure_baseline(page, max(5, args.interactions // 2))
        b50 = percentile(base, 0.5)
        print(f"  baseline (trivial round trip: a refused parameter -> message shown, {len(base)}): p50 {b50:.1f} ms   "
              f"p95 {percentile(base, 0.95):.1f} ms;  push p50 / baseline p50 = {percentile(lat_push, 0.5) / b50:.2f}, "
              f"all p95 / baseline p95 = {p95 / percentile(base, 0.95):.2f}")

        # animation frame rate: the figures' unit set (omega0 = 1 1/s, slow enough to watch), automatic capture on,
        # so that the CoM keeps moving (it converges to the captured rest point) for the whole measurement
        page.goto(url + "?preset=paper_figures&model=reaction_mass")
        gh.wait_ready(page)
        page.locator(".cap-auto input").set_checked(True)
        page.evaluate(JS_PROBE, ["com"])
        page.locator(".cap-start button").click()
        page.wait_for_timeout(300)
        page.evaluate(JS_CLEAR)
        t_start = time.perf_counter()
        c0 = cpu_seconds(pid)
        page.wait_for_timeout(int(args.seconds * 1000))
        c1 = cpu_seconds(pid)
        r = page.evaluate("() => ({chg: window.__chg.com.slice(), paint: window.__paint.slice(), timing: window.__cap_timing.slice()})")
        page.locator(".cap-start button").click()
        wall = time.perf_counter() - t_start
        # a displayed frame: a repaint of the canvas after at least one new state (CoM) arrived since the last one
        shown: list[float] = []
        k = 0
        chg = sorted(r["chg"])
        for t in sorted(r["paint"]):
            if k < len(chg) and chg[k] <= t:
                shown.append(t)
                while k < len(chg) and chg[k] <= t:
                    k += 1
        span = (shown[-1] - shown[0]) / 1000 if len(shown) > 1 else float("nan")
        fps = (len(shown) - 1) / span if len(shown) > 1 else 0.0
        gaps = [b - a for a, b in zip(shown[:-1], shown[1:], strict=True)]
        print(f"animation: {len(chg)} state updates, {len(shown)} repaints showing a new state in {span:.2f} s "
              f"(wall {wall:.2f} s): {fps:.1f} frames/s"
              + (f", frame interval p50 {percentile(gaps, 0.5):.1f} ms p95 {percentile(gaps, 0.95):.1f} ms" if gaps else ""))
        fl = [(t["ts"][2] - t["ts"][1], t["recv"] - t["ts"][2], t["applied"] - t["recv"]) for t in r["timing"]]
        if fl:
            cols = list(zip(*fl, strict=True))
            print(f"  per frame (p50 / p95 ms): server draw {percentile(list(cols[0]), 0.5):.1f} / {percentile(list(cols[0]), 0.95):.1f}, "
                  f"built -> applied in the page {percentile(list(cols[1]), 0.5):.1f} / {percentile(list(cols[1]), 0.95):.1f}, "
                  f"applying {percentile(list(cols[2]), 0.5):.1f} / {percentile(list(cols[2]), 0.95):.1f}")
        print(f"  fps / target (30) = {fps / 30:.2f}  ({'met' if fps >= 30 else 'NOT met'});  server CPU "
              f"{(c1 - c0) / args.seconds * 100:.0f} % of a core, {(c1 - c0) * 1000 / max(1, len(r['timing'])):.1f} ms per frame sent "
              f"(load average {load_average()})")
        browser.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Helpers of the browser tests and the GUI benchmark: a server subprocess and headless Chromium.

The browser is always Debian's ``/usr/bin/chromium`` (installed by ``make system-deps``),
never a downloaded one, with networking features that could reach the internet switched off.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any
from urllib.parse import urlparse

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ROOT = Path(__file__).resolve().parents[1]

#: JavaScript: page (viewport) pixel of a data point (m) in the explorer's plot.
JS_DATA_TO_PAGE = """([x, y]) => {
  const m = Bokeh.documents[0].get_model_by_name('plot'); const v = Bokeh.index.find_one(m);
  const r = v.canvas_view.el.getBoundingClientRect();
  return [r.left + v.frame.x_scale.compute(x), r.top + v.frame.y_scale.compute(y)]; }"""
#: JavaScript: size of one pixel in data units (m) and the plot frame's clip rectangle on the page.
JS_FRAME = """() => {
  const m = Bokeh.documents[0].get_model_by_name('plot'); const v = Bokeh.index.find_one(m);
  const r = v.canvas_view.el.getBoundingClientRect(); const b = v.frame.bbox;
  const xr = m.x_range;
  return {x: r.left + b.left, y: r.top + b.top, width: b.width, height: b.height,
          m_per_px: (xr.end - xr.start) / b.width, canvas: {x: r.left, y: r.top, width: r.width, height: r.height}}; }"""
#: JavaScript: the data of a named ColumnDataSource.
JS_SOURCE = """(name) => { const s = Bokeh.documents[0].get_model_by_name(name); const d = {};
  const entries = (s.data instanceof Map) ? Array.from(s.data.entries()) : Object.entries(s.data);
  for (const [k, v] of entries) d[k] = Array.from(v, (e) => (e && e.length !== undefined && typeof e !== 'string') ? Array.from(e) : e);
  return d; }"""
#: JavaScript: count the changes of named sources (``window.__changes[name]``, ``window.__changed_at[name]``).
JS_WATCH = """(names) => { window.__changes = window.__changes || {}; window.__changed_at = window.__changed_at || {};
  for (const name of names) { const s = Bokeh.documents[0].get_model_by_name(name); window.__changes[name] = 0;
    const bump = () => { window.__changes[name] += 1; const t = performance.now();
      requestAnimationFrame(() => { window.__changed_at[name] = performance.now(); window.__changed_at_raw = t; }); };
    s.connect(s.properties.data.change, bump); s.connect(s.streaming, bump); s.connect(s.patching, bump); } }"""


def chromium_available() -> bool:
    return os.path.exists(CHROMIUM) and shutil.which(CHROMIUM) is not None


def require_browser() -> None:
    """Skip the calling test module unless Panel, Playwright and Debian's chromium are all there (call at import)."""
    import pytest

    pytest.importorskip("panel")
    pytest.importorskip("playwright")
    if not chromium_available():
        pytest.skip("Debian chromium (/usr/bin/chromium) is not installed: run `make system-deps`", allow_module_level=True)


def launch(pw: Any) -> Any:
    """Headless Debian Chromium through Playwright (never a downloaded browser)."""
    return pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS, headless=True)


def is_loopback(url: str) -> bool:
    if url.startswith(("data:", "blob:", "about:")):
        inner = url.split(":", 1)[1]
        return url.startswith(("data:", "about:")) or is_loopback(inner)
    host = urlparse(url).hostname or ""
    return host in ("127.0.0.1", "localhost", "::1")


@contextmanager
def gui_server(timeout: float = 60.0, info: dict[str, Any] | None = None) -> Iterator[str]:
    """Run ``capturability gui --no-browser --port 0`` in a subprocess; yield its URL (``info["pid"]``: its process id)."""
    exe = [sys.executable, "-m", "capturability.cli", "gui", "--no-browser", "--port", "0", "--host", "127.0.0.1"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(exe, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=str(ROOT), env=env)
    if info is not None:
        info["pid"] = proc.pid
    url = None
    lines: list[str] = []
    t0 = time.monotonic()
    try:
        assert proc.stdout is not None
        while time.monotonic() - t0 < timeout:
            line = proc.stdout.readline()
            if not line:
                if proc.poll() is not None:
                    break
                continue
            lines.append(line)
            m = re.search(r"running at (http://\S+)", line)
            if m:
                url = m.group(1)
                break
        if url is None:
            raise RuntimeError("the GUI server did not start:\n" + "".join(lines))
        # keep reading the server's output: a full pipe would block its log writes, and so the server
        # (``info["output"]``: its lines from now on)
        out_lines: list[str] = info.setdefault("output", []) if info is not None else []
        threading.Thread(target=lambda out=proc.stdout: [out_lines.append(ln) for ln in out], daemon=True).start()
        yield url
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def data_to_page(page: Any, x: float, y: float) -> tuple[float, float]:
    px, py = page.evaluate(JS_DATA_TO_PAGE, [x, y])
    return float(px), float(py)


def source(page: Any, name: str) -> dict[str, Any]:
    return dict(page.evaluate(JS_SOURCE, name))


def wait_ready(page: Any, timeout: float = 30_000) -> None:
    """Wait until the explorer's panel and plot are rendered."""
    page.locator("#region-count").wait_for(timeout=timeout)
    page.wait_for_function("() => window.Bokeh && Bokeh.documents.length > 0 && Bokeh.documents[0].get_model_by_name('plot') "
                           "&& Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('plot'))", timeout=timeout)


def rss_mb(pid: int) -> float:
    """Resident memory of a process (MB, from /proc)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


@contextmanager
def server_in_thread(check_unused_sessions_ms: int = 100, unused_session_lifetime_ms: int = 200) -> Iterator[Any]:
    """The explorer's server in this process (a thread with its own IO loop); yields the Bokeh server.

    In this process, a test can count the session objects that are still alive (``gc``, ``tracemalloc``).
    Short unused-session settings: a closed page's session is destroyed within about a second.
    """
    import asyncio

    from capturability.gui import server as gserver

    saved = os.environ.get("BOKEH_RESOURCES")
    box: dict[str, Any] = {}
    ready = threading.Event()

    def run() -> None:
        asyncio.set_event_loop(asyncio.new_event_loop())
        try:
            box["server"] = gserver.serve(port=0, open_browser=False, start=False, quiet=True,
                                          check_unused_sessions_ms=check_unused_sessions_ms,
                                          unused_session_lifetime_ms=unused_session_lifetime_ms)
        finally:
            ready.set()
        box["server"].io_loop.start()

    thread = threading.Thread(target=run, daemon=True, name="explorer-server")
    thread.start()
    assert ready.wait(120) and "server" in box, "the explorer's server did not start"
    srv = box["server"]
    try:
        yield srv
    finally:
        srv.io_loop.add_callback(lambda: (srv.stop(), srv.io_loop.stop()))
        thread.join(10)
        if saved is None:
            os.environ.pop("BOKEH_RESOURCES", None)
        else:
            os.environ["BOKEH_RESOURCES"] = saved


def wait_until(cond: Any, timeout: float = 30.0, step: float = 0.1) -> bool:
    """Poll ``cond()`` until it is true or ``timeout`` (s) passed; its last value."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if cond():
            return True
        time.sleep(step)
    return bool(cond())


def allocator_of(pid: int) -> str:
    """The allocator of Python objects in a process: ``PYTHONMALLOC`` from its environment, else ``pymalloc``."""
    env = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    found = [e.split(b"=", 1)[1].decode() for e in env if e.startswith(b"PYTHONMALLOC=")]
    return f"PYTHONMALLOC={found[-1]}" if found else "pymalloc (Python's default)"


class LightPage:
    """A page without a browser: a ``bokeh.client`` session of the explorer that receives every message.

    It speaks the Bokeh protocol over the websocket as a browser does (pulls the document, reports it
    ready, receives and applies every patch, sends property changes) but renders nothing: the load a
    remote user's browser puts on the server, without that browser's rendering on this machine.
    Its own IO loop runs in a thread; changes go through :meth:`call` (run on that loop).
    """

    def __init__(self, url: str, query: dict[str, str] | None = None, timeout: float = 180.0) -> None:
        import panel  # noqa: F401  (registers Panel's model classes for the client-side document)

        self.messages = 0
        self.acknowledge = True
        box: dict[str, Any] = {}
        ready = threading.Event()

        def run() -> None:  # the page's own thread and event loop (the caller may be running one: Playwright's)
            import asyncio

            from bokeh.client import pull_session

            asyncio.set_event_loop(asyncio.new_event_loop())
            try:
                box["session"] = pull_session(url=url, arguments=dict(query or {}))
            except BaseException as exc:
                box["error"] = exc
                return
            finally:
                ready.set()
            conn = box["session"]._connection

            async def pump() -> None:
                # bokeh.client's own loop (``loop_until_closed``) awaits itself once per message: after a few
                # hundred messages it ends in a RecursionError. The same steps, as a loop:
                while True:
                    msg = await conn._pop_message()
                    if msg is None:
                        return
                    if msg.msgtype == "PATCH-DOC":
                        box["session"]._handle_patch(msg)

            try:
                conn._loop.run_sync(pump)
            finally:  # the page's event loop, its resolver thread and sockets go with it (no loop left per page)
                conn._loop.close(all_fds=True)

        self._thread = threading.Thread(target=run, daemon=True, name="light-page")
        self._thread.start()
        if not ready.wait(timeout) or "session" not in box:
            raise RuntimeError(f"light page: no session from {url}") from box.get("error")
        self.session = box["session"]
        self.document = self.session.document
        frame = self.document.select_one({"name": "frame"})
        ack = self.document.select_one({"name": "ack"})

        def received(_attr: str, _old: Any, new: Any) -> None:
            # as the page's frame code does: read the message, acknowledge an animation frame once "drawn"
            self.messages += 1
            text = new["json"][0] if new.get("json") else ""
            seq = json.loads(text).get("seq") if text else None
            if seq is not None and ack is not None and self.acknowledge:
                ack.data = {"seq": [seq]}

        if frame is not None:
            self.call(lambda: frame.on_change("data", received))
        from bokeh.events import DocumentReady

        self.call(lambda: self.document.callbacks.send_event(DocumentReady()))  # as BokehJS does once the page is shown

    @property
    def id(self) -> str:
        return str(self.session.id)

    def call(self, fn: Any) -> None:
        """Run ``fn`` on this page's IO loop (thread-safe)."""
        self.session._connection._loop.add_callback(fn)

    def model(self, css_class: str) -> Any:
        """The document's model (a widget) with the CSS class ``css_class``."""
        found = [m for m in self.document.models if css_class in (getattr(m, "css_classes", None) or [])]
        if len(found) != 1:
            raise LookupError(f"{len(found)} models with the CSS class {css_class!r}")
        return found[0]

    def set(self, css_class: str, **props: Any) -> None:
        """Set properties of a widget, as a user's click on it would (sent to the server)."""
        m = self.model(css_class)
        self.call(lambda: [setattr(m, k, v) for k, v in props.items()])

    def close(self, timeout: float = 10.0) -> None:
        self.call(self.session.close)
        self._thread.join(timeout)

"""The explorer's sessions on a real Bokeh server (issue 8, item 9): closed sessions are destroyed and their objects
freed, queued input is coalesced.

The server runs in this process (a thread with its own IO loop), so that the test can count the session objects
that are still alive (``gc``); the pages are ``bokeh.client`` sessions (the Bokeh protocol over a websocket, as a
browser speaks it, without rendering). The server is started with short unused-session settings (100 ms / 200 ms)
so that a closed session is destroyed within about a second. No browser is needed.
"""

from __future__ import annotations

import gc
import json
import sys
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gui_helpers as gh  # noqa: E402

pytest.importorskip("panel")


from capturability.gui import app as gapp  # noqa: E402
from capturability.gui import server as gserver  # noqa: E402
from capturability.gui.engine import Explorer  # noqa: E402

pytestmark = pytest.mark.gui

QUERY = {"preset": "anthropomorphic", "model": "reaction_mass"}


@pytest.fixture(scope="module")
def server() -> Iterator[Any]:
    with gh.server_in_thread(check_unused_sessions_ms=100, unused_session_lifetime_ms=200) as srv:
        yield srv


def url_of(srv: Any) -> str:
    return f"http://127.0.0.1:{srv.port}/{gserver.APP_PATH}"


def alive(cls: type) -> list[Any]:
    gc.collect()
    return [o for o in gc.get_objects() if type(o) is cls]


wait_until = gh.wait_until


def on_server(srv: Any, fn: Callable[[], Any], timeout: float = 30.0) -> Any:
    """Run ``fn`` on the server's IO loop (where its sessions live) and return its result."""
    done = threading.Event()
    out: dict[str, Any] = {}

    def call() -> None:
        try:
            out["value"] = fn()
        except BaseException as exc:  # re-raised in the test's thread
            out["error"] = exc
        finally:
            done.set()

    srv.io_loop.add_callback(call)
    assert done.wait(timeout), "the server's IO loop did not run the call"
    if "error" in out:
        raise out["error"]
    return out.get("value")


def test_closed_sessions_are_destroyed_and_release_their_objects(server: Any) -> None:
    before_apps, before_explorers = len(alive(gapp.ExplorerApp)), len(alive(Explorer))
    sessions = [gh.LightPage(url_of(server), QUERY) for _ in range(3)]
    assert wait_until(lambda: len(server.get_sessions()) >= 3)
    apps = alive(gapp.ExplorerApp)
    assert len(apps) == before_apps + 3 and len(alive(Explorer)) == before_explorers + 3
    # one of them animates when it closes (its periodic callback must stop with it)
    app = next(a for a in apps if a.doc.session_context.id == sessions[-1].id)
    sessions[-1].set("cap-start", active=True)  # the page's Start button
    assert wait_until(lambda: app.frames > 2), "the animation did not run"
    assert app in gapp.BUDGET.running
    assert wait_until(lambda: sessions[-1].messages > 2), "the page received no animation frames"
    apps.clear()
    app = None  # the test keeps no reference to a session's objects
    for s in sessions:
        s.close()
    sessions.clear()
    s = None
    # 100 ms checks, 200 ms lifetime: destroyed within a second or two (Bokeh's defaults would take 15-32 s)
    assert wait_until(lambda: len(server.get_sessions()) == 0, timeout=8), "closed sessions were not destroyed"
    assert wait_until(lambda: len(alive(gapp.ExplorerApp)) == before_apps), \
        f"{len(alive(gapp.ExplorerApp)) - before_apps} explorer sessions still alive after their pages closed"
    assert len(alive(Explorer)) == before_explorers
    assert len(gapp.BUDGET.running) == 0
    import panel as pn

    assert len(pn.state._views) == 0  # Panel's own per-session registry is emptied too


def test_queued_pushes_are_coalesced_into_one_redraw_with_every_push_applied(server: Any) -> None:
    """Ten pushes that arrive before the server's next tick: all applied (eq. 8: the ICP moves by 10 J / (m omega0)),
    one redraw (the latest state wins), which reaches the page as one message."""
    page = gh.LightPage(url_of(server), QUERY)
    shown: list[float] = []

    def received(_attr: str, _old: Any, new: Any) -> None:
        src = json.loads(new["json"][0]).get("src", {}) if new["json"] and new["json"][0] else {}
        if "icp" in src:
            shown.append(float(src["icp"]["x"][0]))

    page.document.select_one({"name": "frame"}).on_change("data", received)
    try:
        assert wait_until(lambda: len(alive(gapp.ExplorerApp)) >= 1)
        app = next(a for a in alive(gapp.ExplorerApp) if a.doc is not None and a.doc.session_context.id == page.id)
        model = app.ex.model
        icp0 = on_server(server, lambda: app.ex.icp().copy())
        redraws0 = on_server(server, lambda: app.redraws)

        def burst() -> None:
            for _ in range(10):
                app._do(lambda: app.ex.push(0.0, 5.0))

        on_server(server, burst)
        assert wait_until(lambda: app._pending is None and app.redraws > redraws0)
        time.sleep(0.3)
        assert app.redraws - redraws0 == 1
        icp1 = on_server(server, lambda: app.ex.icp().copy())
        expected = 10 * 5.0 / (model.mass_value * model.omega0)  # ICP shift of a velocity step Δv = J / m (eq. 8)
        assert icp1[0] - icp0[0] == pytest.approx(expected, rel=1e-9)
        assert icp1[1] == pytest.approx(icp0[1], abs=1e-12)
        # the page received one redraw message, with the ICP after the whole burst
        assert wait_until(lambda: len(shown) >= 1, timeout=10)
        time.sleep(0.3)
        assert shown == [pytest.approx(icp1[0], abs=1e-12)]
    finally:
        page.close()


def test_a_page_that_does_not_draw_its_frames_gets_no_more_of_them(server: Any) -> None:
    """Stale frames are dropped: a page that has not acknowledged (drawn) its last ``MAX_IN_FLIGHT`` animation frames
    gets no new one until it does (or ``ACK_TIMEOUT_S`` passed), while a page that draws them keeps animating."""
    slow, fast = gh.LightPage(url_of(server), QUERY), gh.LightPage(url_of(server), QUERY)
    try:
        slow.acknowledge = False
        m_slow, m_fast = slow.messages, fast.messages
        for page in (slow, fast):
            page.set("cap-start", active=True)
        seconds = 2.5
        time.sleep(seconds)
        for page in (slow, fast):
            page.set("cap-start", active=False)
        n_slow, n_fast = slow.messages - m_slow, fast.messages - m_fast
        app = next(a for a in alive(gapp.ExplorerApp) if a.doc is not None and a.doc.session_context.id == slow.id)
        # in flight at most MAX_IN_FLIGHT, then one frame per ACK_TIMEOUT_S (and the pause redraw)
        assert n_slow <= gapp.MAX_IN_FLIGHT + seconds / gapp.ACK_TIMEOUT_S + 2, n_slow
        assert app.skipped_frames > 0
        assert n_fast > 2 * n_slow, (n_fast, n_slow)
    finally:
        slow.close()
        fast.close()

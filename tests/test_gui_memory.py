"""The server's memory after sessions close (issue 8, item 9): everything a session allocated is freed.

The server runs in this process (``gui_helpers.server_in_thread``, 100 ms / 200 ms unused-session settings), the
pages are ``bokeh.client`` sessions (``gui_helpers.LightPage``), one of them animating (automatic capture) and one
pushed, as in bench/gui.py. After a warm-up round (first imports, compiled kernels, Bokeh's and Panel's one-time
caches), ``tracemalloc`` traces every Python allocation; then three rounds of sessions are opened, used and closed.
After each round, once the server destroyed the sessions, the traced memory must be back within
``TRACED_BOUND`` of the baseline, and there must be no more of our session objects (``ExplorerApp``, ``Explorer``)
and no more Bokeh ``Document`` or ``Model`` objects than before (but one document that the process creates
once, during its first sessions). One session with its document traces about
3.5 MB (measured: 73 MB for 20 sessions), so a single session kept alive exceeds the bound: the second test
keeps one deliberately and checks that it is caught.

What this cannot see is the allocator: freed memory that the process keeps (Python's arenas, the C heap); for
that, bench/gui.py prints the server's resident memory before, with and after the sessions (``--pymalloc``
compares Python's allocator with the command line's default ``PYTHONMALLOC=malloc``, see
``capturability.gui.server``), and the last two tests check that setting.
"""

from __future__ import annotations

import gc
import logging
import os
import subprocess
import sys
import time
import tracemalloc
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gui_helpers as gh  # noqa: E402

pytest.importorskip("panel")

from bokeh.document import Document  # noqa: E402
from bokeh.events import ButtonClick  # noqa: E402
from bokeh.model import Model  # noqa: E402

from capturability.gui import app as gapp  # noqa: E402
from capturability.gui import server as gserver  # noqa: E402
from capturability.gui.engine import Explorer  # noqa: E402

# pytest records every warning a test emits, with the objects of its message: Panel 1.9 warns
# (PendingDeprecationWarning, "Widget.name is deprecated") for every widget of every session, and those records
# (measured: +75 kB traced per round of 3 sessions, none of it the server's) would count as the server's memory
pytestmark = [pytest.mark.gui, pytest.mark.filterwarnings("ignore")]

QUERY = {"preset": "anthropomorphic", "model": "reaction_mass"}
PAGES = 3  # per round
ROUNDS = 3
#: Traced Python memory (bytes) allowed above the baseline after a round's sessions were destroyed: interpreter
#: and library caches that fill on first use (``abc`` caches, Param's and Bokeh's lookups: measured +0.15 MB after
#: the first 20 sessions, +2 kB after the next 20), well below one session's ~3.5 MB.
TRACED_BOUND = 1_000_000
MODEL_SLACK = 5


@pytest.fixture(scope="module")
def server() -> Iterator[Any]:
    # Panel's loggers are at DEBUG: with propagation on, pytest's log capture keeps every record of every
    # session ("received bokeh event ...") and the objects its arguments refer to, which is the harness's memory,
    # not the server's; the server's own handlers still see everything
    loggers = [logging.getLogger(name) for name in ("panel", "bokeh")]
    saved = [lg.propagate for lg in loggers]
    for lg in loggers:
        lg.propagate = False
    try:
        with gh.server_in_thread(check_unused_sessions_ms=100, unused_session_lifetime_ms=200) as srv:
            yield srv
    finally:
        for lg, p in zip(loggers, saved, strict=True):
            lg.propagate = p


def url_of(srv: Any) -> str:
    return f"http://127.0.0.1:{srv.port}/{gserver.APP_PATH}"


def census() -> Counter[str]:
    """Live objects of the kinds a session owns (after a full collection)."""
    gc.collect()
    out: Counter[str] = Counter()
    for o in gc.get_objects():
        if isinstance(o, gapp.ExplorerApp):
            out["ExplorerApp"] += 1
        elif isinstance(o, Explorer):
            out["Explorer"] += 1
        elif isinstance(o, Document):
            out["Document"] += 1
        elif isinstance(o, Model):
            out["Model"] += 1
    return out


#: Not the server's: the log records that pytest keeps of every session's log lines ("Session ... destroyed").
HARNESS = [tracemalloc.Filter(False, "*/logging/__init__.py"), tracemalloc.Filter(False, "*/_pytest/*"),
           tracemalloc.Filter(False, tracemalloc.__file__)]


def traced() -> int:
    """Python memory traced now (bytes), without pytest's log capture."""
    snap = tracemalloc.take_snapshot().filter_traces(HARNESS)
    return sum(st.size for st in snap.statistics("filename"))


def settled(srv: Any, before: Counter[str]) -> bool:
    return len(srv.get_sessions()) == 0 and census()["ExplorerApp"] <= before["ExplorerApp"]


def one_round(srv: Any, kept: list[Any] | None = None) -> int:
    """Open ``PAGES`` sessions, animate one and push another, close them all; the number of server sessions seen."""
    pages = [gh.LightPage(url_of(srv), QUERY) for _ in range(PAGES)]
    assert gh.wait_until(lambda: len(srv.get_sessions()) >= PAGES)
    pages[0].set("cap-auto", active=True)
    pages[0].set("cap-start", active=True)
    push = pages[1].model("cap-push")
    pages[1].call(lambda: pages[1].document.callbacks.send_event(ButtonClick(push)))  # the page's Push button
    assert gh.wait_until(lambda: pages[0].messages > 5), "the animation did not run"
    seen = len(srv.get_sessions())
    if kept is not None:  # the deliberate leak: a reference to one session's app (and so its document)
        kept.extend(a for a in gc.get_objects() if isinstance(a, gapp.ExplorerApp) and a.doc is not None
                    and a.doc.session_context is not None and a.doc.session_context.id == pages[0].id)
    for p in pages:
        p.close()
    pages.clear()
    return seen


def measure(srv: Any, kept: list[Any] | None = None) -> list[tuple[int, Counter[str]]]:
    """Warm up, then ``ROUNDS`` rounds: (traced bytes above the baseline, object counts above it) after each."""
    one_round(srv)
    empty: Counter[str] = Counter()
    assert gh.wait_until(lambda: settled(srv, empty), timeout=30), \
        f"{census()['ExplorerApp']} explorer sessions alive after the warm-up round's pages closed"
    gapp.release_memory()
    started = not tracemalloc.is_tracing()
    if started:
        tracemalloc.start(1)
    try:
        before = census()
        base = traced()
        out = []
        for _ in range(ROUNDS):
            assert one_round(srv, kept if not out else None) == PAGES
            limit = Counter({"ExplorerApp": before["ExplorerApp"] + (1 if kept else 0)})
            assert gh.wait_until(lambda lim=limit: settled(srv, lim), timeout=30), "closed sessions were not destroyed"
            time.sleep(0.3)  # the server's last messages to the closed pages
            gapp.release_memory()
            now = census()
            out.append((traced() - base, Counter({k: now[k] - before[k] for k in now})))
        return out
    finally:
        if started:
            tracemalloc.stop()


def test_memory_of_closed_sessions_returns_to_the_baseline(server: Any) -> None:
    rounds = measure(server)
    for i, (traced, extra) in enumerate(rounds, 1):
        assert traced <= TRACED_BOUND, f"round {i}: {traced / 1e6:.2f} MB traced above the baseline ({extra})"
        for kind in ("ExplorerApp", "Explorer"):
            assert extra[kind] <= 0, f"round {i}: {extra[kind]} more {kind} objects than before the sessions"
        # at most one Document that the process creates once, during its first sessions (seen now and then after
        # the warm-up round), and a few models in passing (counted while being replaced: seen +2); never a page's
        # (a page is more than a hundred models, see the next test)
        assert extra["Document"] <= 1 and extra["Model"] <= MODEL_SLACK, f"round {i}: {extra}"
    # no growth from round to round either (a leak of a few kB per session would show here)
    assert rounds[-1][0] - rounds[0][0] <= TRACED_BOUND / 10, [r[0] for r in rounds]


def test_a_session_kept_alive_is_caught(server: Any) -> None:
    """The check can fail: with one session's app kept (as a module-level cache of sessions would), the traced
    memory stays above the bound and the app, its explorer, its document and its models are counted."""
    kept: list[Any] = []
    rounds = measure(server, kept)
    assert len(kept) == 1
    traced, extra = rounds[-1]
    assert traced > TRACED_BOUND, f"only {traced / 1e6:.2f} MB traced with a session kept"
    assert extra["ExplorerApp"] == 1 and extra["Explorer"] == 1 and extra["Document"] >= 1
    assert extra["Model"] >= 100 > MODEL_SLACK, extra  # a page is more than a hundred Bokeh models
    kept.clear()


def test_command_line_server_restarts_with_the_system_allocator() -> None:
    """``capturability gui`` restarts itself once with ``PYTHONMALLOC=malloc`` (same process) by default; not with
    ``CAPTURABILITY_GUI_MALLOC=0``, not when ``PYTHONMALLOC`` is set, and never inside another program."""
    on: dict[str, str] = {}
    assert not gserver.system_allocator(on, command_line=False)  # this test process
    assert gserver.system_allocator(on, platform="linux", command_line=True)  # the default: the C heap
    assert gserver.system_allocator({"CAPTURABILITY_GUI_MALLOC": "1"}, platform="linux", command_line=True)
    assert not gserver.system_allocator({"CAPTURABILITY_GUI_MALLOC": "0"}, platform="linux", command_line=True)
    assert not gserver.system_allocator(on, platform="darwin", command_line=True)
    assert not gserver.system_allocator({**on, "PYTHONMALLOC": "pymalloc"}, platform="linux", command_line=True)
    if sys.platform != "linux":
        pytest.skip("the restart is for glibc's malloc_trim (Linux)")
    for extra, expected in ((on, "PYTHONMALLOC=malloc"), ({"CAPTURABILITY_GUI_MALLOC": "0"}, "pymalloc")):
        saved = {k: os.environ.get(k) for k in ("CAPTURABILITY_GUI_MALLOC", "PYTHONMALLOC")}
        for k in saved:
            os.environ.pop(k, None)
        os.environ.update(extra)
        info: dict[str, Any] = {}
        try:
            with gh.gui_server(info=info):
                assert gh.allocator_of(int(info["pid"])).startswith(expected)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def test_the_restart_keeps_the_command() -> None:
    """The restarted process runs the same command line (arguments and all) and prints its URL once."""
    exe = [sys.executable, "-m", "capturability.cli", "gui", "--no-browser", "--port", "0", "--json"]
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONMALLOC", "CAPTURABILITY_GUI_MALLOC")}
    proc = subprocess.Popen(exe, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith('{"url": "http://127.0.0.1:'), line
        cmdline = Path(f"/proc/{proc.pid}/cmdline").read_bytes().split(b"\0")
        assert [c.decode() for c in cmdline if c][1:] == exe[1:]
        assert gh.allocator_of(proc.pid) == "PYTHONMALLOC=malloc"
    finally:
        proc.terminate()
        proc.wait(10)

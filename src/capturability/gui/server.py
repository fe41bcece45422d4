"""Serving the explorer: a Bokeh server (through Panel) with every resource served locally.

All JavaScript and CSS (BokehJS, Panel's bundle and stylesheets) come from the server itself
(``BOKEH_RESOURCES=server``: Panel's ``/static/extensions/panel/...`` routes), so the page
works without internet access and makes no request to any other host.

Panel's *inline* mode is deliberately not used: Panel switches its global resource mode
to render each page (``panel.io.resources.set_resource_mode``) and, while it is
``"inline"``, a component built for another session at the same moment takes its
stylesheet URLs from the CDN (``use_cdn()`` is true for every mode but ``"server"``);
under concurrent page loads about half of the pages then asked a CDN for their CSS.
With ``"server"`` everywhere there is no other mode to race with.

Panel's ``Location`` is off too (``location=False``): it parses the page's URL itself
(integers without a size bound: a 5000-digit value was an HTTP 500). The explorer reads
the query through :meth:`Explorer.from_query` (bounded, typed errors) and keeps the
address bar up to date in the browser.

Every websocket is switched to ``TCP_NODELAY`` (:func:`no_delay`). Tornado leaves Nagle's algorithm on
for a websocket once its HTTP upgrade is done, and Bokeh sends each message as several websocket
frames (header, metadata, content): with Nagle on, the frames after the first wait for the
browser's acknowledgement of the first, which a delayed ACK holds back for up to 40 ms on Linux.
``CAPTURABILITY_GUI_NAGLE=1`` keeps Nagle on (for bench/gui.py's comparison).

Memory after sessions close (measured, 20 sessions of which 5 animate, bench/gui.py): every object of a
closed session is freed (``tests/test_gui_memory.py``), but with Python's own allocator (pymalloc) the freed
memory stays in the process: a session allocates some 3.5 MB of small Python objects (Bokeh models, properties,
messages), which fill 1 MiB arenas that go back to the system only when *every* object in them is freed, and a
few hundred long-lived objects allocated meanwhile (interpreter and library caches, ``abc`` caches, timers) sit
in many of them: 3,300-3,900 empty 16 KiB pools (54-64 MB) stayed in 53-64 partly used arenas, and the resident
memory 50-60 MB above its level before the sessions, creeping up by a few MB per round (idle machine:
263 -> 333 MB open -> 320 after close; round 2: 332 -> 327). So the command line's server starts itself again
once with ``PYTHONMALLOC=malloc`` (:func:`system_allocator`): Python's objects then live in the C heap, which
:func:`capturability.gui.app.release_memory` trims page by page after sessions close (idle machine: 267 -> 351 MB
open -> 275 after close; round 2: 353 -> 276). It costs some speed (idle, one browser session with 19 others
open, 5 animating: p95 66.6 ms instead of 50.5 ms, target 100; 68 % instead of 58 % of a core for the
animations), so ``CAPTURABILITY_GUI_MALLOC=0`` keeps pymalloc. An allocator the user chose (``PYTHONMALLOC``
set) is kept.
"""

from __future__ import annotations

import os
import sys
from typing import Any

__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "free_port", "no_delay", "serve", "system_allocator", "url_for"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 5006
APP_PATH = "explorer"


def free_port(host: str = DEFAULT_HOST) -> int:
    """A TCP port that is free on ``host`` right now."""
    import socket

    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def url_for(host: str, port: int) -> str:
    """The explorer's URL for a server listening on ``host:port``."""
    shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
    if ":" in shown and not shown.startswith("["):
        shown = f"[{shown}]"
    return f"http://{shown}:{port}/{APP_PATH}"


def no_delay(server: Any) -> None:
    """Set ``TCP_NODELAY`` on every websocket the Bokeh ``server`` accepts from now on (see the module docstring)."""
    tornado_app = server._tornado
    opened = tornado_app.new_connection

    def new_connection(protocol: Any, socket: Any, *args: Any, **kwargs: Any) -> Any:
        try:
            socket.set_nodelay(True)
        except Exception:  # the socket closed meanwhile: nothing to speed up
            pass
        return opened(protocol, socket, *args, **kwargs)

    tornado_app.new_connection = new_connection


def _command_line_process() -> bool:
    """Whether this process is the ``capturability`` command line (``python -m capturability.cli`` or the script)."""
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    if spec is not None and getattr(spec, "name", None) == "capturability.cli":
        return True
    return os.path.basename(str(getattr(main, "__file__", "") or "")) == "capturability"


def system_allocator(environ: Any = None, *, platform: str | None = None, command_line: bool | None = None) -> bool:
    """Whether the server process should start again with ``PYTHONMALLOC=malloc`` (see the module docstring).

    True for the command line's server on Linux (glibc: freed heap pages go back to the system with
    ``malloc_trim``) unless ``CAPTURABILITY_GUI_MALLOC=0`` or ``PYTHONMALLOC`` is set already (by the user,
    or by the restart itself). Never for a server started inside another program (tests).
    """
    env = os.environ if environ is None else environ
    if (platform or sys.platform) != "linux" or "PYTHONMALLOC" in env or env.get("CAPTURABILITY_GUI_MALLOC", "1") == "0":
        return False
    return _command_line_process() if command_line is None else command_line


def _restart_with_system_allocator() -> None:
    """Replace this process by the same command with ``PYTHONMALLOC=malloc`` (same process id, arguments, environment)."""
    argv = list(getattr(sys, "orig_argv", []) or [])
    if not argv:
        return
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execve(sys.executable, [sys.executable, *argv[1:]], dict(os.environ, PYTHONMALLOC="malloc"))
    except OSError as exc:  # cannot start again (no executable?): serve with Python's allocator
        print(f"capturability gui: could not restart with PYTHONMALLOC=malloc ({exc}); serving anyway", file=sys.stderr)


def _report_gc_pauses(min_ms: float = 2.0) -> None:
    """Timing mode: print every garbage collection of the server that takes ``min_ms`` or more (bench/gui.py)."""
    import gc
    import time

    started: dict[str, float] = {}

    def on_gc(phase: str, info: dict[str, Any]) -> None:
        if phase == "start":
            started["t"] = time.perf_counter()
        elif "t" in started:
            ms = (time.perf_counter() - started.pop("t")) * 1000.0
            if ms >= min_ms:
                print(f"capturability-timing gc generation={info.get('generation')} ms={ms:.1f} "
                      f"collected={info.get('collected')}", flush=True)

    gc.callbacks.append(on_gc)


def _configure() -> Any:
    os.environ["BOKEH_RESOURCES"] = "server"
    import panel as pn

    cfg: Any = pn.config
    cfg.inline = False
    pn.extension(notifications=False)
    return pn


def serve(port: int = DEFAULT_PORT, host: str = DEFAULT_HOST, open_browser: bool = True, *,
          start: bool = True, num_procs: int = 1, quiet: bool = False, check_unused_sessions_ms: int = 5000,
          unused_session_lifetime_ms: int = 30000) -> Any:
    """Start the explorer's server and print its URL.

    Parameters
    ----------
    port : int
        TCP port (0 picks a free one).
    host : str
        Interface to listen on (default loopback only).
    open_browser : bool
        Open the URL in the default web browser.
    start : bool
        Block and run the server's event loop (``False`` returns the started server, for tests).
    num_procs : int
        Worker processes (1: sessions share one process, each with its own state).
    quiet : bool
        Do not print the URL.
    check_unused_sessions_ms, unused_session_lifetime_ms : int
        How often the server looks for sessions whose page is gone (ms), and how long such a session is
        kept for a reconnect before it is destroyed and its memory released (ms).

    Returns
    -------
    The Bokeh server object (when ``start`` is false, or after it stops).
    """
    if not isinstance(port, int) or isinstance(port, bool) or not 0 <= port <= 65535:
        raise ValueError(f"port must be an integer in 0..65535 (got {port!r})")
    if not isinstance(host, str) or not host:
        raise ValueError(f"host must be a host name or address (got {host!r})")
    if system_allocator():
        _restart_with_system_allocator()
    pn = _configure()
    from .app import create_app

    if port == 0:
        port = free_port(host)
    origins = [f"{h}:{port}" for h in ("127.0.0.1", "localhost", host)]
    server = pn.serve({APP_PATH: create_app}, port=port, address=host, show=False, start=False,
                      websocket_origin=origins, title="capturability explorer", num_procs=num_procs, verbose=False, location=False,
                      check_unused_sessions_milliseconds=check_unused_sessions_ms,
                      unused_session_lifetime_milliseconds=unused_session_lifetime_ms)
    if os.environ.get("CAPTURABILITY_GUI_TIMING", "") == "1":
        _report_gc_pauses()
    if os.environ.get("CAPTURABILITY_GUI_NAGLE", "") != "1":
        no_delay(server)
    url = url_for(host, port)
    if not quiet:
        print(f"capturability explorer running at {url}", flush=True)
        print("press Ctrl-C to stop", file=sys.stderr, flush=True)
    if open_browser:
        import webbrowser

        server.io_loop.add_callback(lambda: webbrowser.open_new_tab(url))
    if start:
        server.start()
        try:
            server.io_loop.start()
        except KeyboardInterrupt:
            pass
        finally:
            server.stop()
        return server
    server.start()
    return server

"""``capturability gui``: the interactive capture-region explorer in the browser."""

from __future__ import annotations

import argparse


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("gui", help="interactive capture-region explorer in the browser (Panel/Bokeh server)",
                       description="Start the capture-region explorer (the paper's GUI, Multimedia Extension 1, and more) "
                                   "on a local Bokeh server and print its URL. No internet access is needed.")
    p.add_argument("--port", type=int, default=5006, help="TCP port, 0 for any free port (default: %(default)s)")
    p.add_argument("--host", default="127.0.0.1", help="address to listen on (default: %(default)s, loopback only)")
    p.add_argument("--no-browser", action="store_true", help="do not open a web browser")
    p.add_argument("--json", action="store_true", help="print the URL as JSON ({\"url\": ...}) instead of text")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not 0 <= args.port <= 65535:
        raise ValueError(f"--port must be in 0..65535 (got {args.port})")
    from ..gui.server import serve

    if args.json:
        import json

        server = serve(port=args.port, host=args.host, open_browser=not args.no_browser, start=False, quiet=True)
        from ..gui.server import url_for

        print(json.dumps({"url": url_for(args.host, server.port)}), flush=True)
        try:
            server.io_loop.start()
        except KeyboardInterrupt:
            pass
        return 0
    serve(port=args.port, host=args.host, open_browser=not args.no_browser)
    return 0

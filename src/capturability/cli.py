"""Command-line interface: ``capturability <subcommand> [options]``.

Each subcommand lives in :mod:`capturability.commands` as a module with
``add_parser(subparsers)``; every one offers ``--help`` and ``--json`` and exits with
status 2 and a one-line message on bad input.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from collections.abc import Sequence

from .errors import CapturabilityError

SUBCOMMANDS = ("limits", "regions", "simulate", "figures", "experiments", "gui")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="capturability",
        description="N-step capturability of legged gait models (Koolen et al., IJRR 2012, Part 1).")
    sub = parser.add_subparsers(dest="command", metavar="SUBCOMMAND", required=True)
    for name in SUBCOMMANDS:
        modname = f"capturability.commands.{name}"
        if importlib.util.find_spec(modname) is None:
            continue
        importlib.import_module(modname).add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (CapturabilityError, ValueError, TypeError, OSError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"capturability {args.command}: error: {msg}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

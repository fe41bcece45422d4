"""``capturability regions``: N-step capture regions of one state as GeoJSON, margins, optional PNG.

The state comes from flags (``--com X Y --com-velocity VX VY [--ankle X Y] [--foot-yaw RAD]
[--time-since-step S] [--lunge available|used]``) or from a JSON file (``--state FILE``,
the format of :meth:`capturability.State.to_dict`). Units are SI (m, m/s, rad, s) with the
``anthropomorphic`` preset and units of z0 with ``paper_figures``.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from ..errors import InvalidParameterError
from ..state import Lunge, State
from ._common import add_model_args, base_model, variant

LABELS = {"point_foot": "point foot", "finite_foot": "finite foot", "reaction_mass": "foot + reaction mass",
          "reaction_mass_point_foot": "reaction mass, point foot"}


def add_state_args(p: argparse.ArgumentParser) -> None:
    """State flags shared by ``regions`` and ``simulate``."""
    g = p.add_argument_group("state (SI units; units of z0 with --preset paper_figures)")
    g.add_argument("--state", metavar="FILE.json", help="state as JSON (State.to_dict format); excludes the flags below")
    g.add_argument("--com", nargs=2, type=float, metavar=("X", "Y"), help="horizontal CoM position (m)")
    g.add_argument("--com-velocity", nargs=2, type=float, metavar=("VX", "VY"), help="CoM velocity (m/s)")
    g.add_argument("--ankle", nargs=2, type=float, metavar=("X", "Y"), default=None, help="stance ankle (m), default 0 0")
    g.add_argument("--foot-yaw", type=float, default=None, help="stance foot yaw (rad), default 0")
    g.add_argument("--time-since-step", type=float, default=None, help="time since the stance foot was placed (s), default 0")
    g.add_argument("--lunge", choices=("available", "used"), default=None, help="reaction-mass lunge status (default available)")


def state_from_args(args: argparse.Namespace) -> State:
    """A :class:`State` from ``--state FILE`` or from the flags; typed errors on bad input."""
    flags = {"com": args.com, "com_velocity": args.com_velocity, "ankle": args.ankle, "foot_yaw": args.foot_yaw,
             "time_since_step": args.time_since_step, "lunge": args.lunge}
    if args.state is not None:
        given = [k for k, v in flags.items() if v is not None]
        if given:
            raise InvalidParameterError("state", f"--state excludes the state flags (also got --{given[0].replace('_', '-')})")
        try:
            data = json.loads(Path(args.state).read_text())
        except json.JSONDecodeError as exc:
            raise InvalidParameterError("state", f"--state {args.state}: not valid JSON ({exc.msg}, line {exc.lineno})") from exc
        return State.from_dict(data)
    if args.com is None or args.com_velocity is None:
        raise InvalidParameterError("com", "give the state with --com X Y and --com-velocity VX VY, or --state FILE.json")
    kw: dict[str, Any] = {"com": args.com, "com_velocity": args.com_velocity}
    if args.ankle is not None:
        kw["ankle"] = args.ankle
    if args.foot_yaw is not None:
        kw["foot_yaw"] = args.foot_yaw
    if args.time_since_step is not None:
        kw["time_since_step"] = args.time_since_step
    if args.lunge is not None:
        kw["lunge"] = Lunge(args.lunge)
    return State(**kw)


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("regions", help="N-step capture regions of a state (GeoJSON), margins, optional PNG",
                       description="Compute the N-step capture regions (N = 1 ... n_max and infinity) of one state "
                                   "and print their capturability margins (areas, Sec. 8). --json prints a GeoJSON "
                                   "FeatureCollection with one feature per N (property 'margin').")
    add_model_args(p, allow_all=False)
    add_state_args(p)
    p.add_argument("--n-max", type=int, default=4, help="largest finite N (default: %(default)s)")
    p.add_argument("--chord-tol", type=float, default=None, help="chord tolerance of the output polygons (m)")
    p.add_argument("--geojson", metavar="PATH", help="also write the GeoJSON FeatureCollection to PATH")
    p.add_argument("--png", metavar="PATH", help="draw the regions (as Figures 6, 8, 11) into a PNG")
    p.add_argument("--json", action="store_true", help="print the GeoJSON FeatureCollection (machine-readable)")
    p.set_defaults(func=run)


def feature_collection(regions: Any, length_unit: str = "m") -> dict[str, Any]:
    """GeoJSON of the regions with the model, state, margins and steps to capture as foreign members."""
    fc = dict(regions.to_geojson())
    n = regions.steps_to_capture
    fc["model"] = regions.model.to_dict()
    fc["state"] = regions.state.to_dict()
    fc["steps_to_capture"] = None if n is None else ("inf" if n == math.inf else int(n))
    fc["margins"] = {("inf" if math.isinf(k) else str(int(k))): float(regions.margin(k)) for k in regions.n_values}
    fc["unit"] = {"length": length_unit, "area": f"{length_unit}^2"}
    return fc


def run(args: argparse.Namespace) -> int:
    if args.n_max < 1:
        raise InvalidParameterError("n_max", f"--n-max must be >= 1 (got {args.n_max})")
    model = variant(base_model(args), args.model)
    state = state_from_args(args)
    regions = model.capture_regions(state, n_max=args.n_max, chord_tol=args.chord_tol)
    fc = feature_collection(regions, "m" if args.preset == "anthropomorphic" else "z0")
    if args.geojson:
        Path(args.geojson).write_text(json.dumps(fc, indent=1))
    if args.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..plotting import plot_regions

        fig, ax = plt.subplots(figsize=(10.0, 6.8), layout="constrained")
        plot_regions(regions, ax=ax, legend_loc="outside", unit="m" if args.preset == "anthropomorphic" else "z0")
        fig.savefig(args.png, dpi=120)
        plt.close(fig)
    if args.json:
        print(json.dumps(fc, indent=1))
        return 0
    unit = "m^2" if args.preset == "anthropomorphic" else "z0^2"
    n = fc["steps_to_capture"]
    print(f"N-step capture regions, {LABELS[model.name]} ({args.preset} parameters)")
    print(f"ICP = ({regions.icp[0]:.4f}, {regions.icp[1]:.4f}); steps to capture: "
          f"{'not capturable' if n is None else n}")
    print(f"{'N':>5s}  {'margin (' + unit + ')':>16s}")
    for k in regions.n_values:
        print(f"{'inf' if math.isinf(k) else int(k):>5}  {regions.margin(k):16.6f}")
    for path, what in ((args.geojson, "GeoJSON"), (args.png, "PNG")):
        if path:
            print(f"wrote {what}: {path}")
    return 0

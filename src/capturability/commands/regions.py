"""``capturability regions``: N-step capture regions of one state as GeoJSON, margins, optional PNG.

The state comes from flags (``--com X Y --com-velocity VX VY [--ankle X Y] [--foot-yaw RAD]
[--time-since-step S] [--lunge available|used]``) or from a JSON file (``--state FILE``,
the format of :meth:`capturability.State.to_dict`). Units are SI (m, m/s, rad, s) with the
``anthropomorphic`` preset and dimensionless (units of the reference height z0 = 1) with
``paper_figures``.

JSON output (``--json``, ``--geojson PATH``): an RFC 7946 FeatureCollection, outer rings
counter-clockwise, one Feature per N in the order 1 … n_max, ∞, with properties

* ``n``: the number of steps, an integer, or ``null`` for ∞ (JSON has no infinity);
* ``infinite``: ``true`` for the ∞-step region;
* ``label``: ``"1-step"`` … ``"inf-step"``;
* ``margin``: the capturability margin (area of the region, Sec. 8) in ``area_unit``;

an empty region has ``"geometry": null``. Foreign members: ``model``, ``state``, ``unit``
(the length unit, a string: ``"m"`` or ``"dimensionless"``), ``area_unit`` (``"m^2"`` or
``"dimensionless"``), ``capturable`` (bool), ``steps_to_capture`` (integer, or ``null`` when
not capturable in finitely many steps: then ``capturable`` tells ∞-step capturable from not
capturable), ``margins`` (``{"1": …, "inf": …}``), ``constrain`` (``"next"`` or ``"all"``).

Stepping stones (Fig. 2c): ``--footholds FILE.geojson`` (a FeatureCollection, Feature or
geometry of Polygons and MultiPolygons, in the length unit) intersects every region with the
stones' union, so that the next step lands on one (``--constrain next``, the default).
``--constrain all`` has every step land on a stone (``capture_regions(..., constrain="all")``):
the regions are then the certified inner approximations, each Feature also has
``outer_margin`` (the area of the certified outer one), the collection ``inf_depth`` (steps of
the plans behind the ∞ level) and ``inf_bound`` (its truncation bound, length unit), and
``capturable`` is true when the ∞ region holds a foothold even if no plan has n_max steps or
fewer (``steps_to_capture`` is then ``null``). ``--n-max`` is at most 8 there.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from ..errors import CapturabilityError, InvalidParameterError
from ..state import Lunge, State
from ._common import (
    N_MAX_LIMIT,
    add_model_args,
    area_unit,
    check_int,
    check_number,
    check_output_file,
    length_unit,
    model_from_args,
    parameters_text,
    print_json,
)

#: Largest magnitude (m, m/s, s) of a state coordinate accepted on the command line.
STATE_LIMIT = 1e6
#: Largest ``--state`` file (bytes).
STATE_FILE_LIMIT = 1_000_000
#: Largest ``--footholds`` file (bytes), number of polygons in it and nesting depth of its GeoJSON objects.
FOOTHOLDS_FILE_LIMIT = 5_000_000
FOOTHOLDS_MAX = 10_000
FOOTHOLDS_DEPTH = 4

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
    for name in ("com", "com_velocity", "ankle"):
        for x in getattr(args, name) or ():
            check_number("--" + name.replace("_", "-"), x, 0.0, STATE_LIMIT, "m/s" if name == "com_velocity" else "m",
                         allow_zero=True)
    for name in ("foot_yaw", "time_since_step"):
        check_number("--" + name.replace("_", "-"), getattr(args, name), 0.0, STATE_LIMIT, allow_zero=True)
    if args.state is not None:
        given = [k for k, v in flags.items() if v is not None]
        if given:
            raise InvalidParameterError("state", f"--state excludes the state flags (also got --{given[0].replace('_', '-')})")
        path = Path(args.state)
        if path.is_file() and path.stat().st_size > STATE_FILE_LIMIT:
            raise InvalidParameterError("state", f"--state {args.state}: larger than {STATE_FILE_LIMIT} bytes; a state "
                                        "file is a small JSON object (State.to_dict format)")
        try:
            data = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise InvalidParameterError("state", f"--state {args.state}: not valid JSON ({exc.msg}, line {exc.lineno})") from exc
        except RecursionError as exc:
            raise InvalidParameterError("state", f"--state {args.state}: JSON nested too deeply for a state") from exc
        if not isinstance(data, dict):
            raise InvalidParameterError("state", f"--state {args.state}: must hold a JSON object (got {type(data).__name__})")
        state = State.from_dict(data)
        for name in ("com", "com_velocity", "ankle"):
            big = [float(x) for x in getattr(state, name) if abs(float(x)) > STATE_LIMIT]
            if big:
                raise InvalidParameterError(name, f"--state {args.state}: {name} must be at most {STATE_LIMIT:g} in "
                                            f"magnitude (got {big[0]:g})")
        return state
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


def _no_constant(name: str) -> Any:
    """``json.loads``'s hook for NaN and ±Infinity, which JSON does not have and no coordinate may be."""
    raise InvalidParameterError("footholds", f"--footholds: {name} is not a coordinate (NaN and Infinity are not JSON "
                                             "numbers)")


def footholds_from_file(name: str) -> list[Any]:
    """The Polygons and MultiPolygons (shapely) of the GeoJSON file ``name`` (``--footholds``); typed errors naming
    ``footholds`` and the place in the file. Null geometries are skipped; the library then checks the polygons
    (finite, within 1e9 m, valid)."""
    import shapely.errors
    import shapely.geometry

    path = Path(name)
    try:
        size = path.stat().st_size
        if size > FOOTHOLDS_FILE_LIMIT:
            raise InvalidParameterError("footholds", f"--footholds {name}: larger than {FOOTHOLDS_FILE_LIMIT} bytes")
        data = json.loads(path.read_text(encoding="utf-8"), parse_constant=_no_constant)
    except json.JSONDecodeError as exc:
        raise InvalidParameterError("footholds", f"--footholds {name}: not valid JSON ({exc.msg}, line {exc.lineno})") from exc
    except RecursionError as exc:
        raise InvalidParameterError("footholds", f"--footholds {name}: JSON nested too deeply") from exc
    except UnicodeDecodeError as exc:
        raise InvalidParameterError("footholds", f"--footholds {name}: not UTF-8 text ({exc.reason})") from exc
    except OSError as exc:
        raise InvalidParameterError("footholds", f"--footholds {name}: cannot read it ({exc.strerror or exc})") from exc
    geoms: list[Any] = []

    def add(obj: Any, where: str, depth: int) -> None:
        if depth > FOOTHOLDS_DEPTH:
            raise InvalidParameterError("footholds", f"--footholds {name}: {where} is nested deeper than a "
                                                     "FeatureCollection of Features of GeometryCollections")
        kind = obj.get("type") if isinstance(obj, dict) else None
        if not isinstance(kind, str):
            raise InvalidParameterError("footholds", f"--footholds {name}: {where} is not a GeoJSON object (no \"type\")")
        if kind in ("FeatureCollection", "GeometryCollection"):
            key = "features" if kind == "FeatureCollection" else "geometries"
            items = obj.get(key)
            if not isinstance(items, list):
                raise InvalidParameterError("footholds", f"--footholds {name}: {where} ({kind}) has no list \"{key}\"")
            for i, item in enumerate(items):
                add(item, f"{where}.{key}[{i}]", depth + 1)
        elif kind == "Feature":
            if obj.get("geometry") is not None:
                add(obj["geometry"], f"{where}.geometry", depth + 1)
        elif kind in ("Polygon", "MultiPolygon"):
            if len(geoms) >= FOOTHOLDS_MAX:
                raise InvalidParameterError("footholds", f"--footholds {name}: more than {FOOTHOLDS_MAX} polygons")
            try:
                geoms.append(shapely.geometry.shape(obj))
            except (ValueError, TypeError, KeyError, IndexError, AttributeError, shapely.errors.ShapelyError) as exc:
                raise InvalidParameterError("footholds", f"--footholds {name}: {where} is not a valid GeoJSON {kind} "
                                                         f"({type(exc).__name__})") from exc
        else:
            raise InvalidParameterError("footholds", f"--footholds {name}: {where} is a {kind}; footholds are "
                                                     "Polygons or MultiPolygons")

    add(data, "the file", 0)
    if not geoms:
        raise InvalidParameterError("footholds", f"--footholds {name}: holds no Polygon or MultiPolygon")
    return geoms


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("regions", help="N-step capture regions of a state (GeoJSON), margins, optional PNG",
                       description="Compute the N-step capture regions (N = 1 ... n_max and infinity) of one state "
                                   "and print their capturability margins (areas, Sec. 8). --json prints an RFC 7946 "
                                   "GeoJSON FeatureCollection with one feature per N (properties n: integer or null "
                                   "for infinity, infinite, label, margin) and the members model, state, unit, "
                                   "area_unit, capturable, steps_to_capture, margins.")
    add_model_args(p, allow_all=False)
    add_state_args(p)
    p.add_argument("--n-max", type=int, default=4, help=f"largest finite N, 1..{N_MAX_LIMIT} (default: %(default)s)")
    p.add_argument("--chord-tol", type=float, default=None,
                   help="chord tolerance of the output polygons (m), 1e-6 to 1 times l_max (default: 1e-4 l_max)")
    p.add_argument("--footholds", metavar="FILE.geojson",
                   help="stepping stones: GeoJSON Polygons/MultiPolygons (length unit); the regions keep only the "
                        "footholds on them")
    p.add_argument("--constrain", choices=("next", "all"), default="next",
                   help="with --footholds: the stones constrain the next step only (next, default) or every step "
                        "(all: certified inner regions and outer margins, --n-max at most 8)")
    p.add_argument("--geojson", metavar="PATH.geojson", help="also write the GeoJSON FeatureCollection to PATH (.geojson or .json)")
    p.add_argument("--png", metavar="PATH.png", help="draw the regions (as Figures 6, 8, 11) into a PNG file")
    p.add_argument("--json", action="store_true", help="print the GeoJSON FeatureCollection (machine-readable)")
    p.set_defaults(func=run)


def _count(n: float) -> int | None:
    return None if math.isinf(n) else int(n)


def feature_collection(regions: Any, length_unit: str = "m") -> dict[str, Any]:
    """RFC 7946 GeoJSON of the regions (CCW outer rings) with the members of the module docstring."""
    import shapely.geometry
    from shapely.geometry.polygon import orient

    def oriented(geom: Any) -> Any:
        if geom.geom_type == "Polygon":
            return orient(geom, 1.0)
        if geom.geom_type in ("MultiPolygon", "GeometryCollection"):
            return type(geom)([oriented(g) for g in geom.geoms])
        return geom

    area = "m^2" if length_unit == "m" else length_unit
    feats: list[dict[str, Any]] = []
    for n in regions.n_values:
        geom = regions[n]
        feats.append({"type": "Feature",
                      "geometry": None if geom.is_empty else shapely.geometry.mapping(oriented(geom)),
                      "properties": {"n": _count(n), "infinite": bool(math.isinf(n)),
                                     "label": "inf-step" if math.isinf(n) else f"{int(n)}-step",
                                     "margin": float(regions.margin(n))}})
    steps = regions.steps_to_capture
    every = getattr(regions, "constrain", "next") == "all"
    capturable = steps is not None or (every and not regions[math.inf].is_empty)
    fc: dict[str, Any] = {
        "type": "FeatureCollection", "features": feats, "model": regions.model.to_dict(),
        "state": regions.state.to_dict(), "unit": length_unit, "area_unit": area,
        "capturable": bool(capturable), "steps_to_capture": None if steps is None else _count(steps),
        "margins": {("inf" if math.isinf(k) else str(int(k))): float(regions.margin(k)) for k in regions.n_values},
        "constrain": "all" if every else "next"}
    if every:
        for f, n in zip(feats, regions.n_values, strict=True):
            f["properties"]["outer_margin"] = float(regions.outer_margin(n))
        fc["inf_depth"] = int(regions.inf_depth)
        fc["inf_bound"] = float(regions.inf_bound)
    return fc


def run(args: argparse.Namespace) -> int:
    check_int("--n-max", args.n_max, 1, N_MAX_LIMIT)
    check_output_file(args.png, "--png", (".png",), "PNG")
    check_output_file(args.geojson, "--geojson", (".geojson", ".json"), "GeoJSON")
    model = model_from_args(args)
    if args.chord_tol is not None:
        if not math.isfinite(args.chord_tol) or args.chord_tol <= 0:
            raise InvalidParameterError("chord_tol", f"--chord-tol must be a finite number > 0 (got {args.chord_tol})")
        check_number("--chord-tol", args.chord_tol, 1e-6 * model.l_max, model.l_max, "(1e-6 to 1 times l_max)")
    if args.constrain == "all":
        if args.footholds is None:
            raise InvalidParameterError("footholds", "--constrain all needs --footholds FILE.geojson (the stones every "
                                                     "step must land on)")
        from .._stone_regions import N_MAX_STONES

        check_int("--n-max", args.n_max, 1, N_MAX_STONES)
    footholds = None if args.footholds is None else footholds_from_file(args.footholds)
    state = state_from_args(args)
    try:
        regions = model.capture_regions(state, n_max=args.n_max, chord_tol=args.chord_tol, footholds=footholds,
                                        constrain=args.constrain)
    except CapturabilityError as exc:  # the library's checks of the polygons: name the flag and the file
        if getattr(exc, "parameter", None) not in ("footholds", "stones"):
            raise
        raise InvalidParameterError("footholds", f"--footholds {args.footholds}: {exc}") from exc
    unit = length_unit(args)
    fc = feature_collection(regions, unit)
    if args.geojson:
        Path(args.geojson).write_text(json.dumps(fc, indent=1, allow_nan=False))
    if args.png:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from ..plotting import plot_regions

        fig, ax = plt.subplots(figsize=(10.0, 6.8), layout="constrained")
        first = True
        for g in footholds or ():  # the stones under the regions
            for part in getattr(g, "geoms", [g]):
                ax.fill(*part.exterior.xy, facecolor="#e3d5b8", edgecolor="#8c7a5b", linewidth=0.9, hatch="..",
                        zorder=0, label="stepping stones" if first else None)
                first = False
        plot_regions(regions, ax=ax, legend_loc="outside", unit="m" if unit == "m" else "z0")
        fig.savefig(args.png, dpi=120, format="png")
        plt.close(fig)
    if args.json:
        print_json(fc, indent=1)
        return 0
    au = area_unit(args)
    n = fc["steps_to_capture"]
    what = "not capturable" if not fc["capturable"] else ("infinity (capturable, in no finite number)" if n is None else n)
    every = fc["constrain"] == "all"
    if every and fc["capturable"] and n is None:
        what = f"more than {args.n_max} (at most {fc['inf_depth']}), every step on a stone"
    stones = "" if footholds is None else (f"; {len(footholds)} foothold polygon(s), "
                                           f"{'every step' if every else 'the next step'} on them")
    print(f"N-step capture regions, {LABELS[model.name]} ({parameters_text(args)}){stones}")
    print(f"ICP = ({regions.icp[0]:.4f}, {regions.icp[1]:.4f}); steps to capture: {what}")
    if every:
        print(f"{'N':>5s}  {'margin (' + au + ')':>16s}  {'outer margin':>16s}   (certified inner and outer regions)")
    else:
        print(f"{'N':>5s}  {'margin (' + au + ')':>16s}")
    stone: Any = regions  # a StoneCaptureRegions with --constrain all
    for k in regions.n_values:
        outer = f"  {stone.outer_margin(k):16.6f}" if every else ""
        print(f"{'inf' if math.isinf(k) else int(k):>5}  {regions.margin(k):16.6f}{outer}")
    for path, fmt in ((args.geojson, "GeoJSON"), (args.png, "PNG")):
        if path:
            print(f"wrote {fmt}: {path}")
    return 0

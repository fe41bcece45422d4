"""``capturability simulate``: exact hybrid simulation of a state under a controller, with pushes.

Output: a summary (steps, captured / fell), the trajectory as JSON (``--json`` to stdout,
or ``--output FILE.json``) or CSV (``--output FILE.csv``), and optionally a GIF
(``--gif PATH``) with the capture regions updating as in the paper's GUI.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path
from typing import Any

from ..errors import InvalidParameterError
from ._common import add_model_args, base_model, variant
from .regions import add_state_args, state_from_args

CONTROLLERS = ("minimum-step", "none")
CSV_COLUMNS = ("t", "com_x", "com_y", "com_vx", "com_vy", "icp_x", "icp_y", "cop_x", "cop_y", "cmp_x", "cmp_y",
               "ankle_x", "ankle_y", "foot_yaw", "lunge_status")


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("simulate", help="simulate a state under a controller, with pushes (JSON/CSV, optional GIF)",
                       description="Integrate the hybrid gait model exactly from a state, under the minimum-step "
                                   "capture strategy of Sec. 5.6, 6.5, 7.5 (or no control), with pushes given as "
                                   "impulses (N s) or velocity changes (m/s).")
    add_model_args(p, allow_all=False)
    add_state_args(p)
    g = p.add_argument_group("simulation")
    g.add_argument("--controller", choices=CONTROLLERS, default="minimum-step", help="controller (default: %(default)s)")
    g.add_argument("--duration", type=float, default=2.0, help="simulated time (s, default: %(default)s)")
    g.add_argument("--push", nargs=3, type=float, action="append", default=[], metavar=("T", "FX", "FY"),
                   help="push at time T (s) with impulse (FX, FY) in N s; repeatable")
    g.add_argument("--push-velocity", nargs=3, type=float, action="append", default=[], metavar=("T", "VX", "VY"),
                   help="push at time T (s) as a CoM velocity change (m/s); repeatable")
    g.add_argument("--dt-sample", type=float, default=0.01, help="output sampling period (s, default: %(default)s)")
    g.add_argument("--stop-on-capture", action="store_true", help="end the simulation once captured")
    out = p.add_argument_group("output")
    out.add_argument("--output", "-o", metavar="PATH", help="write the trajectory: .json or .csv (by extension)")
    out.add_argument("--gif", metavar="PATH", help="render an animation (GIF; .mp4 needs ffmpeg)")
    out.add_argument("--json", action="store_true", help="print the trajectory as JSON to stdout")
    p.set_defaults(func=run)


def _controller(name: str) -> Any:
    if name == "none":
        def idle(time: float, state: Any, model: Any) -> None:
            return None

        return idle
    from ..controllers import MinimumStepCapture

    return MinimumStepCapture()


def write_csv(traj: Any, path: str | Path) -> None:
    """Trajectory samples as CSV, one row per sample (SI units), columns :data:`CSV_COLUMNS`."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for i, t in enumerate(traj.times):
            w.writerow([f"{t:.9g}", *(f"{x:.9g}" for x in traj.com[i]), *(f"{x:.9g}" for x in traj.com_velocity[i]),
                        *(f"{x:.9g}" for x in traj.icp[i]), *(f"{x:.9g}" for x in traj.cop[i]),
                        *(f"{x:.9g}" for x in traj.cmp[i]), *(f"{x:.9g}" for x in traj.ankle[i]),
                        f"{traj.foot_yaw[i]:.9g}", str(traj.lunge_status[i])])


def run(args: argparse.Namespace) -> int:
    from ..simulation import Push, simulate

    if not math.isfinite(args.duration) or args.duration < 0:
        raise InvalidParameterError("duration", f"--duration must be a finite number of seconds >= 0 (got {args.duration})")
    if args.output is not None and Path(args.output).suffix.lower() not in (".json", ".csv"):
        raise InvalidParameterError("output", f"--output must end in .json or .csv (got {args.output!r})")
    model = variant(base_model(args), args.model)
    state = state_from_args(args)
    pushes = [Push(time=t, impulse=(fx, fy)) for t, fx, fy in args.push]
    pushes += [Push(time=t, velocity=(vx, vy)) for t, vx, vy in args.push_velocity]
    pushes.sort(key=lambda p: p.time)
    predicted = model.steps_to_capture(state)
    traj = simulate(model, state, _controller(args.controller), args.duration, pushes, dt_sample=args.dt_sample,
                    stop_on_capture=args.stop_on_capture)
    if args.output is not None:
        if Path(args.output).suffix.lower() == ".csv":
            write_csv(traj, args.output)
        else:
            Path(args.output).write_text(json.dumps(traj.to_dict()))
    if args.gif is not None:
        import matplotlib

        matplotlib.use("Agg")
        traj.animate(args.gif, progress=sys.stderr.isatty())
    if args.json:
        d = traj.to_dict()
        d["predicted_steps_to_capture"] = None if predicted is None else ("inf" if predicted == math.inf else int(predicted))
        d["controller"] = args.controller
        print(json.dumps(d))
        return 0
    pred = "not capturable" if predicted is None else str(predicted)
    print(f"{model.name}, controller {args.controller}, {traj.duration:.3f} s simulated; "
          f"initial state: steps to capture = {pred}")
    for k, (t, pos) in enumerate(traj.steps, start=1):
        print(f"  step {k}: t = {t:.4f} s -> ankle ({pos[0]:.4f}, {pos[1]:.4f})")
    for p in pushes:
        what = f"impulse {p.impulse} N s" if p.impulse is not None else f"velocity change {p.velocity} m/s"
        print(f"  push at t = {p.time:.4f} s: {what}")
    cap_s = f"yes, at {traj.capture_time:.4f} s" if traj.captured else "no"
    fell_s = f"yes, at {traj.fall_time:.4f} s" if traj.fell else "no"
    print(f"captured: {cap_s}; fell: {fell_s}; {len(traj.clipped)} request(s) clipped to the constraints")
    for path, what in ((args.output, "trajectory"), (args.gif, "animation")):
        if path:
            print(f"wrote {what}: {path}")
    return 0

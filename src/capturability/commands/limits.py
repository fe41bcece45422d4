"""``capturability limits``: the table of d_0 … d_N and d_inf for each model."""

from __future__ import annotations

import argparse
import json

from ._common import add_model_args, models_from_args

LABELS = {"point_foot": "point foot (Sec. 5)", "finite_foot": "finite foot (Sec. 6)",
          "reaction_mass": "foot + reaction mass (Sec. 7)",
          "reaction_mass_point_foot": "reaction mass, point foot (GUI)"}


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("limits", help="capture limits d_0 ... d_N and d_inf (eq. 16-17, 26, 45, 47)",
                       description="Print the capture limits d_0 ... d_N and d_inf of each model, in metres "
                                   "(or in units of z0 for the paper_figures preset).")
    add_model_args(p)
    p.add_argument("--n-max", type=int, default=4, help="largest N (default: %(default)s)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.n_max < 0:
        raise ValueError(f"--n-max must be >= 0 (got {args.n_max})")
    models = models_from_args(args)
    rows = [m.capture_limits(args.n_max) for m in models]
    if args.json:
        out = {"preset": args.preset, "unit": "m" if args.preset == "anthropomorphic" else "z0", "models": [
            {**r.to_dict(), "parameters": r.model.to_dict()} for r in rows]}
        print(json.dumps(out, indent=2))
        return 0
    unit = "m" if args.preset == "anthropomorphic" else "z0"
    head = f"{'model':34s}" + "".join(f"{'d_' + str(i):>9s}" for i in range(args.n_max + 1)) + f"{'d_inf':>9s}"
    print(f"Capture limits ({args.preset} parameters, {unit}); Koolen et al. 2012, eq. (16), (26), (45b), (47)")
    print(head)
    print("-" * len(head))
    for r in rows:
        print(f"{LABELS[r.model.name]:34s}" + "".join(f"{d:9.4f}" for d in r.d_n) + f"{r.d_inf:9.4f}")
    m0 = rows[0].model
    rm = [r.model for r in rows if r.model.has_reaction_mass]
    print(f"omega0 = {m0.omega0:.4f} 1/s, exp(-omega0 dt_step) = {m0.step_ratio:.4f}"
          + (f", lunge 2*dt_rm_max = {2 * rm[0].dt_rm_max:.3f} s" if rm else ""))
    return 0

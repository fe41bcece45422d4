"""``capturability experiments push-recovery``: largest recoverable push, simulation vs. d_N."""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from ._common import add_model_args, models_from_args


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser("experiments", help="closed-loop simulation experiments (push recovery)",
                       description="Simulation experiments that check the capturability analysis in closed loop.")
    esub = p.add_subparsers(dest="experiment", metavar="EXPERIMENT", required=True)
    pr = esub.add_parser("push-recovery", help="largest forward push recovered in N steps vs. m*omega0*d_N",
                         description="Bisection in exact simulation for the largest forward push (N s) that each model, "
                                     "standing still on a foot just placed, recovers from in N steps with the "
                                     "minimum-step capture strategy; compared with the prediction m*omega0*d_N.")
    add_model_args(pr)
    pr.add_argument("--n", dest="n_values", type=int, nargs="+", default=[1, 2, 3, 10],
                    help="step budgets N (default: %(default)s)")
    pr.add_argument("--rel-tol", type=float, default=2e-4, help="relative bisection tolerance (default: %(default)s)")
    pr.add_argument("--json", action="store_true", help="machine-readable output")
    pr.add_argument("--out", type=Path, default=Path("."),
                    help="folder for the plot push_recovery.png (default: the current directory)")
    pr.add_argument("--no-plot", action="store_true", help="do not write the plot")
    pr.set_defaults(func=run_push_recovery)


def run_push_recovery(args: argparse.Namespace) -> int:
    from ..experiments import push_recovery

    if any(n < 0 for n in args.n_values):
        raise ValueError(f"--n values must be >= 0 (got {args.n_values})")
    models = models_from_args(args)
    res = push_recovery(models, args.n_values, rel_tol=args.rel_tol)
    if args.preset == "paper_figures":
        res = dataclasses.replace(res, unit="m z0 omega0 (dimensionless)")
    plot_path = None
    if not args.no_plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        args.out.mkdir(parents=True, exist_ok=True)
        ax = res.plot()
        plot_path = args.out / "push_recovery.png"
        ax.figure.savefig(plot_path, dpi=120, bbox_inches="tight")
        plt.close(ax.figure)
    if args.json:
        print(json.dumps({**res.to_dict(), "preset": args.preset, "plot": None if plot_path is None else str(plot_path)}, indent=2))
        return 0
    print(res.table())
    if plot_path is not None:
        print(f"plot written to {plot_path}")
    return 0

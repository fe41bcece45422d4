"""Shared options of the subcommands: choosing a model and its parameters."""

from __future__ import annotations

import argparse
from typing import Any

from .. import presets
from ..models import GaitModel, LIPMFiniteFoot, LIPMPointFoot, LIPMReactionMass, LIPMReactionMassPointFoot

MODEL_NAMES = ("point_foot", "finite_foot", "reaction_mass", "reaction_mass_point_foot")
PRESETS = ("anthropomorphic", "paper_figures")


def add_model_args(p: argparse.ArgumentParser, *, allow_all: bool = True) -> None:
    g = p.add_argument_group("model")
    g.add_argument("--preset", choices=PRESETS, default="anthropomorphic",
                   help="parameter set: Appendix B (SI units) or the figures' unit set (default: %(default)s)")
    choices = MODEL_NAMES + (("all",) if allow_all else ())
    g.add_argument("--model", choices=choices, default="all" if allow_all else "reaction_mass",
                   help="gait model (default: %(default)s)")
    for name, unit in (("z0", "m"), ("l_max", "m"), ("dt_step", "s"), ("g", "m/s^2"), ("mass", "kg"),
                       ("inertia", "kg m^2"), ("theta_max", "rad"), ("tau_hip_max", "N m")):
        g.add_argument(f"--{name.replace('_', '-')}", dest=name, type=float, default=None,
                       help=f"override {name} ({unit})")
    g.add_argument("--allow-long-lunge", action="store_true", default=None,
                   help="accept a lunge longer than the minimum step time")


def base_model(args: argparse.Namespace) -> LIPMReactionMass:
    base = presets.anthropomorphic() if args.preset == "anthropomorphic" else presets.paper_figures()
    over: dict[str, Any] = {k: getattr(args, k) for k in ("z0", "l_max", "dt_step", "g", "mass", "inertia",
                                                           "theta_max", "tau_hip_max", "allow_long_lunge")
                            if getattr(args, k, None) is not None}
    if over:
        kw: dict[str, Any] = {"z0": base.z0, "l_max": base.l_max, "dt_step": base.dt_step, "g": base.g, "foot": base.foot,
              "mass": base.mass, "inertia": base.inertia, "theta_max": base.theta_max,
              "tau_hip_max": base.tau_hip_max, "allow_long_lunge": base.allow_long_lunge}
        kw.update(over)
        base = LIPMReactionMass(**kw)
    return base


def variant(base: LIPMReactionMass, name: str) -> GaitModel:
    if name == "point_foot":
        return base.point_foot()
    if name == "finite_foot":
        return base.without_reaction_mass()
    if name == "reaction_mass_point_foot":
        return base.reaction_mass_point_foot()
    return base


def models_from_args(args: argparse.Namespace) -> list[GaitModel]:
    base = base_model(args)
    names = MODEL_NAMES if args.model == "all" else (args.model,)
    return [variant(base, n) for n in names]


__all__ = ["MODEL_NAMES", "LIPMFiniteFoot", "LIPMPointFoot", "LIPMReactionMassPointFoot", "add_model_args",
           "base_model", "models_from_args", "variant"]

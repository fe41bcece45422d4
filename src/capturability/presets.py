"""Parameter sets from the paper.

* :func:`anthropomorphic` — Appendix B, Table 2 (a 1.75 m, 70 kg human).
* :func:`paper_figures` — the unit set of Figures 4–11: z0 = g = m = 1, Δt_s = l_max = 1,
  the foot of the authors' GUI (r_max ≈ 0.209), τ_hip,max = 0.5, θ_max = 1/8, J = 1
  (so that 2Δt_RM,max = 1), and :func:`figure_state`, the example state of the figures.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .errors import CapturabilityError
from .foot import Foot
from .models import LIPMReactionMass
from .state import State

__all__ = ["FIGURE_FOOT_YAW", "anthropomorphic", "anthropomorphic_foot", "figure_state", "gui_foot",
           "find_shared_data", "paper_figures"]

#: Foot yaw of the figures' state (rad): the GUI's toe, at -0.11029 rad in the scaled
#: outline, rotated to point along +0.11 rad (header of the outline CSV).
FIGURE_FOOT_YAW = 0.220294
_OUTLINE = "reference/koolen2010_gui_foot_outline.csv"


def anthropomorphic_foot(r_max: float = 0.2, heel: float = 0.05, width: float = 0.1) -> Foot:
    """Rectangular foot with ankle-to-toe distance ``r_max`` (m) as in Table 2.

    Table 2 gives only the ankle-to-toe length r_max = 0.2 m; the heel (m, behind the
    ankle) and the width (m) are our estimates and do not enter d_N. The toe corners lie
    at distance r_max from the ankle.
    """
    half = width / 2
    front = float(np.sqrt(r_max**2 - half**2))
    return Foot([(-heel, -half), (front, -half), (front, half), (-heel, half)])


def anthropomorphic(foot: Foot | None = None) -> LIPMReactionMass:
    """Appendix B, Table 2: l_max 0.7 m, Δt_s 0.3 s, r_max 0.2 m, z0 0.95 m, θ_max 0.5 rad,
    J 8 kg m², m 70 kg, τ_hip,max 100 N m, g 9.81 m/s².

    Table 2 gives 2Δt_RM,max = 0.4 s, longer than Δt_s = 0.3 s, which Sec. 7 assumes away;
    the paper's d_∞ = 0.664 m uses the full lunge all the same, so the preset allows it
    (``allow_long_lunge=True``; exact, see :mod:`capturability.models`). Use
    ``.without_reaction_mass()`` and ``.point_foot()`` for the other two models.
    """
    return LIPMReactionMass(z0=0.95, l_max=0.7, dt_step=0.3, g=9.81, foot=foot or anthropomorphic_foot(),
                            mass=70.0, inertia=8.0, theta_max=0.5, tau_hip_max=100.0, allow_long_lunge=True)


def find_shared_data() -> Path | None:
    """Folder of the project's shared third-party data, or ``None``.

    Looks at ``$CAPTURABILITY_SHARED_DATA``, then ``shared/data`` beside the working
    directory and beside the source checkout (``../shared/data`` of the project root).
    """
    env = os.environ.get("CAPTURABILITY_SHARED_DATA")
    cands = [Path(env)] if env else []
    here = Path(__file__).resolve()
    for base in [Path.cwd(), *Path.cwd().parents, *here.parents]:
        cands.append(base / "shared" / "data")
        cands.append(base.parent / "shared" / "data")
    for c in cands:
        if (c / _OUTLINE).is_file():
            return c
    return None


def gui_foot(path: str | os.PathLike[str] | None = None) -> Foot:
    """The foot of the authors' GUI (2010), scaled as the outline file's header says.

    ``points = (raw + [0.2, -0.05]) * 0.3``, then the convex hull; r_max ≈ 0.20903
    (dimensionless, z0 = 1).
    """
    p = Path(path) if path is not None else None
    if p is None:
        base = find_shared_data()
        if base is None:
            raise CapturabilityError(
                "the GUI foot outline (shared/data/reference/koolen2010_gui_foot_outline.csv) was not found; "
                "set CAPTURABILITY_SHARED_DATA to the shared data folder or pass its path")
        p = base / _OUTLINE
    rows = []
    for line in Path(p).read_text().splitlines():
        line = line.strip()
        if not line or line.startswith("#") or line.lower().startswith("x"):
            continue
        rows.append([float(c) for c in line.split(",")[:2]])
    pts = np.array(rows, dtype=float)
    return Foot.from_points((pts + np.array([0.2, -0.05])) * 0.3)


def paper_figures(foot: Foot | None = None) -> LIPMReactionMass:
    """The figures' unit set: z0 = g = m = 1, Δt_s = l_max = 1, the GUI foot,
    τ_hip,max = 0.5, θ_max = 1/8, J = 1 (2Δt_RM,max = 1 = Δt_s)."""
    return LIPMReactionMass(z0=1.0, l_max=1.0, dt_step=1.0, g=1.0, foot=foot or gui_foot(), mass=1.0,
                            inertia=1.0, theta_max=0.125, tau_hip_max=0.5)


def figure_state(**changes: Any) -> State:
    """Example state of Figures 4–11: Pr = (-0.4, 0.4), ṙ = (0.7, -0.3), ankle at the origin,
    foot yaw 0.220294 rad, just after a step."""
    s = State(com=(-0.4, 0.4), com_velocity=(0.7, -0.3), ankle=(0.0, 0.0), foot_yaw=FIGURE_FOOT_YAW,
              time_since_step=0.0)
    return s.replace(**changes) if changes else s

"""Benchmark: 10 stepping stones with n_max = 4 (issue 13 targets: region set <= 50 ms, plan <= 200 ms).

For the Appendix B finite-foot model (``presets.anthropomorphic().without_reaction_mass()``)
and a set of pushed states on a jittered double row of 10 stones, prints per state

* the median time of ``capture_regions(..., constrain="all")`` (levels 1 … 4 and ∞: the inner
  regions and margins; ``depth`` is the N of the ∞ level) and, as the in-process baseline, of
  today's ``constrain="next"`` regions of the same state and stones (ratio all / next);
* the median time of the certified outer regions including the outer ∞ region
  (``outer_geometry(inf)``, computed on first use: a second run of the construction);
* the median time of :func:`capturability.plan_capture` and, as the in-process baseline, the
  time of the cvxpy program of :mod:`capturability.verify_stones` deciding the same fewest step
  count (ratio baseline / plan).

Times are CPU times of this process (``time.process_time``: less sensitive to other processes on
a shared machine than wall time); the load average is printed with them. Read the ratios.

Run: ``.venv/bin/python bench/stones.py [--repeat 3]``
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np
from shapely.geometry import box

import capturability as cap
from capturability.verify_stones import is_capturable_on_stones, zero_step_margin


def stones_row(model: cap.GaitModel, rng: np.random.Generator) -> list:
    """10 stones in two rows ahead of the ankle, 0.6 l_max apart, jittered, 8-12 cm squares."""
    out = []
    for k in range(5):
        for side in (-1.0, 1.0):
            x = 0.6 * model.l_max * (k + 1) + rng.uniform(-0.05, 0.05)
            y = side * 0.12 + rng.uniform(-0.03, 0.03)
            h = rng.uniform(0.04, 0.06)
            out.append(box(x - h, y - h, x + h, y + h))
    return out


def fewest_by_cvxpy(model: cap.GaitModel, state: cap.State, stones: list, n_max: int) -> int | None:
    if zero_step_margin(model, state) >= 0:
        return 0
    return next((n for n in range(1, n_max + 1) if is_capturable_on_stones(model, state, stones, n)), None)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    model = cap.presets.anthropomorphic().without_reaction_mass()
    rng = np.random.default_rng(0)
    stones = stones_row(model, rng)
    yaw = float(model.foot.optimal_yaw(0.0))
    w = model.omega0
    warm = cap.State(com=(0, 0), com_velocity=(0.3, 0.0), foot_yaw=yaw)
    cap.plan_capture(model, warm, stones)  # warm-up (imports, compiled kernels)
    model.capture_regions(warm, n_max=4, footholds=stones, constrain="all")
    model.capture_regions(warm, n_max=4, footholds=stones)
    clock = time.process_time
    rows = []
    for frac in (0.5, 0.9, 1.1, 1.3, 1.45):
        v = frac * model.capture_limit(1) * w
        state = cap.State(com=(0.0, 0.0), com_velocity=(v, 0.15 * v), foot_yaw=yaw)
        t_all, t_next, t_plan, t_outer = [], [], [], []
        plan = regions = None
        for _ in range(args.repeat):
            t0 = clock()
            regions = model.capture_regions(state, n_max=4, footholds=stones, constrain="all")
            t_all.append(clock() - t0)
            t0 = clock()
            regions.outer_geometry(math.inf)
            t_outer.append(clock() - t0)
            t0 = clock()
            model.capture_regions(state, n_max=4, footholds=stones)
            t_next.append(clock() - t0)
            t0 = clock()
            plan = cap.plan_capture(model, state, stones, n_max=4)
            t_plan.append(clock() - t0)
        t0 = clock()
        base = fewest_by_cvxpy(model, state, stones, 4)
        t_base = clock() - t0
        n_plan = None if plan is None else plan.n_steps
        n_reg = None if regions is None else regions.steps_to_capture
        depth = None if regions is None else regions.inf_depth
        rows.append((frac, n_reg, n_plan, base, statistics.median(t_all), statistics.median(t_next),
                     statistics.median(t_plan), t_base, statistics.median(t_outer), depth))
    print(f"load average {os.getloadavg()[0]:.2f} (1 min); CPU times of this process")
    print(f"{'ICP/d1':>7} {'reg n':>6} {'plan n':>7} {'cvxpy n':>8} {'all ms':>8} {'next ms':>8} {'all/next':>9} "
          f"{'plan ms':>9} {'cvxpy ms':>9} {'cvxpy/plan':>11} {'depth':>6} {'outer ms':>9}")
    for frac, n_reg, n_plan, base, ta, tn, tp, tb, to, depth in rows:
        print(f"{frac:7.2f} {str(n_reg):>6} {str(n_plan):>7} {str(base):>8} {1e3 * ta:8.1f} {1e3 * tn:8.1f} {ta / tn:9.2f} "
              f"{1e3 * tp:9.1f} {1e3 * tb:9.1f} {tb / tp:11.1f} {str(depth):>6} {1e3 * to:9.1f}")
    med_r = statistics.median(r[4] for r in rows)
    med_p = statistics.median(r[6] for r in rows)
    med_o = statistics.median(r[4] + r[8] for r in rows)
    print(f"median region set {1e3 * med_r:.1f} ms (target 50 ms: {'met' if med_r <= 0.05 else 'NOT met'}), "
          f"median plan {1e3 * med_p:.1f} ms (target 200 ms: {'met' if med_p <= 0.2 else 'NOT met'}); "
          f"median inner + outer regions with the ∞ level {1e3 * med_o:.1f} ms; "
          f"load average now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()

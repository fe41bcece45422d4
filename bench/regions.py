"""Benchmark: full N-step region sets (N = 1..4 and inf, with margins) per state.

Prints, for each model, the median time per full region set on the figure state and on
1,000 random states (one vectorised call), and the ratio against a straightforward
shapely pipeline run in the same process (region A polygon, lunge buffer, wedge as the
convex hull of lines of sight, buffer by d_{N-1}, intersection with the step circle,
area). Timings on shared machines are noisy: read the ratios.

First, the rows of issue 9's table: single-state medians of the full region set (margins) and
of the same plus the five shapely polygons, and batch margins (10^5 states, one call).

Run: ``.venv/bin/python bench/regions.py [--states 1000] [--repeat 5] [--batch 100000] [--targets-only]``
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Point, Polygon

os.environ.setdefault("CAPTURABILITY_JIT", "sync")  # measure the compiled path, not the cold start

import capturability as cap  # noqa: E402
from capturability import regions as rg  # noqa: E402


def baseline_margins(model: cap.GaitModel, state: cap.State, n_max: int = 4, quad_segs: int = 64) -> list[float]:
    """Straightforward shapely pipeline for one state (the benchmark's baseline)."""
    xi, radius, b = model._effective_icp(state)
    xi, radius = xi[0], float(radius[0])
    ankle = b["ankle"][0]
    foot = model._foot_world(b["ankle"], b["foot_yaw"])[0]
    t_rem = max(0.0, model.dt_step - float(b["time_since_step"][0]))
    k = math.expm1(model.omega0 * t_rem)
    circle = Point(ankle).buffer(model.l_max, quad_segs=quad_segs)
    foot_geom = Polygon(foot) if len(foot) >= 3 else Point(foot[0])
    if foot_geom.distance(Point(xi)) <= radius:
        return [circle.area] * (n_max + 1)
    region_a = MultiPoint((1 + k) * xi - k * foot).convex_hull
    region_b = region_a.buffer(radius * (1 + k), quad_segs=quad_segs) if radius > 0 else region_a
    far = 3.0 * (model.l_max + model.capture_limit_inf() + np.linalg.norm(xi - ankle) * (1 + k)) + 10 * model.z0
    pts_b = shapely.get_coordinates(region_b)
    rays = []
    for c in foot:
        d = pts_b - c
        n = np.linalg.norm(d, axis=1, keepdims=True)
        rays.append(pts_b + far * d / np.where(n > 0, n, 1.0))
    wedge = MultiPoint(np.concatenate([pts_b, *rays])).convex_hull
    out = []
    for n in list(range(1, n_max + 1)) + [math.inf]:
        d = model._d_no_lunge(n - 1)
        reg = wedge.buffer(d, quad_segs=quad_segs) if d > 0 else wedge
        out.append(reg.intersection(circle).area)
    return out


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def random_states(n: int, seed: int = 0) -> cap.State:
    rng = np.random.default_rng(seed)
    return cap.State(com=rng.normal(0, 0.1, (n, 2)), com_velocity=rng.normal(0, 0.6, (n, 2)), ankle=rng.normal(0, 0.1, (n, 2)),
                     foot_yaw=rng.uniform(-math.pi, math.pi, n), time_since_step=rng.uniform(0, 0.4, n))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--batch", type=int, default=100_000, help="states of the batch-margins row (issue 9)")
    ap.add_argument("--targets-only", action="store_true", help="only the issue 9 rows")
    args = ap.parse_args()
    if cap.presets.find_shared_data() is not None:
        base = cap.presets.paper_figures()
        fig_state = cap.presets.figure_state()
        fig_label = "figure state (paper_figures units)"
    else:
        base = cap.presets.anthropomorphic()
        fig_state = cap.State(com=(-0.1, 0.1), com_velocity=(0.5, -0.2), foot_yaw=0.2)
        fig_label = "figure-like state (Appendix B; shared data absent)"
    anthro = cap.presets.anthropomorphic()
    issue9_targets(base, fig_state, fig_label, args.batch, args.repeat)
    if args.targets_only:
        return
    print()
    print(f"{'model':26s} {'state set':38s} {'ours/set':>11s} {'baseline/set':>13s} {'ratio':>7s} {'max |dA|/A':>11s}")
    for name in ("point_foot", "finite_foot", "reaction_mass", "reaction_mass_point_foot"):
        for label, model, state, batch in (
                (fig_label, _variant(base, name), fig_state, False),
                (f"{args.states} random states (Appendix B)", _variant(anthro, name), random_states(args.states), True)):
            model.capture_regions(state)  # warm-up
            ours = median_time(lambda m=model, s=state: m.capture_regions(s).margins, args.repeat)
            count = args.states if batch else 1
            n_base = min(count, 200)
            states = [state[i] for i in range(n_base)] if batch else [state]
            base_t = median_time(lambda m=model, ss=states: [baseline_margins(m, s) for s in ss], max(1, args.repeat // 2))
            ours_per = ours / count
            base_per = base_t / n_base
            regions = model.capture_regions(state)
            exact = regions.margins.reshape(-1, len(regions.n_values))[:n_base]
            ref = np.array([baseline_margins(model, s, quad_segs=256) for s in states])
            rel = np.max(np.abs(exact - ref) / np.maximum(exact, 1e-9) * (exact > 1e-9))
            print(f"{name:26s} {label:38s} {ours_per * 1e6:9.1f}us {base_per * 1e6:11.1f}us {base_per / ours_per:7.1f} {rel:11.2e}")
            if batch:  # the same states one call each: median of the single-call times
                singles = [state[i] for i in range(count)]
                per = []
                for s1 in singles:
                    t0 = time.perf_counter()
                    _ = model.capture_regions(s1).margins
                    per.append(time.perf_counter() - t0)
                med = statistics.median(per)
                print(f"{name:26s} {'  same states, one call each (median)':38s} {med * 1e6:9.1f}us {base_per * 1e6:11.1f}us "
                      f"{base_per / med:7.1f}")


def issue9_targets(base: cap.GaitModel, fig_state: cap.State, fig_label: str, n_batch: int, repeat: int) -> None:
    """The region rows of issue 9's table: single-state medians (wall clock, many calls) and batch margins.

    Batch rates are CPU seconds of this process (``time.process_time``), so that other jobs on a
    shared machine count less. Ratios are against the numpy reference path timed in the same process
    (``regions._FAST = False``; the batch reference on 1/20 of the states).
    """
    print(f"\nissue 9 targets ({fig_label}; load average {' '.join(f'{x:.2f}' for x in os.getloadavg())})")
    a = np.random.default_rng(0).normal(size=(2, 10**6))
    cal = _median_calls(lambda: np.hypot(a[0], a[1]), 20)[0]
    print(f"  calibration: np.hypot over 10^6 floats {cal * 1e3:.2f} ms in this process (compare runs by it)")
    for name in ("reaction_mass", "finite_foot", "point_foot", "reaction_mass_point_foot"):
        model = _variant(base, name)
        model.capture_regions(fig_state)

        def regions_only(m: cap.GaitModel = model) -> None:
            _ = m.capture_regions(fig_state).margins

        def with_polygons(m: cap.GaitModel = model) -> None:
            r = m.capture_regions(fig_state)
            for n in r.n_values:
                _ = r[n]

        with_polygons()  # loads the display-polygon kernel (numba cache) outside the timing
        t1 = _median_calls(regions_only, 400)
        t2 = _median_calls(with_polygons, 60)
        rg._FAST = False  # the numpy reference path, in the same process: the baseline of the ratios
        try:
            r1 = _median_calls(regions_only, 40)
            r2 = _median_calls(with_polygons, 10)
        finally:
            rg._FAST = None
        states = random_states(n_batch, seed=1)
        big = cap.State(com=states.com * base.z0, com_velocity=states.com_velocity * base.z0 * base.omega0 / 3.2,
                        ankle=states.ankle * base.z0, foot_yaw=states.foot_yaw, time_since_step=states.time_since_step * base.dt_step / 0.3)
        model.capture_regions(big[:10])
        cpu = []
        for _ in range(max(1, repeat // 2)):
            t = time.process_time()
            _ = model.capture_regions(big).margins
            cpu.append(time.process_time() - t)
        sub = big[: max(1, n_batch // 20)]
        rg._FAST = False
        try:
            t = time.process_time()
            _ = model.capture_regions(sub).margins
            ref_rate = len(sub.com) / (time.process_time() - t)
        finally:
            rg._FAST = None
        rate = n_batch / min(cpu)
        hyp = []  # memory-bound baseline in the same process: np.hypot over the same (B, 2) position array
        for _ in range(5):
            t = time.process_time()
            _ = np.hypot(big.com[:, 0], big.com[:, 1])
            hyp.append(time.process_time() - t)
        hyp_rate = n_batch / max(min(hyp), 1e-9)
        print(f"  {name:26s} single state: margins {t1[0] * 1e6:7.1f} us (cpu {t1[1] * 1e6:6.1f}; x{r1[0] / t1[0]:5.1f} numpy; target <= 30), "
              f"+ five polygons {t2[0] * 1e6:8.1f} us (cpu {t2[1] * 1e6:8.1f}; x{r2[0] / t2[0]:5.1f} numpy; target <= 300); "
              f"batch margins {rate / 1e3:7.1f} k states/s (x{rate / ref_rate:5.0f} numpy; 1/{hyp_rate / rate:5.0f} of np.hypot; target >= 500)")


def _median_calls(fn, n: int) -> tuple[float, float]:
    """Median wall-clock time per call and mean CPU time per call (s)."""
    per = []
    c0 = time.process_time()
    for _ in range(n):
        t = time.perf_counter()
        fn()
        per.append(time.perf_counter() - t)
    return statistics.median(per), (time.process_time() - c0) / n


def _variant(base: cap.LIPMReactionMass, name: str) -> cap.GaitModel:
    return {"point_foot": base.point_foot(), "finite_foot": base.without_reaction_mass(), "reaction_mass": base,
            "reaction_mass_point_foot": base.reaction_mass_point_foot()}[name]


if __name__ == "__main__":
    main()

"""Benchmark: batch steps_to_capture / is_capturable (issue 9), states per second on one core.

For each model and state kind, prints the compiled path's states/s at 10^6 and 10^7 states
(one call on a prebuilt :class:`capturability.State`), the ratio to the numpy reference path
(timed on the first 10^5 of the same states), the ratio to a memory-bound baseline in the
same process (``np.hypot`` over the velocity columns of the same arrays), ``is_capturable``
(N = inf) and end to end: the :class:`~capturability.State` built (validated, copied) from the
raw arrays plus ``steps_to_capture``. Batch timings are
CPU seconds of this process (``time.process_time``, best of ``--repeat``), so that other jobs on
a shared machine count less; still, read the ratios and the load average in the header.
Single-state medians are wall-clock times.

State kinds: just stepped (t_since_step = 0, lunge used), mid-swing (uniform in [0, 2 dt_step),
lunge used), lunge available (just stepped), lunge in progress (mid-swing).

Run: ``PYTHONPATH=src .venv/bin/python bench/batch.py [--sizes 1000000 10000000] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time

import numpy as np

os.environ.setdefault("CAPTURABILITY_JIT", "sync")  # measure the compiled path, not the cold start

import capturability as cap  # noqa: E402
from capturability import _compiled  # noqa: E402


def states(model: cap.GaitModel, n: int, kind: str, seed: int = 0) -> cap.State:
    rng = np.random.default_rng(seed)
    z, w, dt = model.z0, model.omega0, model.dt_step
    tss = np.zeros(n) if kind in ("just_stepped", "lunge_available") else rng.uniform(0, 2 * dt, n)
    lunge = {"lunge_available": cap.Lunge.available(), "lunge_in_progress": cap.Lunge.in_progress(0.0, 0.5)}.get(kind, cap.Lunge.used())
    return cap.State(com=rng.normal(0, 0.1 * z, (n, 2)), com_velocity=rng.normal(0, 0.5 * z * w, (n, 2)),
                     ankle=rng.normal(0, 0.1 * z, (n, 2)), foot_yaw=rng.uniform(-math.pi, math.pi, n), time_since_step=tss,
                     lunge=lunge, time=0.2 * dt)


def best(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.process_time()
        fn()
        times.append(time.process_time() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1_000_000, 10_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--numpy-states", type=int, default=100_000)
    args = ap.parse_args()
    assert _compiled.wait("_fast_capture") is not None, "numba is needed for this benchmark"
    anthro = cap.presets.anthropomorphic()
    models: list[tuple[str, cap.GaitModel]] = [
        ("point foot", anthro.point_foot()), ("finite foot, 4 vertices", anthro.without_reaction_mass()),
        ("reaction mass, 4 vertices", anthro), ("reaction mass, point foot", anthro.reaction_mass_point_foot())]
    if cap.presets.find_shared_data() is not None:
        fig = cap.presets.paper_figures()
        models += [("finite foot, GUI foot 35 v.", fig.without_reaction_mass()), ("reaction mass, GUI foot 35 v.", fig)]
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; one thread; best of {args.repeat}")
    print(f"{'model':30s} {'state kind':18s} {'states':>9s} {'compiled':>10s} {'numpy':>9s} {'x numpy':>8s} "
          f"{'hypot':>9s} {'/hypot':>7s} {'is_capt.':>9s} {'/hypot':>7s} {'end2end':>8s}   (M states/s)")
    for size in args.sizes:
        for label, model in models:
            kinds = ["just_stepped", "mid_swing"] + (["lunge_available", "lunge_in_progress"] if model.has_reaction_mass else [])
            for kind in kinds:
                s = states(model, size, kind)
                model.steps_to_capture(s[:10])
                t_fast = best(lambda m=model, st=s: m.steps_to_capture(st), args.repeat)
                t_cap = best(lambda m=model, st=s: m.is_capturable(st), args.repeat)
                vel = s.com_velocity
                t_hyp = best(lambda v=vel: np.hypot(v[:, 0], v[:, 1]), args.repeat)
                raw = {k: np.array(getattr(s, k)) for k in ("com", "com_velocity", "ankle", "foot_yaw", "time_since_step")}
                t_e2e = best(lambda m=model, st=s, r=raw: m.steps_to_capture(cap.State(**r, lunge=st.lunge, time=st.time)), args.repeat)
                del raw
                sub = s[: args.numpy_states]
                os.environ["CAPTURABILITY_NO_NUMBA"] = "1"
                try:
                    t_np = best(lambda m=model, st=sub: m.steps_to_capture(st), 1)
                    ref = model.steps_to_capture(sub)
                finally:
                    del os.environ["CAPTURABILITY_NO_NUMBA"]
                assert np.array_equal(ref, model.steps_to_capture(sub)), "compiled and numpy paths differ"
                r_fast, r_np, r_hyp, r_cap = size / t_fast, len(ref) / t_np, size / t_hyp, size / t_cap
                print(f"{label:30s} {kind:18s} {size:9.0e} {r_fast / 1e6:10.2f} {r_np / 1e6:9.3f} {r_fast / r_np:8.0f} "
                      f"{r_hyp / 1e6:9.1f} {r_fast / r_hyp:7.2f} {r_cap / 1e6:9.2f} {r_cap / r_hyp:7.2f} "
                      f"{size / t_e2e / 1e6:8.2f}", flush=True)
                del s
    # single-state latency (a controller's query per tick)
    print()
    for label, model in models:
        s1 = states(model, 1, "just_stepped")[0]
        per = []
        for _ in range(2000):
            t = time.perf_counter()
            model.steps_to_capture(s1)
            per.append(time.perf_counter() - t)
        print(f"single state, {label:30s} steps_to_capture median {statistics.median(per) * 1e6:7.1f} us")
    load = os.getloadavg()
    print(f"load average at the end {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()

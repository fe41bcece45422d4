"""Benchmark of the study engine: a capture basin and a Monte Carlo push-recovery study.

For each study, the same chunks are run (1) serially in this process without Dask, (2) on a
local cluster of 1 worker and (3) of 2 workers (both started before the clock starts and
warmed up, so that process start-up is reported separately), in ``--repeat`` interleaved
rounds (serial, 1, 2, serial, 1, 2, ...); the shortest wall time of each is used. Printed:
wall times, the 2-worker / 1-worker throughput ratio (target >= 1.6 on the basin, on 2
cores), the scaling efficiency (ratio / 2) and Dask's overhead per chunk,
``(wall_1worker - serial) / chunks``. The results of all runs are checked to be identical.
The machine's load (``os.getloadavg``) is printed with the numbers, and the
thread CPU time per item of every run (robust to other processes on the machine: when the
wall-time ratio is low but the CPU per item is the same in all runs, the machine was busy).
The workers write their own chunk files (they share this machine's file system); this
process gets the workers' malloc settings (``engine.tune_malloc``) for a like-for-like serial
baseline. The CPU time of this process (client, schedulers, nannies) and of the worker processes
per run is printed too (Dask's own work). Besides the single-model basin (``--model``, point foot:
the target's line), a basin over the models of the shipped example ``basin_fig1`` (``--models``,
the same number of states in all) is run, as studies usually ask for every model. The last lines
(``SUMMARY``) give the ratio of each study against its target.

    python bench/studies.py                       # 10^7-state basins (point foot; 3 models), 10^5-push Monte Carlo
    python bench/studies.py --basin-states 1e6 --pushes 2000 --model point_foot
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

import pandas as pd

from capturability import studies
from capturability.studies import spec_from_dict


def _load() -> str:
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} ({os.cpu_count()} CPUs)"


def _warm() -> bool:
    """Import the study code and load the compiled kernels (numba's cache) in this process."""
    from capturability import _compiled
    from capturability.studies import batchsim, kinds  # noqa: F401

    return _compiled.wait("_fast_capture") is not None


def _process_cpu(pids: list[int]) -> float:
    """CPU seconds (user + system, all threads) of the processes ``pids`` so far (psutil; 10 ms resolution)."""
    import psutil

    total = 0.0
    for pid in pids:
        try:
            t = psutil.Process(pid).cpu_times()
        except psutil.Error:  # a worker replaced by its nanny
            continue
        total += t.user + t.system
    return total


def run_three(spec: studies.StudySpec, root: Path, label: str, unit: str, repeat: int = 1) -> dict[str, Any]:
    """Serial, 1-worker and 2-worker runs of ``spec``, ``repeat`` rounds interleaved (serial, 1, 2, serial, 1, 2, ...)
    so that a change of the machine's load hits every configuration alike; the best (shortest) wall time of each is
    used for the ratios, as usual for benchmarks on a shared machine. Besides the chunks' thread CPU, the CPU time of
    this process (the client, and the local clusters' schedulers and nannies) and of the worker processes (all their
    threads) is measured per run: Dask's own work, also robust to load."""
    from distributed import Client

    from capturability.studies.engine import local_cluster

    _warm()
    chunks = studies.n_chunks(spec)
    items = spec.n_items() * (len(spec.model.variants) if isinstance(spec, studies.BasinSpec) else 1)
    print(f"\n== {label}: {spec.n_items()} items x {len(spec.model.variants)} model(s), {chunks} chunks, "
          f"{repeat} round(s)  [{_load()}]")
    walls: dict[int, list[float]] = {0: [], 1: [], 2: []}
    cpu_runs: dict[int, list[float]] = {0: [], 1: [], 2: []}
    own_cpu: dict[int, list[float]] = {0: [], 1: [], 2: []}
    worker_cpu: dict[int, list[float]] = {0: [], 1: [], 2: []}
    best: dict[int, Any] = {}
    ref = None
    with contextlib.ExitStack() as stack:
        clusters, pids = {}, {}
        for n in (1, 2):  # the clusters run_study would start, started and warmed up before the clock starts
            clusters[n] = stack.enter_context(local_cluster(n))
            with Client(clusters[n]) as client:
                client.run(_warm)  # imports and compiled kernels loaded on every worker
                pids[n] = list(client.run(os.getpid).values())
        for r in range(repeat):
            for n in (0, 1, 2):
                out = root / f"w{n}-{r}"
                w0, c0 = _process_cpu(pids.get(n, [])), time.process_time()
                t0 = time.perf_counter()
                if n == 0:
                    rep = studies.run_study(spec, out, workers=0)
                else:
                    rep = studies.run_study(spec, out, scheduler=clusters[n].scheduler_address)
                wall = time.perf_counter() - t0
                own_cpu[n].append(time.process_time() - c0)
                worker_cpu[n].append(_process_cpu(pids.get(n, [])) - w0)
                walls[n].append(wall)
                cpu_runs[n].append(rep.cpu_time)
                if n not in best or wall < best[n][0]:
                    best[n] = (wall, rep)
                name = "serial in-process" if n == 0 else f"{n} worker(s)      "
                where = "" if n == 0 else (f", startup of the client connection {rep.startup_time:.2f} s; chunks on "
                                           f"{len(set(rep.chunk_workers.values()))} worker(s), files written by the "
                                           f"workers {rep.worker_writes}, by the client {rep.client_writes}")
                print(f"{name} : {wall:8.2f} s  (compute {rep.compute_time:.2f} s, write {rep.write_time:.2f} s, CPU "
                      f"{1e6 * rep.cpu_time / items:.3f} us/item{where})  {items / wall:12.0f} {unit}/s  [{_load()}]")
                table = studies.load_results(out).table
                if ref is None:
                    ref = table
                else:
                    pd.testing.assert_frame_equal(table, ref, check_exact=True)
                shutil.rmtree(out)
    serial, w1, w2 = (best[n][0] for n in (0, 1, 2))
    reps = {n: best[n][1] for n in (0, 1, 2)}
    cpus = {n: min(cpu_runs[n]) for n in (0, 1, 2)}  # the least disturbed run of each
    ratio = w1 / w2
    median = statistics.median(walls[1]) / statistics.median(walls[2])
    print(f"2-worker / 1-worker throughput : {ratio:5.2f}x (best of {repeat}; medians {median:.2f}x)   scaling efficiency "
          f"{100 * ratio / 2:5.1f} %")
    print(f"1-worker / serial wall time    : {w1 / serial:5.2f}   Dask overhead per chunk "
          f"{1e3 * (w1 - serial) / chunks:7.2f} ms (against the serial run), "
          f"{1e3 * (w1 - reps[1].compute_time - reps[1].write_time) / chunks:7.2f} ms (1-worker wall time not spent "
          "computing or writing chunk files)")
    print(f"CPU time per item (thread CPU s of computing and writing, robust to load): serial {1e6 * cpus[0] / items:.3f} us, "
          f"1 worker {1e6 * cpus[1] / items:.3f} us, 2 workers {1e6 * cpus[2] / items:.3f} us (2-worker / 1-worker CPU "
          f"per item {cpus[2] / cpus[1]:.3f}: extra work of running in parallel)")
    own = {n: statistics.median(own_cpu[n]) for n in (0, 1, 2)}
    wrk = {n: statistics.median(worker_cpu[n]) for n in (1, 2)}
    print(f"CPU per run (medians; 10 ms resolution): this process (client, schedulers, nannies) 1 worker "
          f"{1e3 * own[1]:.0f} ms, 2 workers {1e3 * own[2]:.0f} ms; worker processes beyond the chunks' threads 1 worker "
          f"{1e3 * (wrk[1] - statistics.median(cpu_runs[1])):.0f} ms, 2 workers "
          f"{1e3 * (wrk[2] - statistics.median(cpu_runs[2])):.0f} ms (serial run: {1e3 * own[0]:.0f} ms in all)")
    print(f"results identical across serial, 1 and 2 workers ({3 * repeat} runs): yes")
    return {"serial": serial, "w1": w1, "w2": w2, "ratio": ratio, "median_ratio": median, "repeat": repeat,
            "items": items, "chunks": chunks, "cpu_us": {k: 1e6 * c / items for k, c in cpus.items()},
            "client_ms": {n: 1e3 * own[n] for n in (1, 2)}, "load": os.getloadavg()[0]}


def summary(label: str, r: dict, target: float | None) -> str:
    """One line per study: the 2-worker / 1-worker throughput against its target, with the load and CPU per item."""
    cpu = r["cpu_us"]
    verdict = "" if target is None else f" (target >= {target:.1f}: {'MET' if r['ratio'] >= target else 'NOT MET'})"
    return (f"SUMMARY {label}: 2-worker / 1-worker throughput {r['ratio']:.2f}x{verdict} (best of {r['repeat']} "
            f"interleaved rounds; medians {r['median_ratio']:.2f}x); best wall serial {r['serial']:.2f} s, "
            f"1 worker {r['w1']:.2f} s, 2 workers {r['w2']:.2f} s; {r['items']} items, {r['chunks']} chunks; CPU per item "
            f"serial/1/2 workers {cpu[0]:.3f}/{cpu[1]:.3f}/{cpu[2]:.3f} us; client-process CPU per run 1/2 workers "
            f"{r['client_ms'][1]:.0f}/{r['client_ms'][2]:.0f} ms; load {r['load']:.2f} on {os.cpu_count()} CPUs "
            f"(ratio trustworthy only on an idle machine: load < 1)")


def scalar_baseline(mc: dict, pushes: int) -> None:
    """The per-push simulator (capturability.simulate, simulator = "scalar") against the vectorised one, in this
    process: outcomes compared on the same ``pushes`` pushes; time per push of the vectorised simulator on one
    chunk of the study (its per-call overhead is spread over the chunk)."""
    from capturability.studies.kinds import run_mc_chunk

    _warm()
    d = {**mc, "chunk_size": pushes, "monte_carlo": {**mc["monte_carlo"], "pushes": pushes}}
    fast_spec = spec_from_dict(d)
    slow_spec = spec_from_dict({**d, "monte_carlo": {**d["monte_carlo"], "simulator": "scalar"}})
    fast = run_mc_chunk(fast_spec, 0)
    t0 = time.perf_counter()
    slow = run_mc_chunk(slow_spec, 0)
    t_slow = time.perf_counter() - t0
    cols = ["steps", "captured", "fell"]
    same = bool(fast[cols].equals(slow[cols]))
    spec = spec_from_dict(mc)
    t0 = time.perf_counter()
    run_mc_chunk(spec, 0)
    t_chunk = time.perf_counter() - t0
    per_fast = t_chunk / spec.chunk_size
    print(f"\n== per-push simulate() vs the vectorised simulator ({mc['model']['variants'][0]}), in this process  "
          f"[{_load()}]")
    print(f"simulate() one by one, {pushes} pushes : {t_slow:8.2f} s  ({1e3 * t_slow / pushes:.2f} ms per push)")
    print(f"vectorised, one chunk of {spec.chunk_size}  : {t_chunk:8.2f} s  ({1e3 * per_fast:.3f} ms per push)")
    print(f"speed-up per push {t_slow / pushes / per_fast:7.0f}x; same steps/captured/fell for the {pushes} pushes: "
          f"{'yes' if same else 'NO'}  [{_load()}]")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--basin-states", type=float, default=1e7, help="cells of the basin grid (default 1e7)")
    ap.add_argument("--basin-chunk", type=int, default=1_000_000,
                    help="cells per chunk (default 1e6: about 100 ms of work per task, Dask's advice for its "
                         "per-task overhead; 250,000-cell chunks of ~30 ms cost the client process"
                         " 12 ms of CPU per task, py-spy: Dask's messaging, on the same 2 cores)")
    ap.add_argument("--model", default="point_foot", help="model variant of the basin (default point_foot)")
    ap.add_argument("--models", default="point_foot,finite_foot,reaction_mass",
                    help="model variants of a second basin study (comma-separated; default: those of the shipped "
                         "example basin_fig1), with about as many states in all (cells x models) as --basin-states; "
                         "'' skips it. The single-model basin above is always run and reported")
    ap.add_argument("--pushes", type=float, default=1e5, help="pushes of the Monte Carlo study (default 1e5)")
    ap.add_argument("--mc-chunk", type=int, default=5000, help="pushes per chunk")
    ap.add_argument("--mc-model", default="point_foot", help="model variant of the Monte Carlo study (default point_foot)")
    ap.add_argument("--scalar-sample", type=int, default=200, help="pushes for the per-push simulate() baseline (0: skip)")
    ap.add_argument("--skip", choices=("basin", "mc"), action="append", default=[])
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds of serial / 1 / 2 workers (best of; default 3)")
    args = ap.parse_args()
    root = Path(tempfile.mkdtemp(prefix="bench_studies_"))
    try:
        from capturability.studies.engine import tune_malloc

        tuned = tune_malloc()  # the in-process baseline allocates as the study's local workers do
        print(f"capturability study benchmark  [{_load()}]; malloc of this process set as the workers': "
              f"{'yes' if tuned else 'no (not glibc)'}")
        lines: list[str] = []
        if "basin" not in args.skip:
            side = max(2, round(args.basin_states ** 0.5))
            basin = spec_from_dict({"kind": "basin", "name": "bench_basin", "chunk_size": args.basin_chunk,
                                    "model": {"variants": [args.model]},
                                    "basin": {"icp_x": {"min": -0.8, "max": 0.8, "num": side},
                                              "icp_y": {"min": -0.8, "max": 0.8, "num": side}}})
            lines.append(summary("basin", run_three(basin, root / "basin", f"capture basin {side}x{side} = {side * side} "
                                                                           f"states ({args.model})", "states", args.repeat), 1.6))
            models = [m for m in args.models.split(",") if m]
            if models:
                side_m = max(2, round((args.basin_states / len(models)) ** 0.5))
                cells = side_m * side_m  # chunks of equal size (at most --basin-chunk cells): no small last chunk per model
                even = -(-cells // -(-cells // args.basin_chunk))
                multi = spec_from_dict({"kind": "basin", "name": "bench_basin_models", "chunk_size": even,
                                        "model": {"variants": models},
                                        "basin": {"icp_x": {"min": -0.8, "max": 0.8, "num": side_m},
                                                  "icp_y": {"min": -0.8, "max": 0.8, "num": side_m}}})
                label = (f"capture basin {side_m}x{side_m} cells x {len(models)} models = {side_m * side_m * len(models)} "
                         f"states ({', '.join(models)})")
                lines.append(summary(f"basin, {len(models)} models", run_three(multi, root / "basin_models", label, "states",
                                                                               args.repeat), 1.6))
        if "mc" not in args.skip:
            mc_dict = {"kind": "monte_carlo", "name": "bench_mc", "seed": 1, "chunk_size": args.mc_chunk,
                       "model": {"variants": [args.mc_model]},
                       "monte_carlo": {"pushes": int(args.pushes), "impulse": {"min": 0.0, "max": 150.0},
                                       "n_max": 3, "control_dt": 0.3}}
            mc = spec_from_dict(mc_dict)
            if args.scalar_sample > 0:
                scalar_baseline(mc_dict, args.scalar_sample)
            lines.append(summary("monte carlo", run_three(mc, root / "mc", f"Monte Carlo push recovery, {int(args.pushes)} "
                                                                           f"pushes ({args.mc_model}, minimum_step, "
                                                                           "vectorised simulator)", "pushes", args.repeat), None))
        print()
        print("\n".join(lines))
    finally:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()

"""Studies: Sec. 9.1 numbers, basins against the closed-form d_N, Monte Carlo thresholds, and the Dask engine
(local cluster of 2 workers, a separate scheduler + worker process tree, worker counts, interrupt and resume,
a dying worker, an unreachable scheduler)."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hst
from scipy.optimize import brentq

from capturability import cli, presets, studies
from capturability.models import INFINITE_STEPS, NOT_CAPTURABLE
from capturability.studies import kinds, spec_from_dict

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning", "ignore::ResourceWarning")

ROOT = Path(__file__).resolve().parents[1]
DASK = Path(sys.executable).parent / "dask"

BASIN = {"kind": "basin", "name": "basin_t", "chunk_size": 900,
         "model": {"variants": ["point_foot", "finite_foot", "reaction_mass"]},
         "basin": {"icp_x": {"min": -0.75, "max": 0.75, "num": 61}, "icp_y": {"min": -0.75, "max": 0.75, "num": 61},
                   "time_since_step": [0.0, 0.1]}}
MC_SMALL = {"kind": "monte_carlo", "name": "mc_t", "seed": 7, "chunk_size": 4,
            "model": {"variants": ["point_foot", "reaction_mass"]},
            "monte_carlo": {"pushes": 12, "impulse": {"min": 40.0, "max": 150.0}, "time": {"min": 0.0, "max": 0.2},
                            "n_max": 2, "uncertainty": {"l_max": 0.05, "dt_step": 0.05}}}


def _table(out: Path) -> pd.DataFrame:
    return studies.load_results(out).table


def _same(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a, b, check_exact=True)


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> dict[str, pd.DataFrame]:
    """The reference tables, computed in this process without Dask."""
    base = tmp_path_factory.mktemp("serial")
    out = {}
    for name, d in (("basin", BASIN), ("mc", MC_SMALL)):
        studies.run_study(spec_from_dict(d), base / name, workers=0)
        out[name] = _table(base / name)
    return out


# ---------------------------------------------------------------------------- Sec. 9.1

def test_section_9_1_tradeoff_from_the_sweep(tmp_path: Path) -> None:
    """+10 % minimum step time needs +16.36 % step length or +30.33 % foot (Appendix B), paper: 17 % and 30 %.

    Independent derivation: brentq on eq. (47), d_inf = l e/(1 - e) + r_max + tau/(m g)(1 - e^{-w dt_RM})^2 with
    e = exp(-w dt_s), written out here; the sweep interpolates the library's d_inf on a grid.
    """
    spec = studies.load_spec(studies.example_path("sec9_1_tradeoff"))
    studies.run_study(spec, tmp_path / "s", workers=0)
    res = studies.load_results(tmp_path / "s")
    assert isinstance(spec, studies.SweepSpec)
    step = studies.tradeoff_curve(spec, res.table, spec.tradeoff[0])
    foot = studies.tradeoff_curve(spec, res.table, spec.tradeoff[1])

    z0, g, lm, ds, r, m, J, th, tau = 0.95, 9.81, 0.7, 0.3, 0.2, 70.0, 8.0, 0.5, 100.0
    w = math.sqrt(g / z0)
    lunge = tau / (m * g) * (1 - math.exp(-w * math.sqrt(J * th / tau))) ** 2

    def d_inf(l_max: float, dt: float, r_max: float) -> float:
        e = math.exp(-w * dt)
        return l_max * e / (1 - e) + r_max + lunge

    target = d_inf(lm, ds, r)
    for f, x_sweep, y_sweep in zip(step["dt_step"], step["required"], foot["required"], strict=True):
        x = brentq(lambda s, f=f: d_inf(lm * s, ds * f, r) - target, 0.5, 3.0, xtol=1e-14)
        y = brentq(lambda s, f=f: d_inf(lm, ds * f, r * s) - target, 0.5, 3.0, xtol=1e-14)
        assert x_sweep == pytest.approx(x, rel=1e-9)
        assert y_sweep == pytest.approx(y, rel=1e-9)
    at = step["dt_step"].sub(1.1).abs().idxmin()
    assert step["increase"][at] == pytest.approx(0.1636, abs=5e-5)
    assert foot["increase"][at] == pytest.approx(0.3033, abs=5e-5)
    assert round(100 * foot["increase"][at]) == 30  # the paper's 30 % holds
    assert round(100 * step["increase"][at], 1) == 16.4  # the paper's 17 % is 16.4 % rounded up


def test_sweep_margins_for_given_states(tmp_path: Path) -> None:
    """Random sweep with states: steps and margins equal the library's own single-model computation."""
    d = {"kind": "sweep", "seed": 3, "chunk_size": 3, "model": {"variants": ["finite_foot"]},
         "sweep": {"mode": "random", "samples": 7, "n_max": 2, "parameters": {"l_max": {"min": 0.8, "max": 1.2}},
                   "states": [{"com": [0.3, 0.0], "com_velocity": [0.4, 0.1]},
                              {"com": [0.0, 0.0], "com_velocity": [0.0, 0.0], "foot_yaw": 0.3}]}}
    spec = spec_from_dict(d)
    studies.run_study(spec, tmp_path / "r", workers=0)
    t = _table(tmp_path / "r")
    assert len(t) == 7 and t["l_max"].between(0.8, 1.2).all() and t["l_max"].nunique() == 7
    base = presets.anthropomorphic().without_reaction_mass()
    for _, row in t.iterrows():
        m = base.__class__(base.z0, row["l_max"] * base.l_max, base.dt_step, base.g, foot=base.foot, mass=base.mass)
        assert row["d_inf"] == pytest.approx(m.capture_limit_inf(), rel=1e-12)
        from capturability import State

        s0 = State(com=(0.3, 0.0), com_velocity=(0.4, 0.1), foot_yaw=float(m.foot.optimal_yaw(math.atan2(
            0.1 / m.omega0, 0.3 + 0.4 / m.omega0))))
        steps = m.steps_to_capture(s0)
        assert row["s0_steps"] == steps
        assert row["s0_margin_1"] == pytest.approx(m.capture_regions(s0, n_max=2).margin(1), rel=1e-9)
        assert row["s1_steps"] == 0  # standing on the foot


# ---------------------------------------------------------------------------- basins

def test_basin_matches_the_closed_form_limits(serial: dict[str, pd.DataFrame]) -> None:
    """Just after a step with the toe toward the ICP the N-step basin is the disk |ICP| <= d_N (eq. 16, 26a, 45b):
    every cell's steps_to_capture equals the smallest N with |ICP| <= d_N, from the closed forms written here."""
    spec = spec_from_dict(BASIN)
    t = serial["basin"]
    gx = np.linspace(-0.75, 0.75, 61)
    multi = np.unravel_index(t["cell"].to_numpy(), spec.shape())
    tss = np.array([0.0, 0.1])[multi[0]]
    radius = np.hypot(gx[multi[1]], gx[multi[2]])
    g, lm, ds, r, w = 9.81, 0.7, 0.3, 0.2, math.sqrt(9.81 / 0.95)
    e = math.exp(-w * ds)
    lunge = 100.0 / (70 * g) * (1 - math.exp(-w * math.sqrt(8 * 0.5 / 100.0))) ** 2
    checked = 0
    for name, rmax, dl in (("point_foot", 0.0, 0.0), ("finite_foot", r, 0.0), ("reaction_mass", r, lunge)):
        sel = (t["model"] == name).to_numpy() & (tss == 0.0)
        d = np.array([rmax + dl + lm * e * (1 - e**n) / (1 - e) for n in range(60)])
        d_inf = rmax + dl + lm * e / (1 - e)
        rad = radius[sel]
        expect = np.where(rad > d_inf, NOT_CAPTURABLE, np.searchsorted(d, rad - 1e-12))
        if rmax == 0.0 and dl == 0.0:
            expect = np.where((expect == 0) & (rad > 0.0), 1, expect)  # a point foot needs a step unless ICP = ankle
        near = np.min(np.abs(rad[:, None] - np.append(d, d_inf)[None, :]), axis=1) < 1e-9
        got = t["steps"].to_numpy()[sel]
        assert np.array_equal(got[~near], expect[~near]), name
        checked += int((~near).sum())
        # 0.1 s after the step the next one is allowed 0.1 s sooner (Sec. 5.2): no cell needs more steps than just after it
        later = t["steps"].to_numpy()[(t["model"] == name).to_numpy() & (tss == 0.1)]
        code = lambda a: np.where(a == NOT_CAPTURABLE, 10**6, np.where(a == INFINITE_STEPS, 10**5, a))  # noqa: E731
        assert np.all(code(later) <= code(got)) and np.any(code(later) < code(got))
    assert checked > 3 * 3700
    summary = kinds.summarize(spec, t)
    assert summary["models"]["point_foot"]["0"] == 2  # the cell at the ankle, in both slices


def test_basin_figure_draws_the_circles(serial: dict[str, pd.DataFrame], tmp_path: Path) -> None:
    spec = spec_from_dict(BASIN)
    res = studies.StudyResult(spec, serial["basin"], {}, [], tmp_path)
    fig = kinds_plotting().basin_figure(res)
    axes = fig.axes[:6]
    for ax in axes[:2]:
        gids = {ln.get_gid() for ln in ax.lines}
        assert {"d_0", "d_1", "d_4", "d_inf"} <= gids
        radius = max(np.hypot(*ln.get_xydata().T).max() for ln in ax.lines if ln.get_gid() == "d_inf")
        assert radius == pytest.approx(presets.anthropomorphic().point_foot().capture_limit_inf(), rel=1e-9)
    paths = res.plot(tmp_path / "figs")
    assert paths[0].is_file() and paths[0].stat().st_size > 20_000


def kinds_plotting() -> Any:
    from capturability.studies import plotting

    return plotting


# ---------------------------------------------------------------------------- Monte Carlo

def test_monte_carlo_success_crosses_one_half_at_m_omega0_dN(tmp_path: Path) -> None:
    """Point foot, push at the step, +-3 % step-length uncertainty: the push threshold is m w0 d_N(l_max), uniform
    on m w0 d_N * [0.97, 1.03] (d_N is linear in l_max), so P(recovered in <= N steps) is symmetric about the nominal
    m w0 d_N and the fraction of successes among pushes in any window centred on it is 1/2. That fraction, for a
    window of +-8 N s, must contain 1/2 in its Wilson interval (z = 3), and the binned curve must cross 1/2 within
    one bin of m w0 d_N, for N = 1, 2, 3. In this process (the scalar simulator: parameter uncertainty; the engine's
    worker counts are the other tests')."""
    d = {"kind": "monte_carlo", "name": "mc_cross", "seed": 11, "chunk_size": 30, "model": {"variants": ["point_foot"]},
         "monte_carlo": {"pushes": 120, "impulse": {"min": 45.0, "max": 105.0}, "n_max": 3, "bins": 20,
                         "control_dt": 0.3, "uncertainty": {"l_max": 0.03}}}
    spec = spec_from_dict(d)
    assert isinstance(spec, studies.MonteCarloSpec) and not kinds.uses_batch(spec, "minimum_step")
    report = studies.run_study(spec, tmp_path / "mc", workers=0)
    assert report.where == "in-process" and len(report.computed) == 4
    t = _table(tmp_path / "mc")
    m = presets.anthropomorphic().point_foot()
    bin_width = 60.0 / 20
    for n in (1, 2, 3):
        p_n = 70.0 * m.omega0 * m.capture_limit(n)
        near = kinds.success_near(t, n, p_n, 8.0)
        lo, hi = kinds.wilson_interval(near["k"], near["n"], z=3.0)
        assert near["n"] >= 20
        assert lo <= 0.5 <= hi, (n, near)
        cross = kinds.crossing(kinds.success_curve(spec, t, n))
        assert abs(cross - p_n) <= bin_width, (n, cross, p_n)
        # beyond the +-3 % band the outcome is certain
        imp = t["impulse"].to_numpy()
        ok = kinds.success(t, n)
        assert ok[imp < 0.96 * p_n].all() and not ok[imp > 1.04 * p_n].any()
    assert kinds.agreement(t, 3) >= 0.99


def test_monte_carlo_batch_simulation_without_uncertainty(tmp_path: Path) -> None:
    """Without parameter uncertainty the vectorised simulator runs the pushes (simulator = "auto"), and the success
    probability is a step at m w0 d_N: every push below it is recovered in <= N steps, none above (N = 1, 2, 3)."""
    d = {"kind": "monte_carlo", "name": "mc_step", "seed": 2, "chunk_size": 300, "model": {"variants": ["point_foot"]},
         "monte_carlo": {"pushes": 600, "impulse": {"min": 45.0, "max": 105.0}, "n_max": 3, "control_dt": 0.3}}
    spec = spec_from_dict(d)
    assert isinstance(spec, studies.MonteCarloSpec) and kinds.uses_batch(spec, "minimum_step")
    studies.run_study(spec, tmp_path / "mc", workers=0)
    t = _table(tmp_path / "mc")
    m = presets.anthropomorphic().point_foot()
    imp = t["impulse"].to_numpy()
    for n in (1, 2, 3):
        p_n = 70.0 * m.omega0 * m.capture_limit(n)
        ok = kinds.success(t, n)
        assert ok[imp < p_n - 1e-6].all() and not ok[imp > p_n + 1e-6].any()
        assert 0 < (imp < p_n).sum() < len(imp)
    assert kinds.agreement(t, 3) == 1.0


# ---------------------------------------------------------------------------- engine

@pytest.fixture(scope="module")
def cluster2() -> Iterator[str]:
    """A local cluster of 2 worker processes shared by the engine tests (address of its scheduler)."""
    from capturability.studies.engine import local_cluster

    with local_cluster(2) as cluster:  # the cluster that run_study(workers=2) starts
        yield cluster.scheduler_address


@pytest.fixture(scope="module")
def cluster8() -> Iterator[str]:
    """A local cluster of 8 single-threaded workers in this process (threads: cheap), reached over TCP on 127.0.0.1."""
    from capturability.studies.engine import local_cluster

    with local_cluster(8, processes=False, protocol="tcp") as cluster:
        yield cluster.scheduler_address


def test_results_identical_for_1_2_and_8_workers_and_in_process(serial: dict[str, pd.DataFrame], cluster2: str,
                                                                cluster8: str, tmp_path: Path) -> None:
    """Per-chunk seeds and chunk-ordered reading: the same bits in-process, on 1, 2 and 8 workers."""
    rep = studies.run_study(spec_from_dict(MC_SMALL), tmp_path / "mc1", workers=1)  # a cluster of its own, stopped after
    assert rep.workers == 1 and rep.where == "local cluster (1 worker)" and len(rep.computed) == rep.n_chunks
    _same(_table(tmp_path / "mc1"), serial["mc"])
    for n, address in ((2, cluster2), (8, cluster8)):
        for name, d in (("basin", BASIN), ("mc", MC_SMALL)):
            rep = studies.run_study(spec_from_dict(d), tmp_path / f"{name}{n}", scheduler=address)
            assert rep.workers == n and len(rep.computed) == rep.n_chunks
            assert rep.worker_writes == rep.n_chunks and rep.client_writes == 0  # they share tmp_path with us
            assert rep.fetched == 0  # every result came as an event with its task's completion, none was fetched
            assert not list((tmp_path / f"{name}{n}" / "chunks").glob(".share-*"))  # the token file is removed
            _same(_table(tmp_path / f"{name}{n}"), serial[name])
            if name == "basin":  # the chunks were spread over the workers (25 chunks)
                assert len(set(rep.chunk_workers.values())) >= min(n, 3), rep.chunk_workers


def _wait_idle(address: str, timeout: float = 30.0) -> None:
    """Wait until no worker of the cluster at ``address`` holds a task (a cancelled chunk that was running
    goes on until it is done: the scheduler forgets it first, its worker when it finishes)."""
    from distributed import Client

    def n_tasks(dask_worker: Any) -> int:
        return len(dask_worker.state.tasks)

    deadline = time.monotonic() + timeout
    with Client(address, timeout="10s") as c:
        while sum(c.run(n_tasks).values()):
            assert time.monotonic() < deadline, "the cluster did not become idle"
            time.sleep(0.05)


def test_interrupted_study_resumes_to_the_same_result(serial: dict[str, pd.DataFrame], cluster2: str, tmp_path: Path) -> None:
    """A study interrupted after a few chunks (KeyboardInterrupt, cluster torn down) resumes where it stopped."""
    out = tmp_path / "b"
    seen: list[int] = []

    def stop_after_three(done: int, total: int) -> None:
        seen.append(done)
        if done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        studies.run_study(spec_from_dict(BASIN), out, scheduler=cluster2, progress=stop_after_three)
    _wait_idle(cluster2)  # a chunk already running when the client stopped still writes its (complete) file
    n_files = len(list((out / "chunks").glob("chunk-*.parquet")))
    total = studies.n_chunks(spec_from_dict(BASIN))
    assert 3 <= n_files < total
    with pytest.raises(studies.StudyStorageError, match="missing"):
        studies.load_results(out)
    (out / "chunks" / "chunk-000999.parquet.tmp").write_bytes(b"half a file")  # debris of a crash
    rep = studies.run_study(spec_from_dict(BASIN), out, workers=0)
    assert rep.reused == n_files and len(rep.computed) == total - n_files
    _same(_table(out), serial["basin"])
    again = studies.run_study(spec_from_dict(BASIN), out, workers=0)  # complete: nothing to do
    assert again.reused == total and not again.computed


def test_resume_refuses_another_spec(tmp_path: Path) -> None:
    out = tmp_path / "o"
    studies.run_study(spec_from_dict(BASIN), out, workers=0)
    other = spec_from_dict({**BASIN, "chunk_size": 1000})
    with pytest.raises(studies.StudyStorageError, match="different study"):
        studies.run_study(other, out, workers=0)
    rep = studies.run_study(other, out, workers=0, overwrite=True)
    assert len(rep.computed) == rep.n_chunks == len(list((out / "chunks").glob("*.parquet")))


def test_a_dying_worker_is_retried_and_reported(serial: dict[str, pd.DataFrame], cluster2: str, tmp_path: Path) -> None:
    """One worker process of the cluster kills itself at its first chunk; its nanny restarts it, Dask reschedules."""
    marker = tmp_path / "crashed"
    rep = studies.run_study(spec_from_dict(BASIN), tmp_path / "c", scheduler=cluster2, _crash_once=marker)
    assert marker.is_file()  # a worker process did kill itself
    assert rep.worker_deaths and "died while running chunk" in rep.worker_deaths[0]
    assert not rep.failed
    _same(_table(tmp_path / "c"), serial["basin"])


def test_local_workers_keep_their_heap_between_chunks(cluster2: str) -> None:
    """The study's local workers start with the malloc settings of engine.MALLOC_ENV (not Dask's trim-everything),
    without Dask's statistical profiler and with the event-loop health check every 0.5 s, also a worker restarted
    after the dying-worker test."""
    from distributed import Client

    from capturability.studies.engine import MALLOC_ENV

    def env() -> dict[str, str | None]:
        return {k: os.environ.get(k) for k in MALLOC_ENV}

    def profiling(dask_worker: Any) -> bool:  # Dask's statistical profiler: a periodic callback every 10 ms
        return "profile" in dask_worker.periodic_callbacks

    def tick_ms(dask_worker: Any) -> float:  # the event loop's health check (Dask's default: every 20 ms)
        return float(dask_worker.periodic_callbacks["tick"].callback_time)

    with Client(cluster2, timeout="10s") as c:
        c.wait_for_workers(2, timeout=60)  # a worker killed by an earlier test may still be restarting
        got = c.run(env)
        profiled = c.run(profiling)
        ticks = c.run(tick_ms)
    assert len(got) == 2 and all(v == MALLOC_ENV for v in got.values()), got
    assert profiled and not any(profiled.values()), profiled
    assert ticks and all(t == 500.0 for t in ticks.values()), ticks


def test_a_study_cluster_starts_without_the_port_8787_warning(tmp_path: Path) -> None:
    """The local cluster of a study puts the scheduler's HTTP server on a random port of 127.0.0.1: no "Port 8787 is
    already in use" warning while another process holds 8787 (held here), and nothing listens beyond 127.0.0.1."""
    import warnings

    from capturability.studies.engine import local_cluster

    hold = socket.socket()
    try:
        hold.bind(("127.0.0.1", 8787))
        hold.listen(1)
    except OSError:  # already held by another process: the same situation
        pass
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rep = studies.run_study(spec_from_dict(MC_SMALL), tmp_path / "w", workers=1)
            with local_cluster(1, processes=False, protocol="tcp") as cluster:
                http = cluster.scheduler.http_server
                assert http.address == "127.0.0.1" and http.port != 8787
    finally:
        hold.close()
    assert rep.workers == 1 and len(rep.computed) == rep.n_chunks
    ports = [str(w.message) for w in caught if "already in use" in str(w.message)]
    assert not ports, ports


def test_a_cluster_without_workers_fails_the_study_after_the_timeout(tmp_path: Path) -> None:
    """A scheduler that has no worker: the wait is given up after ``no_worker_timeout`` (the watchdog of
    engine.drain cancels the chunks), with a clear error, instead of waiting forever."""
    from capturability.studies.engine import local_cluster

    with local_cluster(0, processes=False, protocol="tcp") as cluster:
        t0 = time.monotonic()
        with pytest.raises(studies.StudyFailedError, match="has had no workers for 1 s") as info:
            studies.run_study(spec_from_dict(MC_SMALL), tmp_path / "n", scheduler=cluster.scheduler_address,
                              no_worker_timeout=1.0)
        waited = time.monotonic() - t0
    assert 1.0 < waited < 15.0, waited  # checks every second: given up 1-3 s after the start
    assert not info.value.report.computed and not list((tmp_path / "n" / "chunks").glob("chunk-*.parquet"))


def test_drain_raises_what_the_worker_check_raised(monkeypatch: pytest.MonkeyPatch) -> None:
    """engine.drain's watchdog cannot ask the scheduler for its workers (here: it raises, as when the scheduler is
    gone): the wait ends with that error instead of going on forever, and the pending futures are cancelled."""
    from distributed import Client

    from capturability.studies.engine import drain, local_cluster

    with local_cluster(0, processes=False, protocol="tcp") as cluster, Client(cluster, set_as_default=False) as client:
        fut = client.submit(abs, -1, pure=False)  # never runs: no worker
        monkeypatch.setattr(client, "nthreads", lambda: (_ for _ in ()).throw(OSError("scheduler gone (test)")))
        seen: list[Any] = []
        t0 = time.monotonic()
        with pytest.raises(OSError, match="scheduler gone"):
            drain(client, [fut], lambda f, r: seen.append(f), check_interval=0.1)
        assert time.monotonic() - t0 < 10.0
        assert not seen and fut.cancelled()


def test_send_promptly_lets_the_next_graph_leave_before_the_batch_window_ends() -> None:
    """engine.send_promptly clears the deadline of the client's batched stream to the scheduler, so that the graph
    submitted next leaves at once. Dask's window is 10 ms; here it is stretched to 3 s (on the client's loop) so that
    waiting for it or not is told apart without a benchmark: without send_promptly the second task's result comes
    after the rest of the 3 s window (the control, which shows the test can fail), with it well before."""
    from distributed import Client

    from capturability.studies.engine import local_cluster, send_promptly

    assert send_promptly(object()) is False  # not a Dask client (or a Dask without the attribute): nothing changed
    window = 3.0
    with local_cluster(1, processes=False, protocol="tcp") as cluster, Client(cluster, set_as_default=False) as client:
        comm = client.scheduler_comm
        assert hasattr(comm, "next_deadline") and hasattr(comm, "interval")  # the Dask internals send_promptly uses
        client.sync(lambda: _set_interval(comm, window))

        def waited(prompt: bool) -> float:
            assert client.submit(abs, -1, pure=False).result(timeout=30) == 1  # a batch leaves: a new window opens
            if prompt:
                assert send_promptly(client) is True
            t0 = time.monotonic()
            assert client.submit(abs, -2, pure=False).result(timeout=30) == 2
            return time.monotonic() - t0

        slow, fast = waited(False), waited(True)
    assert slow > 0.5 * window, slow  # the control: the graph waited for the window
    assert fast < 0.5 * window, fast


async def _set_interval(comm: Any, seconds: float) -> None:
    comm.interval = seconds


def test_a_worker_that_cannot_see_the_study_dir_sends_the_file(serial: dict[str, pd.DataFrame], cluster8: str,
                                                                tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Workers that do not read the client's token in the study directory (a remote cluster without a shared
    file system: here the in-process workers of cluster8, told so) send the encoded file; the client writes it."""
    from capturability.studies import engine

    monkeypatch.setattr(engine, "_sees_study_dir", lambda out, token: False)
    rep = studies.run_study(spec_from_dict(BASIN), tmp_path / "f", scheduler=cluster8)
    assert rep.client_writes == rep.n_chunks and rep.worker_writes == 0 and not rep.failed
    assert rep.fetched == rep.n_chunks  # the files came as results, fetched from the workers
    _same(_table(tmp_path / "f"), serial["basin"])


def test_a_worker_written_file_that_does_not_appear_fails_the_chunk(cluster8: str, tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """A worker that says it wrote the chunk file, which the client cannot find (after waiting for a network file
    system's caches): the chunk is failed with a message naming the file, nothing is counted as computed."""
    import functools

    from capturability.studies import engine
    from capturability.studies.storage import StudyDir

    monkeypatch.setattr(StudyDir, "write_chunk", lambda self, spec, index, table, extra=None: self.chunk_path(index))
    monkeypatch.setattr(engine, "_appears", functools.partial(engine._appears, wait=0.1))
    with pytest.raises(studies.StudyFailedError, match="not in .* as seen from here") as info:
        studies.run_study(spec_from_dict(MC_SMALL), tmp_path / "g", scheduler=cluster8)
    rep = info.value.report
    assert sorted(rep.failed) == list(range(rep.n_chunks)) and not rep.computed


def test_chunk_task_writes_only_where_it_reads_the_token(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import pyarrow.parquet as pq

    from capturability.studies import engine
    from capturability.studies.storage import StudyDir

    spec = spec_from_dict(BASIN)
    store = StudyDir(tmp_path / "t")
    store.prepare(spec, studies.n_chunks(spec))
    out = str(store.path.resolve())
    ref = studies.run_chunk(spec, 4)
    # no token file (another machine's directory of the same name): the file comes back as bytes
    res = engine._chunk_task(spec, 4, None, out, "0" * 32)
    assert res["path"] is None and isinstance(res["data"], bytes) and not store.chunk_path(4).exists()
    store.write_chunk_bytes(4, res["data"])
    back = pq.read_table(store.chunk_path(4))
    _same(back.to_pandas(), ref)
    assert json.loads(back.schema.metadata[b"capturability.study"])["chunk"] == 4
    store.chunk_path(4).unlink()
    # a token file with other contents does not count either
    engine.share_token_path(out, "a" * 32).write_text("b" * 32)
    assert engine._chunk_task(spec, 4, None, out, "a" * 32)["data"] is not None
    # the token read there: the worker writes the file itself and returns no rows
    engine.share_token_path(out, "c" * 32).write_text("c" * 32)
    res = engine._chunk_task(spec, 4, None, out, "c" * 32)
    assert res["data"] is None and res["path"] == str(store.chunk_path(4)) and res["rows"] == len(ref)
    _same(pq.read_table(store.chunk_path(4)).to_pandas(), ref)
    assert store.done_chunks(spec) == {4}
    # a worker of another version computes and writes nothing
    store.chunk_path(4).unlink()
    res = engine._chunk_task(spec, 4, None, out, "c" * 32, "0.0.0-other")
    assert res["data"] is None and res["path"] is None and "rows" not in res and not store.chunk_path(4).exists()
    # the token read but the directory not writable (e.g. a read-only mount): the file comes back as bytes

    def refuse(*args: Any, **kwargs: Any) -> Path:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(StudyDir, "write_chunk", refuse)
    res = engine._chunk_task(spec, 4, None, out, "c" * 32)
    assert isinstance(res["data"], bytes) and "PermissionError" in res["write_error"] and not store.chunk_path(4).exists()


@pytest.mark.parametrize("block", [kinds.BASIN_BLOCK, 3])
@pytest.mark.parametrize("foot_yaw", ["toward_icp", 0.4])
def test_basin_cells_with_velocity_axes_are_the_states_of_the_spec(foot_yaw: Any, block: int,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    """Every cell of a basin over ICP x, CoM velocity, CoM y and time since the step, built one by one from the
    spec's definition (CoM = ICP - v / omega0, yaw toward the ICP by the foot's optimal_yaw), has the chunk's steps;
    also with chunks split into blocks of 3 cells (``kinds.BASIN_BLOCK``: 7 = 3 + 3 + 1, grid rows cut mid-way)."""
    monkeypatch.setattr(kinds, "BASIN_BLOCK", block)
    from capturability import State

    d = {"kind": "basin", "name": "v", "chunk_size": 7, "model": {"variants": ["point_foot", "finite_foot"]},
         "basin": {"icp_x": {"min": -0.3, "max": 0.5, "num": 4}, "com_vx": [-0.4, 0.0, 0.5], "com_vy": [0.2],
                   "com_y": {"min": -0.1, "max": 0.2, "num": 3}, "time_since_step": [0.0, 0.3], "foot_yaw": foot_yaw}}
    spec = spec_from_dict(d)
    t = pd.concat([studies.run_chunk(spec, i) for i in range(studies.n_chunks(spec))], ignore_index=True)
    grids = {a: r.grid() for a, r in spec.axes.items()}
    for m in spec.model.models():
        sub = t[t["model"] == m.name]
        assert sorted(sub["cell"]) == list(range(spec.n_items()))
        for cell, steps in zip(sub["cell"], sub["steps"], strict=True):
            idx = dict(zip(grids, np.unravel_index(int(cell), spec.shape()), strict=True))
            v = {a: float(g[idx[a]]) for a, g in grids.items()}
            com = (v["icp_x"] - v["com_vx"] / m.omega0, v["com_y"])
            icp = (com[0] + v["com_vx"] / m.omega0, com[1] + v["com_vy"] / m.omega0)
            yaw = float(m.foot.optimal_yaw(math.atan2(icp[1], icp[0]))) if foot_yaw == "toward_icp" and m.foot_or_none else (
                0.4 if foot_yaw != "toward_icp" else 0.0)
            s = State(com=com, com_velocity=(v["com_vx"], v["com_vy"]), foot_yaw=yaw, time_since_step=v["time_since_step"])
            want = m.steps_to_capture(s)
            code = NOT_CAPTURABLE if want is None else INFINITE_STEPS if want == math.inf else int(want)
            assert steps == code, (m.name, cell, v)
    # flat cell numbers (not a run) give the same states as the run
    m = spec.model.models()[1]
    a, b = kinds.basin_states(spec, m, range(3, 40)), kinds.basin_states(spec, m, np.arange(3, 40))
    for f in ("com", "com_velocity", "foot_yaw", "time_since_step"):
        assert np.array_equal(np.broadcast_to(getattr(a, f), getattr(b, f).shape), getattr(b, f))


@settings(max_examples=200, deadline=None)
@given(shape=hst.lists(hst.integers(1, 7), min_size=1, max_size=4), data=hst.data())
def test_grid_values_are_the_unravelled_grid(shape: list[int], data: Any) -> None:
    """kinds.grid_values (blocks and tiles) against numpy.unravel_index, for every run of cells (edges included)."""
    grids = [np.linspace(-1.0, 1.0, m) + 0.01 * k for k, m in enumerate(shape)]
    total = math.prod(shape)
    start = data.draw(hst.integers(0, total - 1))
    stop = data.draw(hst.integers(start + 1, total))
    got = kinds.grid_values(grids, start, stop)
    ref = np.unravel_index(np.arange(start, stop), shape)
    for g, v, i in zip(grids, got, ref, strict=True):
        assert np.array_equal(v, g[i])


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_unreachable_scheduler_fails_within_seconds(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    port = _free_port()
    t0 = time.perf_counter()
    with pytest.raises(studies.SchedulerUnreachableError, match=f"127.0.0.1:{port}"):
        studies.run_study(spec_from_dict(MC_SMALL), tmp_path / "u", scheduler=f"tcp://127.0.0.1:{port}")
    assert time.perf_counter() - t0 < 5.0
    # a port that accepts connections but never speaks the Dask protocol: refused after --connect-timeout
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    try:
        t0 = time.perf_counter()
        code = cli.main(["study", str(_spec_file(tmp_path, MC_SMALL)), "--out", str(tmp_path / "v"),
                         "--scheduler", f"127.0.0.1:{srv.getsockname()[1]}", "--connect-timeout", "1.5"])
        assert code == 2 and time.perf_counter() - t0 < 10.0
        assert "did not answer" in capsys.readouterr().err
    finally:
        srv.close()


def _spec_file(tmp_path: Path, d: dict[str, Any]) -> Path:
    """Write a spec dict as TOML (the subset used here: tables, lists, numbers, strings)."""
    def val(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, str):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(val(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k} = {val(x)}" for k, x in v.items()) + "}"
        return repr(v)

    lines = [f"{k} = {val(v)}" for k, v in d.items() if not isinstance(v, dict)]
    for k, v in d.items():
        if isinstance(v, dict):
            lines.append(f"[{k}]")
            lines += [f"{kk} = {val(vv)}" for kk, vv in v.items()]
    p = tmp_path / f"{d.get('name', 'spec')}.toml"
    p.write_text("\n".join(lines) + "\n")
    return p


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[str]:
    """A separate `dask scheduler` and `dask worker` process tree on 127.0.0.1, always torn down."""
    if not DASK.is_file():
        pytest.skip(f"{DASK} not found")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")])}
    logs = [open(tmp_path / n, "w") for n in ("scheduler.log", "worker.log")]  # noqa: SIM115
    procs = [subprocess.Popen([str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard",
                               "--dashboard-address", "127.0.0.1:0"],
                              env=env, stdout=logs[0], stderr=subprocess.STDOUT, start_new_session=True)]
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.5).close()
                break
            except OSError:
                if time.monotonic() > deadline or procs[0].poll() is not None:
                    pytest.fail("dask scheduler did not start: " + (tmp_path / "scheduler.log").read_text()[-2000:])
                time.sleep(0.2)
        procs.append(subprocess.Popen([str(DASK), "worker", addr, "--nworkers", "1", "--nthreads", "2", "--no-dashboard",
                                       "--host", "127.0.0.1"], env=env, stdout=logs[1], stderr=subprocess.STDOUT,
                                      start_new_session=True))
        from distributed import Client

        with Client(addr, timeout="10s") as c:
            c.wait_for_workers(1, timeout=60)
        yield addr
    finally:
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in reversed(procs):
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=10)
        for f in logs:
            f.close()


def test_study_on_a_separate_scheduler_and_worker(dask_cluster: str, serial: dict[str, pd.DataFrame], tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    spec_file = _spec_file(tmp_path, BASIN)
    out = tmp_path / "remote"
    assert cli.main(["study", str(spec_file), "--out", str(out), "--scheduler", dask_cluster, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["report"]["where"] == dask_cluster and doc["report"]["workers"] == 1
    assert doc["report"]["computed"] == studies.n_chunks(spec_from_dict(BASIN))
    _same(_table(out), serial["basin"])
    assert json.loads((out / "summary.json").read_text())["kind"] == "basin"
    # the same through $DASK_SCHEDULER_ADDRESS
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", dask_cluster)
    rep = studies.run_study(spec_from_dict(MC_SMALL), tmp_path / "env")
    assert rep.where == dask_cluster
    _same(_table(tmp_path / "env"), serial["mc"])


def test_cli_runs_plots_and_resumes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec_file = _spec_file(tmp_path, MC_SMALL)
    out = tmp_path / "cli"
    assert cli.main(["study", str(spec_file), "--out", str(out), "--workers", "0"]) == 0
    text = capsys.readouterr()
    assert "agreement with theory" in text.out and text.err == ""  # no progress bar when stderr is not a terminal
    assert cli.main(["study", str(spec_file), "--out", str(out), "--workers", "0", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["report"]["computed"] == 0 and doc["report"]["reused"] == studies.n_chunks(spec_from_dict(MC_SMALL))
    assert cli.main(["study", "plot", str(out)]) == 0
    png = Path(capsys.readouterr().out.strip())
    assert png.is_file() and png.parent == out / "figures"
    assert cli.main(["study", "examples"]) == 0
    assert "sec9_1_tradeoff" in capsys.readouterr().out


def test_chunks_carry_spec_and_version(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    from capturability import __version__

    spec = spec_from_dict(BASIN)
    studies.run_study(spec, tmp_path / "m", workers=0)
    files = sorted((tmp_path / "m" / "chunks").glob("*.parquet"))
    assert len(files) == studies.n_chunks(spec)
    meta = json.loads(pq.read_schema(files[2]).metadata[b"capturability.study"])
    assert meta["version"] == __version__ and meta["chunk"] == 2 and spec_from_dict(meta["spec"]) == spec
    # a damaged chunk file is detected and recomputed
    files[1].write_bytes(b"PAR1 broken")
    rep = studies.run_study(spec, tmp_path / "m", workers=0)
    assert rep.computed == [1]
    shutil.rmtree(tmp_path / "m")


def test_progress_bar_only_on_a_terminal(monkeypatch: pytest.MonkeyPatch) -> None:
    from capturability.commands.study import _Bar

    class Tty:
        def __init__(self) -> None:
            self.buf: list[str] = []

        def isatty(self) -> bool:
            return True

        def write(self, s: str) -> None:
            self.buf.append(s)

        def flush(self) -> None:
            pass

    tty = Tty()
    monkeypatch.setattr(sys, "stderr", tty)
    bar = _Bar()
    bar(0, 4)
    bar(4, 4)
    assert "4/4 chunks" in "".join(tty.buf) and "#" * 30 in "".join(tty.buf)


def test_run_study_checks_its_arguments(tmp_path: Path) -> None:
    from capturability.errors import CapturabilityError

    spec = spec_from_dict(MC_SMALL)
    for kw in ({"workers": -1}, {"workers": 1.5}, {"retries": 99}, {"scheduler": "tcp://127.0.0.1:1", "workers": 2}):
        with pytest.raises(CapturabilityError):
            studies.run_study(spec, tmp_path / "x", **kw)  # type: ignore[arg-type]
    assert not (tmp_path / "x").exists()


def test_monte_carlo_with_the_capture_region_stepper(tmp_path: Path) -> None:
    """Controller axis: CaptureRegionStepper(n=2) recovers every push the theory says needs 1 or 2 steps, within
    2 steps, and none that is not capturable (finite foot, pushes at the step)."""
    d = {"kind": "monte_carlo", "name": "mc_crs", "seed": 5, "chunk_size": 3, "model": {"variants": ["finite_foot"]},
         "monte_carlo": {"pushes": 3, "impulse": {"min": 90.0, "max": 160.0}, "n_max": 2,
                         "controllers": ["capture_region:2", "minimum_step"]}}
    studies.run_study(spec_from_dict(d), tmp_path / "crs", workers=0)
    t = _table(tmp_path / "crs")
    assert set(t["controller"]) == {"capture_region:2", "minimum_step"} and len(t) == 6
    pred = t["predicted_steps"].to_numpy()
    ok = kinds.success(t, 2)
    assert ok[(pred >= 1) & (pred <= 2)].all()
    assert not ok[pred == NOT_CAPTURABLE].any()
    assert {1, 2, NOT_CAPTURABLE} <= set(pred.tolist())  # the draw covers the interesting cases

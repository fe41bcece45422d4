"""The study engine: chunks on Dask, Parquet results, resuming, retries and clear failures.

:func:`run_study` runs every missing chunk of a study and writes each finished chunk at
once (:mod:`.storage`), so that an interrupted study resumes where it stopped.

* **Where.** ``workers=0``: in this process, no Dask (the serial baseline). Otherwise, an
  existing cluster when ``scheduler`` (or ``$DASK_SCHEDULER_ADDRESS``) is given, else a
  :class:`distributed.LocalCluster` of ``workers`` single-threaded processes (default: one
  per CPU) on 127.0.0.1, started and stopped by the study.
* **Same bits everywhere.** A chunk is a pure function of ``(spec, index)``
  (:func:`.kinds.run_chunk`, seeds per chunk), and the results are read back in chunk
  order, so 1, 2 or 8 workers and a resumed run give identical tables.
* **Who writes.** A worker that can write into the study directory writes its chunk file
  itself and returns a few numbers; the client only records them. That the worker sees the
  *same* directory is proved, not assumed: the client writes a random token into
  ``DIR/chunks/.share-TOKEN`` and passes the token with every task; a worker that cannot
  read that token there (a remote ``--scheduler`` without a shared file system), or cannot
  write, returns the encoded Parquet file instead, and the client writes it. Either way
  the file's bytes (apart from the chunk's timing in its metadata) and the atomic write
  (temporary name, :func:`os.replace`) are the same.
* **Failures.** A task that raises is retried ``retries`` times; a worker that dies is
  replaced (by its nanny, on a local cluster) and its chunks are rescheduled by Dask; every
  such death is reported in :attr:`StudyReport.worker_deaths`. Chunks that still fail are
  listed and raise :class:`StudyFailedError` after the others are written. A scheduler that
  cannot be reached fails within ``connect_timeout`` seconds (:class:`SchedulerUnreachableError`).
"""

from __future__ import annotations

import contextlib
import copy
import logging
import os
import secrets
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

from ..errors import CapturabilityError
from .kinds import n_chunks, run_chunk
from .spec import StudySpec, load_spec
from .storage import StudyDir, package_version, spec_hash

__all__ = ["SchedulerUnreachableError", "StudyFailedError", "StudyReport", "dask_client", "drain", "local_cluster",
           "probe_scheduler", "run_study", "send_promptly", "share_token_path", "tune_malloc"]

ENV_SCHEDULER = "DASK_SCHEDULER_ADDRESS"
MAX_WORKERS = 512


class SchedulerUnreachableError(CapturabilityError, ConnectionError):
    """The Dask scheduler given by ``--scheduler`` / ``$DASK_SCHEDULER_ADDRESS`` cannot be reached."""


class StudyFailedError(CapturabilityError, RuntimeError):
    """Some chunks failed even after retries; the others are written and the study can be resumed."""

    def __init__(self, message: str, report: StudyReport) -> None:
        self.report = report
        super().__init__(message)


@dataclass
class StudyReport:
    """What :func:`run_study` did.

    Attributes
    ----------
    out : Path
    n_chunks : int
    computed : list of int
        Chunks computed by this run (in completion order).
    reused : int
        Chunks found complete in ``out`` (resumed).
    failed : dict
        Chunk index → error message, for chunks that failed after retries.
    worker_deaths : list of str
        One line per worker that died while it ran chunks of this study.
    where : str
        ``"in-process"``, ``"local cluster (N workers)"`` or the scheduler address.
    workers : int
        Number of workers used (0 in-process).
    wall_time : float
        Seconds from the start of the cluster (or of the first chunk) to the last chunk written.
    compute_time : float
        Sum of the seconds the chunks spent computing on the workers.
    startup_time : float
        Seconds spent starting the local cluster or connecting to the scheduler.
    chunk_workers : dict
        Chunk index → the worker that computed it (its address; ``"in-process"`` without Dask).
    cpu_time : float
        Sum of the CPU seconds of the threads that computed, encoded and wrote the chunks
        (unlike ``compute_time``, not inflated when other processes share the CPUs).
    write_time : float
        Sum of the seconds the chunks spent being encoded and written on the workers.
    worker_writes : int
        Chunks whose file the worker wrote itself (it shares the study directory).
    client_writes : int
        Chunks whose file the worker sent to the client, which wrote it.
    fetched : int
        Results fetched from the workers (a round trip each); the others came as events
        with the tasks' completions (:func:`_chunk_task`'s ``receipt_topic``).
    """

    out: Path
    n_chunks: int
    computed: list[int] = field(default_factory=list)
    reused: int = 0
    failed: dict[int, str] = field(default_factory=dict)
    worker_deaths: list[str] = field(default_factory=list)
    where: str = "in-process"
    workers: int = 0
    wall_time: float = 0.0
    compute_time: float = 0.0
    startup_time: float = 0.0
    chunk_workers: dict[int, str] = field(default_factory=dict)
    cpu_time: float = 0.0
    write_time: float = 0.0
    worker_writes: int = 0
    client_writes: int = 0
    fetched: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {"out": str(self.out), "n_chunks": self.n_chunks, "computed": len(self.computed), "reused": self.reused,
                "failed": {str(k): v for k, v in self.failed.items()}, "worker_deaths": self.worker_deaths,
                "where": self.where, "workers": self.workers, "wall_time_s": self.wall_time,
                "compute_time_s": self.compute_time, "startup_time_s": self.startup_time,
                "workers_used": len(set(self.chunk_workers.values())), "cpu_time_s": self.cpu_time,
                "write_time_s": self.write_time, "worker_writes": self.worker_writes,
                "client_writes": self.client_writes, "fetched": self.fetched}


SHARE_PREFIX = ".share-"


def share_token_path(out: str | os.PathLike[str], token: str) -> Path:
    """The token file by which a worker proves it sees the study directory ``out`` (module docstring)."""
    return Path(out) / "chunks" / f"{SHARE_PREFIX}{token}"


def _sees_study_dir(out: str | None, token: str | None) -> bool:
    if out is None or token is None:
        return False
    try:
        return share_token_path(out, token).read_text() == token
    except (OSError, UnicodeDecodeError):
        return False


def _appears(path: Path, wait: float = 2.0) -> bool:
    """Whether ``path`` is a file, allowing ``wait`` s for a network file system's caches to show
    a file that another machine has just created."""
    deadline = time.monotonic() + wait
    while not path.is_file():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def _chunk_task(spec: StudySpec, index: int, crash_marker: str | None = None, out: str | None = None,
                token: str | None = None, version: str | None = None, receipt_topic: str | None = None) -> dict[str, Any]:
    """Run one chunk on a worker and store it; returns a small dict of what was done.

    The chunk file is written here when the worker reads ``token`` in the study directory
    ``out`` (:func:`share_token_path`) and can write there (``"path"`` in the result);
    otherwise the result carries the encoded file (``"data"``, bytes) for the client to
    write. ``version`` is the client's package version: a worker of another version
    returns its own at once, without computing or writing anything. Also in the result:
    ``rows``, ``seconds`` (computing), ``write_seconds`` (encoding and writing),
    ``cpu_seconds`` (CPU of both), ``version``, ``pid``, ``worker``.

    ``receipt_topic``: on a Dask worker, a result without ``"data"`` is also sent to the
    client as an event of that topic (with ``"index"``), on the streams the task's own
    completion takes right after it, so that the client need not fetch the result
    (:func:`run_study`).

    ``crash_marker`` (tests only): if the file does not exist yet, create it and kill this
    worker process, once, to exercise the engine's handling of dying workers.
    """
    from .storage import encode_chunk

    if crash_marker is not None and not os.path.exists(crash_marker):
        with open(crash_marker, "x") as fh:
            fh.write(f"worker pid {os.getpid()} killed itself at chunk {index}\n")
        os._exit(17)
    worker: Any = None
    try:
        from distributed import get_worker

        worker = get_worker()
        where = str(worker.address)
    except (ImportError, ValueError):  # not on a Dask worker
        where = "in-process"
    res: dict[str, Any] = {"version": package_version(), "pid": os.getpid(), "worker": where, "path": None,
                           "data": None}
    if version is not None and res["version"] != version:
        return _receipt(worker, receipt_topic, index, res)
    t0, c0 = time.perf_counter(), time.thread_time()
    table = run_chunk(spec, index)
    t1 = time.perf_counter()
    extra = {"seconds": t1 - t0}
    written = False
    if _sees_study_dir(out, token):
        try:
            res["path"] = str(StudyDir(out).write_chunk(spec, index, table, extra))  # type: ignore[arg-type]
            written = True
        except OSError as exc:  # e.g. a read-only mount: the client writes it
            res["write_error"] = f"{type(exc).__name__}: {exc}"
    if not written:
        res["data"] = encode_chunk(spec, index, table, extra)
    res.update(rows=len(table), seconds=t1 - t0, write_seconds=time.perf_counter() - t1,
               cpu_seconds=time.thread_time() - c0)
    return _receipt(worker, receipt_topic, index, res)


def _receipt(worker: Any, topic: str | None, index: int, res: dict[str, Any]) -> dict[str, Any]:
    """Send ``res`` (without encoded data) to the client as an event of ``topic`` too; returns ``res``."""
    if worker is not None and topic is not None and res.get("data") is None:
        worker.log_event(topic, {**res, "index": index})
    return res


def _parse_address(address: str) -> tuple[str, int]:
    a = address.strip()
    if "://" not in a:
        a = "tcp://" + a
    u = urlsplit(a)
    if u.scheme not in ("tcp", "tls") or not u.hostname:
        raise SchedulerUnreachableError(f"scheduler address {address!r} must look like tcp://HOST:PORT")
    try:
        port = u.port
    except ValueError as exc:
        raise SchedulerUnreachableError(f"scheduler address {address!r}: bad port") from exc
    return u.hostname, int(port or 8786)


def probe_scheduler(address: str, timeout: float = 5.0) -> None:
    """Check within ``timeout`` seconds that a Dask scheduler answers at ``address``.

    A TCP connection first (nothing listening: :class:`SchedulerUnreachableError` at once),
    then the scheduler's ``identity`` call under a deadline, because
    :class:`distributed.Client` waits forever on a port that accepts connections but never
    answers.
    """
    import asyncio

    from distributed.core import rpc

    host, port = _parse_address(address)
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as exc:
        raise SchedulerUnreachableError(
            f"cannot reach the Dask scheduler at {address} ({exc.strerror or type(exc).__name__}, waited at most "
            f"{timeout:g} s); start one (dask scheduler) or omit --scheduler/{ENV_SCHEDULER} to use a local cluster") from exc
    full = address if "://" in address else f"tcp://{address}"

    async def identity() -> Any:
        r = rpc(full, timeout=timeout)
        try:
            return await r.identity()
        finally:
            await r.close_rpc()

    try:
        ident = asyncio.run(asyncio.wait_for(identity(), timeout))
    except (OSError, TimeoutError, EOFError) as exc:
        raise SchedulerUnreachableError(
            f"the Dask scheduler at {address} did not answer within {timeout:g} s ({type(exc).__name__}); is it a "
            "Dask scheduler?") from exc
    if not isinstance(ident, dict) or ident.get("type") != "Scheduler":
        kind = ident.get("type") if isinstance(ident, dict) else type(ident).__name__
        raise SchedulerUnreachableError(f"{address} is not a Dask scheduler (it says it is a {kind})")


@contextlib.contextmanager
def dask_client(scheduler: str | None, workers: int | None, connect_timeout: float = 5.0) -> Iterator[tuple[Any, str, int]]:
    """A :class:`distributed.Client` for a study (or any batch of tasks), closed on exit.

    Parameters
    ----------
    scheduler : str or None
        Address of an existing Dask scheduler (``tcp://HOST:PORT``): it is probed first
        (:func:`probe_scheduler`), so that an unreachable one fails within
        ``connect_timeout`` s with :class:`SchedulerUnreachableError`. ``None``: a
        :func:`local_cluster` is started, and stopped on exit.
    workers : int or None
        Size of the local cluster (default: one worker per CPU); ignored with ``scheduler``.
    connect_timeout : float
        Seconds to wait for the scheduler (s).

    Yields
    ------
    (client, where, n)
        The client, a description of where the tasks run (the scheduler address or
        ``"local cluster (N workers)"``) and the number of workers (at connection time).
    """
    from distributed import Client

    if scheduler:
        probe_scheduler(scheduler, connect_timeout)
        try:
            client = Client(scheduler, timeout=f"{connect_timeout}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachableError(f"the Dask scheduler at {scheduler} did not answer within {connect_timeout:g} s "
                                            f"({type(exc).__name__}: {exc})") from exc
        try:
            n = len(client.scheduler_info().get("workers", {}))
            yield client, scheduler, n
        finally:
            client.close()
        return
    n = workers or os.cpu_count() or 1
    cluster = local_cluster(n)
    try:
        client = Client(cluster, set_as_default=False)
        try:
            yield client, f"local cluster ({n} worker{'s' if n != 1 else ''})", n
        finally:
            client.close()
    finally:
        cluster.close()


def drain(client: Any, futures: list[Any], on_done: Callable[[Any, Any], None], *, no_worker_timeout: float = 60.0,
          check_interval: float = 1.0, with_results: bool = True) -> bool:
    """Hand each of ``futures`` to ``on_done(future, result)`` as it completes.

    A completed future is finished (``result`` is its result), erred (its task raised after
    its retries, or its worker died too often: ``future.exception()``) or cancelled;
    ``on_done`` tells them apart by ``future.status``. With ``with_results``, the results are
    fetched from the workers in the background as the tasks finish, many at once
    (``as_completed(..., with_results=True)``), not one round trip after another in this
    thread: fetching them one by one made the client the bottleneck of short tasks
    (:func:`run_study` has them sent as events instead and fetches none). This thread sleeps
    until a future is done (no polling interval between a task's end and its hand-over). A watchdog thread
    checks every ``check_interval`` s that the cluster still has a worker, because a cluster
    that has lost every worker would make Dask wait forever; when it has had none for
    ``no_worker_timeout`` s, the remaining futures are cancelled and the wait ends.

    The futures handed over are released in batches, at most one batch per
    ``check_interval`` s while others are still running (so that a long study does not keep
    every result on the workers); the last ones are left to the caller, who closes the client
    or drops them. Releasing them at the very end would only delay the client's closing
    message: Dask's client sends its messages at most every 10 ms.

    Parameters
    ----------
    client : distributed.Client
    futures : list of distributed.Future
    on_done : callable
        Called once per completed future, in completion order, with its result (meaningful
        when ``future.status == "finished"``).
    no_worker_timeout : float
        Seconds (s) the cluster may have no worker at all before the wait is given up.
    check_interval : float
        Seconds (s) between worker checks, and between releases of handed-over futures.
    with_results : bool
        False: the results are not fetched (``on_done`` gets None and fetches what it needs).

    Returns
    -------
    bool
        True when every future was handed over; False when the cluster had no worker for
        ``no_worker_timeout`` s. The futures not handed over are cancelled, also when
        ``on_done`` raises or the wait is interrupted.

    Raises
    ------
    Exception
        What the watchdog's check of the workers raised (e.g. the scheduler is gone), after the
        futures are cancelled.
    """
    from distributed import as_completed

    stop, starved = threading.Event(), threading.Event()
    failure: list[BaseException] = []

    def give_up() -> None:  # the pending futures are cancelled, which wakes the main thread
        with contextlib.suppress(Exception):
            client.cancel([f for f in futures if not f.done()])

    def watch() -> None:
        no_workers_since: float | None = None
        while not stop.wait(check_interval):
            try:
                n = len(client.nthreads())
            except Exception as exc:  # noqa: BLE001 - e.g. the scheduler is gone: raised in the main thread
                failure.append(exc)
                starved.set()
                give_up()
                return
            now = time.monotonic()
            if n:
                no_workers_since = None
            elif no_workers_since is None:
                no_workers_since = now
            elif now - no_workers_since > no_worker_timeout:
                starved.set()
                give_up()
                return

    queue = as_completed(futures, loop=client.loop, with_results=with_results, raise_errors=False)
    watchdog = threading.Thread(target=watch, name="capturability-drain-watchdog", daemon=True)
    watchdog.start()
    handled: list[Any] = []
    last_release = time.monotonic()
    try:
        while not queue.is_empty():
            for item in queue.next_batch(block=True):
                fut, result = item if with_results else (item, None)
                if starved.is_set() and fut.status == "cancelled":
                    continue  # given up by the watchdog: not handed over (the chunks finished meanwhile are)
                on_done(fut, result)
                handled.append(fut)
            now = time.monotonic()
            if now - last_release >= check_interval and not queue.is_empty():
                for fut in handled:
                    fut.release()
                handled.clear()
                last_release = now
        if failure:
            raise failure[0]
        return not starved.is_set()
    finally:
        stop.set()
        watchdog.join()
        unfinished = [f for f in futures if not f.done()]
        if unfinished:
            client.cancel(unfinished)


#: glibc malloc settings of the study's local workers (environment variables read at process start):
#: allocations below 32 MiB come from the heap, and up to 128 MiB of freed heap is kept instead of
#: being returned to the system (see :func:`local_cluster`).
MALLOC_ENV = {"MALLOC_MMAP_THRESHOLD_": str(32 << 20), "MALLOC_TRIM_THRESHOLD_": str(128 << 20)}


def tune_malloc() -> bool:
    """Apply :data:`MALLOC_ENV` to this process (glibc ``mallopt``); False where it does not apply.

    For a process that computes chunks itself (a benchmark's in-process baseline), so that it
    allocates as the study's workers do. Changes the process-wide allocator: not called by the
    library on its own.
    """
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    if not name:
        return False
    try:
        libc = ctypes.CDLL(name)
        m_trim_threshold, m_mmap_threshold = -1, -3  # <malloc.h>
        return bool(libc.mallopt(m_mmap_threshold, int(MALLOC_ENV["MALLOC_MMAP_THRESHOLD_"]))
                    and libc.mallopt(m_trim_threshold, int(MALLOC_ENV["MALLOC_TRIM_THRESHOLD_"])))
    except (OSError, AttributeError):  # not glibc
        return False


def local_cluster(n_workers: int, **kwargs: Any) -> Any:
    """A :class:`distributed.LocalCluster` of ``n_workers`` single-threaded worker processes on 127.0.0.1.

    The workers' allocator is set so that a chunk's large numpy temporaries (a 250,000-state
    basin chunk: about ten arrays of 2-4 MB) reuse the memory of the previous chunk instead of
    each being a fresh ``mmap`` whose pages fault in one by one (:data:`MALLOC_ENV`). Glibc's
    default (a dynamic mmap threshold, trimming above 128 kB of free heap) and Dask's own
    ``MALLOC_TRIM_THRESHOLD_=65536`` both return the memory to the system after every chunk:
    the states of a basin chunk took 14.3 ms CPU that way and 3.6 ms with these settings, the
    whole chunk 19 ms and 13 ms (``bench/studies.py`` shape, one process).

    No dashboard, and no fixed port: ``dashboard_address=None`` only leaves out the Bokeh
    pages, the scheduler still starts its HTTP server (health and metrics routes) on port
    8787, or on a random port with a "Port 8787 is already in use" warning when another
    cluster has it. The scheduler's own options (LocalCluster's ``scheduler_kwargs``:
    ``dashboard=False``, ``dashboard_address="127.0.0.1:0"``) put that server on a random
    port of 127.0.0.1. ``kwargs`` are passed to :class:`~distributed.LocalCluster` (its
    ``scheduler_kwargs`` merged over these).

    The workers do not run Dask's statistical profiler (``distributed.worker.profile.enabled``),
    which samples every thread's stack every 10 ms for the dashboard's profile page: there is no
    dashboard, and the samples took the GIL from the chunk being computed (worker CPU outside the
    chunks, 10 basin chunks of 10^6 cells: 48 ms with it, 39 ms without, load 3.3). Their event
    loops, and those of the scheduler and the nannies, check their health every 0.5 s instead of
    every 20 ms (``distributed.admin.tick.interval``; Dask warns of a loop blocked for longer than
    ``tick.limit``, 3 s, either way): 50 wake-ups a second fewer per process (worker CPU outside
    the chunks per 10-chunk run 23 -> 20 ms, this process 40 -> 30 ms, load 2.4).
    """
    import dask
    from distributed import LocalCluster

    sched = {"dashboard": False, "dashboard_address": "127.0.0.1:0", **(kwargs.pop("scheduler_kwargs", None) or {})}
    opts: dict[str, Any] = {"threads_per_worker": 1, "processes": True, "host": "127.0.0.1", "scheduler_port": 0,
                            "dashboard_address": None, "silence_logs": logging.ERROR, "scheduler_kwargs": sched, **kwargs}
    env: dict[str, Any] = {f"distributed.nanny.pre-spawn-environ.{k}": v for k, v in MALLOC_ENV.items()}
    env["distributed.worker.profile.enabled"] = False
    env["distributed.admin.tick.interval"] = "500ms"
    with dask.config.set(env):
        if opts["processes"] and "config" not in opts:
            # the nanny's copy of the configuration, for the worker it starts and those it restarts after a death:
            # a shallow merge with this process's, whose nested values go back when this block ends
            opts["config"] = {"distributed": copy.deepcopy(dask.config.get("distributed"))}
        return LocalCluster(n_workers=n_workers, **opts)


def send_promptly(client: Any) -> bool:
    """Let the client's next message to the scheduler leave at once instead of up to 10 ms later.

    A :class:`distributed.Client` sends its messages to the scheduler in batches, at most one
    batch per 10 ms (``BatchedSend(interval="10ms")``, not configurable). Connecting sends a
    batch (the client's topic subscriptions), so a graph submitted right after the connection
    waited for the rest of that window: the first chunk of a study started 18 ms after
    :func:`run_study` was called, 8 ms with this (``bench/studies.py``, 10^6-cell basin
    chunks), on every run and for every worker count alike. Only the deadline of the next
    batch is cleared, on the client's event loop before the messages that follow (callbacks
    run in order); later messages are batched as usual.

    Uses the ``scheduler_comm.next_deadline`` attribute of Dask's batched stream; where a
    Dask version does not have it, nothing is changed (the study is only 10 ms slower) and
    False is returned. ``tests/test_studies.py`` checks that the installed Dask has it.
    """
    comm = getattr(client, "scheduler_comm", None)
    loop = getattr(client, "loop", None)
    if comm is None or loop is None or not hasattr(comm, "next_deadline"):
        return False

    def clear() -> None:
        comm.next_deadline = None

    loop.add_callback(clear)
    return True


def _deaths(client: Any, keys: dict[str, int]) -> list[str]:
    """Lines for the workers that left unexpectedly while processing chunks of this study."""
    out: list[str] = []
    try:
        events = client.get_events("all")
    except Exception:  # noqa: BLE001 - reporting must not fail the study
        return out
    for _, msg in events:
        if not isinstance(msg, dict) or msg.get("action") != "remove-worker" or msg.get("expected"):
            continue
        ours = sorted(keys[k] for k in msg.get("processing-tasks", ()) if k in keys)
        if ours:
            out.append(f"worker {msg.get('worker', '?')} died while running chunk(s) {ours}; rescheduled on another worker")
    return out


def run_study(spec: StudySpec | str | os.PathLike[str], out: str | os.PathLike[str], *, scheduler: str | None = None,
              workers: int | None = None, retries: int = 2, overwrite: bool = False, connect_timeout: float = 5.0,
              progress: Callable[[int, int], None] | None = None, no_worker_timeout: float = 60.0,
              _crash_once: str | os.PathLike[str] | None = None) -> StudyReport:
    """Run (or resume) a study and write its results to ``out``.

    Parameters
    ----------
    spec : StudySpec or path
        The study, or a TOML file (:func:`~capturability.studies.load_spec`).
    out : path
        The study directory (created; an existing one of the same study is resumed).
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://HOST:PORT``); default
        ``$DASK_SCHEDULER_ADDRESS``, else a local cluster.
    workers : int, optional
        Local cluster size (default: the number of CPUs); 0 runs in this process without Dask.
    retries : int
        Retries of a chunk whose task raised (0 … 10).
    overwrite : bool
        Discard the results in ``out`` instead of resuming.
    connect_timeout : float
        Seconds to wait for the scheduler.
    progress : callable, optional
        ``progress(done, total)`` after every chunk (including the reused ones, at the start).
    no_worker_timeout : float
        Give up (:class:`StudyFailedError`, the finished chunks kept) when the cluster has had
        no worker for this many seconds.
    """
    if not isinstance(spec, StudySpec):
        spec = load_spec(Path(spec))
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or not 0 <= workers <= MAX_WORKERS):
        raise CapturabilityError(f"workers must be an integer in [0, {MAX_WORKERS}] (got {workers!r})")
    if isinstance(retries, bool) or not isinstance(retries, int) or not 0 <= retries <= 10:
        raise CapturabilityError(f"retries must be an integer in [0, 10] (got {retries!r})")
    scheduler = scheduler or os.environ.get(ENV_SCHEDULER) or None
    if scheduler and workers:
        raise CapturabilityError("give either a scheduler address or a number of local workers, not both")
    total = n_chunks(spec)
    store = StudyDir(out)
    store.prepare(spec, total, overwrite=overwrite)
    done = store.done_chunks(spec)
    todo = [i for i in range(total) if i not in done]
    report = StudyReport(Path(out), total, reused=len(done))
    if progress is not None:
        progress(len(done), total)
    if not todo:
        return report
    t0 = time.perf_counter()
    marker = None if _crash_once is None else str(_crash_once)
    version = package_version()

    def finish(index: int, res: dict[str, Any]) -> None:
        if res["version"] != version:
            raise StudyFailedError(f"a worker runs capturability {res['version']}, this is {version}; "
                                   "install the same version on every worker", report)
        if res.get("data") is not None:
            store.write_chunk_bytes(index, res["data"])
            report.client_writes += 1
        elif not _appears(store.chunk_path(index)):
            report.failed[index] = (f"the worker wrote {res.get('path')}, which is not in {store.chunks} as seen "
                                    "from here")
            return
        else:
            report.worker_writes += 1
        report.computed.append(index)
        report.chunk_workers[index] = str(res.get("worker", "?"))
        report.compute_time += float(res["seconds"])
        report.write_time += float(res.get("write_seconds", 0.0))
        report.cpu_time += float(res.get("cpu_seconds", 0.0))
        if progress is not None:
            progress(len(done) + len(report.computed), total)

    token = secrets.token_hex(16)
    share = share_token_path(store.path.resolve(), token)
    share.write_text(token)
    try:
        if workers == 0 and not scheduler:
            report.where, report.workers = "in-process", 0
            for i in todo:
                finish(i, _chunk_task(spec, i, None, str(store.path.resolve()), token, version))
            report.wall_time = time.perf_counter() - t0
            return report

        with dask_client(scheduler, workers, connect_timeout) as (client, where, n):
            report.where, report.workers = where, n
            report.startup_time = time.perf_counter() - t0
            t1 = time.perf_counter()
            tag = spec_hash(spec)[:12]
            keys = {f"study-{tag}-chunk-{i:06d}": i for i in todo}
            # one graph for all chunks (one message to the scheduler, the spec serialised once), not a submit each,
            # sent at once rather than in the client's next 10 ms batch window (send_promptly)
            # the workers' results come as events on the streams that already carry each task's completion (in
            # order: the event first), not fetched one by one (two round trips each, through the scheduler): this
            # process's CPU per 10-chunk basin study 20-25 -> 14 ms, which the two workers on two CPUs shared
            topic = f"capturability-study-{token}"
            receipts: dict[int, dict[str, Any]] = {}
            client.subscribe_topic(topic, lambda event: receipts.__setitem__(int(event[1]["index"]), event[1]))
            send_promptly(client)
            futures = client.map(_chunk_task, [spec] * len(todo), todo, key=list(keys), retries=retries, pure=False,
                                 crash_marker=marker, out=str(store.path.resolve()), token=token, version=version,
                                 receipt_topic=topic)

            def on_done(fut: Any, result: Any) -> None:
                i = keys[fut.key]
                if fut.status == "finished":
                    got = receipts.pop(i, None)
                    if got is None:  # no event: the worker sent the file itself, for this process to write
                        got = fut.result()
                        report.fetched += 1
                    finish(i, got)
                else:
                    exc = fut.exception()
                    report.failed[i] = f"{type(exc).__name__}: {exc}"

            try:
                if not drain(client, futures, on_done, no_worker_timeout=no_worker_timeout, with_results=False):
                    raise StudyFailedError(
                        f"the cluster ({where}) has had no workers for {no_worker_timeout:g} s; "
                        f"{len(report.computed)} chunks are written, run again to resume", report)
            finally:
                report.worker_deaths = _deaths(client, keys)
            report.wall_time = time.perf_counter() - t1
    finally:
        share.unlink(missing_ok=True)
    if report.failed:
        first = min(report.failed)
        raise StudyFailedError(f"{len(report.failed)} of {total} chunks failed after {retries} retries (chunk {first}: "
                               f"{report.failed[first]}); the others are written, run again to resume", report)
    return report

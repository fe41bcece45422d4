"""Many trials at once: :func:`analyse_folder` (one row per step, trial and subject columns).

The trials run on Dask (the distributed engine of :mod:`capturability.studies`): an existing
cluster when ``scheduler`` (or ``$DASK_SCHEDULER_ADDRESS``) is given, else a local cluster of
single-threaded worker processes sized to the machine (one per CPU, at most one per file),
started and stopped by the call; ``workers=0`` runs in this process without Dask (the serial
baseline). The unit of work is :func:`analyse_one` (picklable, a pure function of the file and
the options), which the study engine's ``gait`` kind calls too; the rows are put together in
file order, so serial and parallel runs give identical tables.

A trial that fails is *not* skipped and does not stop the others: it gives one row with the
``error`` column set (the message, no traceback) and NaN measures, and is listed in
``df.attrs["errors"]``. That includes a worker process that dies while analysing a file (Dask
retries it on another worker first) and, when the cluster has had no worker at all for
``no_worker_timeout`` seconds, every trial not analysed by then.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

from ..errors import CapturabilityError, InvalidParameterError

__all__ = ["ENV_SCHEDULER", "MAX_FILES", "analyse_folder", "analyse_one", "find_c3d_files"]

#: Files per folder-mode run before the request is refused (a typed error, never an exhausted machine).
MAX_FILES = 100_000
#: Environment variable with the address of an existing Dask scheduler (as for ``capturability study``).
ENV_SCHEDULER = "DASK_SCHEDULER_ADDRESS"
#: Largest local cluster.
MAX_WORKERS = 512


def find_c3d_files(root: str | os.PathLike[str]) -> list[Path]:
    """All ``*.c3d`` files under ``root`` (recursively, case-insensitive), sorted."""
    p = Path(root)
    if not p.is_dir():
        raise InvalidParameterError("path", f"{p} is not a folder")
    files = sorted(f for f in p.rglob("*") if f.is_file() and f.suffix.lower() == ".c3d")
    if len(files) > MAX_FILES:
        raise InvalidParameterError("path", f"{p} holds {len(files)} C3D files; at most {MAX_FILES} per run")
    return files


def _error_row(path: str | os.PathLike[str], subject: str | None, msg: str) -> dict[str, Any]:
    return {"trial": Path(path).stem, "subject": subject or Path(path).parent.name, "file": str(path), "error": msg}


def _message(exc: BaseException) -> str:
    text = str(exc).splitlines()[0] if str(exc) else ""
    return text or type(exc).__name__


def analyse_one(path: str | os.PathLike[str], options: dict[str, Any] | None = None,
                subject: str | None = None) -> tuple[list[dict[str, Any]], str | None]:
    """Analyse one file; returns (step rows, error message or None). Never raises for bad data."""
    from .analysis import analyse

    opts = dict(options or {})
    try:
        res = analyse(path, subject=subject, **opts)
        if not subject and not res.subject:
            res.subject = Path(path).parent.name
        rows = res.to_dataframe("steps").to_dict("records")
        for r in rows:
            r["file"] = str(path)
            r["error"] = ""
            r["belt_method"] = res.belt["method"]
            r["omega0_source"] = res.pendulum_length_source
            r["events_method"] = res.events.method
        return rows, None
    except (CapturabilityError, ValueError, TypeError, OSError) as exc:
        msg = _message(exc)
        return [_error_row(path, subject, msg)], msg
    except Exception as exc:  # noqa: BLE001 - one trial's unexpected failure must not stop a data set
        msg = f"internal error ({type(exc).__name__}: {_message(exc)}); please report it"
        return [_error_row(path, subject, msg)], msg


def _files(paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]]) -> list[Path]:
    if isinstance(paths, (str, os.PathLike)) and Path(paths).is_dir():
        return find_c3d_files(paths)
    if isinstance(paths, (str, os.PathLike)):
        return [Path(paths)]
    files = [Path(p) for p in paths]
    if len(files) > MAX_FILES:
        raise InvalidParameterError("paths", f"{len(files)} files; at most {MAX_FILES} per run")
    return files


def analyse_folder(paths: str | os.PathLike[str] | Iterable[str | os.PathLike[str]], *, workers: int | None = None,
                   scheduler: str | None = None, connect_timeout: float = 5.0, no_worker_timeout: float = 60.0,
                   progress: Callable[[int, int, str], None] | None = None, subjects: Sequence[str] | None = None,
                   **options: Any) -> Any:
    """Analyse many C3D trials on Dask; a pandas DataFrame with one row per step of every trial.

    Parameters
    ----------
    paths : folder or iterable of files
        A folder (searched recursively for ``*.c3d``) or the files themselves.
    workers : int, optional
        Size of the local Dask cluster (default: one worker process per CPU, at most one per
        file; a single file runs in this process); ``0``: in this process, without Dask.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://HOST:PORT``); default
        ``$DASK_SCHEDULER_ADDRESS``, else a local cluster. Its workers need ``capturability[gait]``
        and read the files by the same paths.
    connect_timeout : float
        Seconds to wait for the scheduler (and for it to have a worker) before
        :class:`~capturability.studies.SchedulerUnreachableError`.
    no_worker_timeout : float
        Seconds the cluster may have no worker at all (every worker died or left) before the
        trials not yet analysed are given up: error rows, the finished ones kept.
    progress : callable, optional
        ``progress(done, total, file)`` after each trial (e.g. a progress bar).
    subjects : sequence of str, optional
        Subject name per file (default: the file's ``SUBJECTS:NAMES``, else its folder name).
    **options
        Passed to :func:`capturability.gait.analyse` (e.g. ``cutoff=6.0``, ``belt_speed=0``).

    Returns
    -------
    pandas.DataFrame
        The step columns of :meth:`GaitStability.to_dataframe` plus ``file``, ``error``,
        ``belt_method``, ``omega0_source``, ``events_method``, in file order. A failed trial has
        one row with ``error`` set. ``df.attrs["errors"]`` lists (file, message) of the failures;
        ``df.attrs["where"]`` says where the trials ran (``"in-process"``, ``"local cluster (N
        workers)"`` or the scheduler address).
    """
    import pandas as pd

    files = _files(paths)
    if subjects is not None and len(subjects) != len(files):
        raise InvalidParameterError("subjects", f"subjects must have one name per file ({len(files)}; got {len(subjects)})")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or not 0 <= workers <= MAX_WORKERS):
        raise InvalidParameterError("workers", f"workers must be an integer in [0, {MAX_WORKERS}] (got {workers!r})")
    if isinstance(connect_timeout, bool) or not isinstance(connect_timeout, (int, float)) or not connect_timeout > 0:
        raise InvalidParameterError("connect_timeout", f"connect_timeout must be > 0 seconds (got {connect_timeout!r})")
    if isinstance(no_worker_timeout, bool) or not isinstance(no_worker_timeout, (int, float)) or not no_worker_timeout > 0:
        raise InvalidParameterError("no_worker_timeout", f"no_worker_timeout must be > 0 seconds (got {no_worker_timeout!r})")
    if scheduler is not None and not isinstance(scheduler, str):
        raise InvalidParameterError("scheduler", f"scheduler must be an address string tcp://HOST:PORT (got {scheduler!r})")
    if workers != 0:
        scheduler = scheduler or os.environ.get(ENV_SCHEDULER) or None
    if scheduler and workers:
        raise InvalidParameterError("workers", "give either a scheduler address or a number of local workers, not both")
    if not callable(progress) and progress is not None:
        raise InvalidParameterError("progress", "progress must be a callable progress(done, total, file)")
    subj: list[str | None] = list(subjects) if subjects is not None else [None] * len(files)
    results: list[tuple[list[dict[str, Any]], str | None]] = [([], None)] * len(files)
    if workers == 0 or (not scheduler and len(files) <= 1):
        where = "in-process"
        for i, f in enumerate(files):
            results[i] = analyse_one(f, options, subj[i])
            if progress:
                progress(i + 1, len(files), str(f))
    else:
        n_local = min(workers or os.cpu_count() or 1, len(files))
        where = _run_dask(files, options, subj, results, scheduler, n_local, connect_timeout, progress, no_worker_timeout)
    rows = [r for rs, _ in results for r in rs]
    df = pd.DataFrame(rows)
    if "error" not in df.columns:
        df["error"] = ""
    df.attrs["errors"] = [(str(files[i]), err) for i, (_, err) in enumerate(results) if err]
    df.attrs["where"] = where
    return df


def _run_dask(files: list[Path], options: dict[str, Any], subj: list[str | None],
              results: list[tuple[list[dict[str, Any]], str | None]], scheduler: str | None, n_local: int,
              connect_timeout: float, progress: Callable[[int, int, str], None] | None,
              no_worker_timeout: float = 60.0) -> str:
    """Run :func:`analyse_one` for every file on a Dask cluster (the study engine's); fills ``results``."""
    import uuid

    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        raise InvalidParameterError("workers", "running trials on Dask needs distributed (pip install "
                                               "'capturability[gait]'); workers=0 runs them in this process") from exc

    from ..studies.engine import SchedulerUnreachableError, dask_client, drain

    tag = uuid.uuid4().hex[:12]
    with dask_client(scheduler, n_local, connect_timeout) as (client, where, _):
        if scheduler:
            try:
                client.wait_for_workers(1, timeout=connect_timeout)
            except TimeoutError as exc:
                raise SchedulerUnreachableError(f"the Dask scheduler at {scheduler} has no worker (waited "
                                                f"{connect_timeout:g} s); start one (dask worker {scheduler})") from exc
        keys = {f"gait-{tag}-{i}": i for i in range(len(files))}
        futures = [client.submit(analyse_one, str(files[i]), options, subj[i], key=k, pure=False)
                   for k, i in keys.items()]
        done = 0

        def finish(i: int, res: tuple[list[dict[str, Any]], str | None]) -> None:
            nonlocal done
            results[i] = res
            done += 1
            if progress:
                progress(done, len(files), str(files[i]))

        pending = set(keys.values())

        def on_done(fut: Any, result: Any) -> None:
            i = keys[fut.key]
            pending.discard(i)
            if fut.status == "finished":
                finish(i, result)
            else:  # an unexpected exception outside the analysis, or the worker died (KilledWorker)
                err = fut.exception()
                msg = f"{type(err).__name__}: {_message(err)}" if err is not None else f"task {fut.status}"
                finish(i, ([_error_row(files[i], subj[i], msg)], msg))

        drain(client, futures, on_done, no_worker_timeout=no_worker_timeout, check_interval=0.5)
        for i in sorted(pending):  # only after the cluster had no worker for no_worker_timeout seconds
            msg = f"not analysed: the Dask cluster ({where}) had no worker for {no_worker_timeout:g} s"
            finish(i, ([_error_row(files[i], subj[i], msg)], msg))
    return where

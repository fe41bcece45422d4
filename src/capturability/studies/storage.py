"""Result storage: one Parquet file per chunk, the spec and the package version as metadata.

Layout of a study directory::

    DIR/study.json                    spec, spec hash, package version, number of chunks
    DIR/chunks/chunk-000042.parquet   rows of chunk 42; schema metadata "capturability.study"
    DIR/summary.json                  written when the study is complete
    DIR/figures/*.png                 ``capturability study plot DIR``

A chunk file is written to a temporary name and renamed into place, so a file that exists
is complete: an interrupted study resumes with the chunks that are missing. A file that
cannot be read (e.g. a disk filled up) is removed and computed again.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import CapturabilityError
from .spec import StudySpec, spec_from_dict

__all__ = ["META_KEY", "StudyResult", "StudyStorageError", "StudyDir", "chunk_table", "encode_chunk", "load_results",
           "spec_hash", "write_options"]

META_KEY = b"capturability.study"
_CHUNK_GLOB = "chunk-*.parquet"


class StudyStorageError(CapturabilityError, OSError):
    """A study directory cannot be used (another study's results, another version, not a study)."""


def package_version() -> str:
    from .. import __version__

    return __version__


def spec_hash(spec: StudySpec) -> str:
    """SHA-256 of the canonical JSON of ``spec.to_dict()``."""
    text = json.dumps(spec.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class StudyDir:
    """A study's output directory (see the module docstring)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.chunks = self.path / "chunks"
        self.manifest = self.path / "study.json"

    def chunk_path(self, index: int) -> Path:
        return self.chunks / f"chunk-{index:06d}.parquet"

    def read_manifest(self) -> dict[str, Any]:
        try:
            data = json.loads(self.manifest.read_text())
        except FileNotFoundError as exc:
            raise StudyStorageError(f"{self.path} is not a study directory (no study.json)") from exc
        except (OSError, json.JSONDecodeError) as exc:
            raise StudyStorageError(f"{self.manifest} cannot be read ({exc})") from exc
        if not isinstance(data, dict) or "spec" not in data:
            raise StudyStorageError(f"{self.manifest} is not a study manifest")
        return data

    def prepare(self, spec: StudySpec, n_chunks: int, *, overwrite: bool = False) -> None:
        """Create the directory for ``spec`` or check that it holds the same study (to resume)."""
        h, ver = spec_hash(spec), package_version()
        if self.path.exists() and not self.path.is_dir():
            raise StudyStorageError(f"--out {self.path} exists and is not a directory")
        if self.manifest.exists():
            old = self.read_manifest()
            if overwrite:
                self.clear()
            elif old.get("spec_hash") != h:
                raise StudyStorageError(
                    f"{self.path} holds the results of a different study ({old.get('spec', {}).get('name', '?')}, "
                    f"spec hash {str(old.get('spec_hash'))[:12]}); choose another --out or pass --overwrite")
            elif old.get("version") != ver:
                raise StudyStorageError(
                    f"{self.path} was computed with capturability {old.get('version')}, this is {ver}; "
                    "pass --overwrite to compute it again")
        elif self.path.exists() and any(self.path.iterdir()):
            if not overwrite:
                raise StudyStorageError(f"--out {self.path} is not empty and is not a study directory")
        self.chunks.mkdir(parents=True, exist_ok=True)
        for stale in self.chunks.glob(".share-*"):  # token files of an interrupted run (engine's module docstring)
            stale.unlink(missing_ok=True)
        if not self.manifest.exists():
            data = {"spec": spec.to_dict(), "spec_hash": h, "version": ver, "kind": spec.kind, "n_chunks": n_chunks}
            tmp = self.manifest.with_suffix(".json.tmp")
            tmp.write_text(json.dumps(data, indent=2))
            os.replace(tmp, self.manifest)

    def clear(self) -> None:
        """Remove the study's own files (manifest, chunks, summary, figures)."""
        for p in (self.manifest, self.path / "summary.json"):
            p.unlink(missing_ok=True)
        for d in (self.chunks, self.path / "figures"):
            if d.is_dir():
                shutil.rmtree(d)

    def done_chunks(self, spec: StudySpec) -> set[int]:
        """Indices of the complete chunk files of ``spec``; unreadable or foreign files are removed."""
        h = spec_hash(spec)
        done: set[int] = set()
        if not self.chunks.is_dir():
            return done
        for tmp in self.chunks.glob("*.tmp"):
            tmp.unlink(missing_ok=True)
        for f in sorted(self.chunks.glob(_CHUNK_GLOB)):
            try:
                meta = json.loads(pq.read_schema(f).metadata[META_KEY])
                ok = meta["spec_hash"] == h and f == self.chunk_path(int(meta["chunk"]))
            except Exception:  # noqa: BLE001 - any unreadable file is recomputed
                ok = False
            if ok:
                done.add(int(meta["chunk"]))
            else:
                f.unlink(missing_ok=True)
        return done

    def write_chunk(self, spec: StudySpec, index: int, table: pd.DataFrame, extra: dict[str, Any] | None = None) -> Path:
        """Write one chunk atomically with the spec and the package version as schema metadata."""
        dest = self.chunk_path(index)
        tmp = _tmp_name(dest)
        try:
            pq.write_table(chunk_table(spec, index, table, extra), tmp, **write_options(spec))
            os.replace(tmp, dest)
        finally:
            tmp.unlink(missing_ok=True)
        return dest

    def write_chunk_bytes(self, index: int, data: bytes) -> Path:
        """Write an encoded chunk file (:func:`encode_chunk`) atomically."""
        dest = self.chunk_path(index)
        tmp = _tmp_name(dest)
        try:
            tmp.write_bytes(data)
            os.replace(tmp, dest)
        finally:
            tmp.unlink(missing_ok=True)
        return dest


def _tmp_name(dest: Path) -> Path:
    """A temporary name next to ``dest``, unique per writer (two attempts at one chunk never share it);
    :meth:`StudyDir.done_chunks` removes the debris of an interrupted write (``*.tmp``)."""
    return dest.with_name(f"{dest.name}.{uuid.uuid4().hex[:12]}.tmp")


#: Parquet options per study kind. The basin's few-valued columns are dictionary-encoded, its
#: cell numbers (a run of integers) delta-encoded, with no compression on top and no statistics
#: of the model name (one per file): a 250,000-cell chunk is about 11 kB and took 9-12 ms CPU
#: to write, against 1.4 MB and 50-120 ms with the defaults (which dictionary-encode every cell
#: number, then compress) and 3 ms more with the string statistics.
WRITE_OPTIONS: dict[str, dict[str, Any]] = {
    "basin": {"use_dictionary": ["model", "steps"], "column_encoding": {"cell": "DELTA_BINARY_PACKED"},
              "compression": "none", "write_statistics": ["cell", "steps"]},
}


def write_options(spec: StudySpec) -> dict[str, Any]:
    """Keyword arguments of :func:`pyarrow.parquet.write_table` for the chunks of ``spec``."""
    return dict(WRITE_OPTIONS.get(spec.kind, {}))


def chunk_table(spec: StudySpec, index: int, table: pd.DataFrame, extra: dict[str, Any] | None = None) -> pa.Table:
    """The Arrow table of one chunk with the study metadata (spec, spec hash, version, chunk, ``extra``)."""
    t = pa.Table.from_pandas(table, preserve_index=False, nthreads=1)  # no thread pool started per chunk
    meta = {"spec": spec.to_dict(), "spec_hash": spec_hash(spec), "version": package_version(), "chunk": index,
            **(extra or {})}
    return t.replace_schema_metadata({**(t.schema.metadata or {}), META_KEY: json.dumps(meta).encode()})


def encode_chunk(spec: StudySpec, index: int, table: pd.DataFrame, extra: dict[str, Any] | None = None) -> bytes:
    """The bytes of the chunk file :meth:`StudyDir.write_chunk` would write (for a worker that cannot
    write into the study directory itself: the client writes them, :meth:`StudyDir.write_chunk_bytes`)."""
    sink = pa.BufferOutputStream()
    pq.write_table(chunk_table(spec, index, table, extra), sink, **write_options(spec))
    return bytes(sink.getvalue().to_pybytes())


@dataclass
class StudyResult:
    """A study read back from its directory: the spec, all rows (in chunk order) and the manifest."""

    spec: StudySpec
    table: pd.DataFrame
    manifest: dict[str, Any]
    missing: list[int]
    path: Path | None = None

    @property
    def complete(self) -> bool:
        return not self.missing

    def summary(self) -> dict[str, Any]:
        from .kinds import summarize

        return summarize(self.spec, self.table)

    def plot(self, out: str | os.PathLike[str] | None = None) -> list[Path]:
        """Write the study's figures (PNG) to ``out`` (default ``DIR/figures``); returns the paths."""
        from .plotting import plot_study

        return plot_study(self, out)


def load_results(path: str | os.PathLike[str], *, allow_incomplete: bool = False) -> StudyResult:
    """Read a study directory; :class:`StudyStorageError` when chunks are missing (unless ``allow_incomplete``)."""
    d = StudyDir(path)
    man = d.read_manifest()
    spec = spec_from_dict(man["spec"])
    n = int(man["n_chunks"])
    done = d.done_chunks(spec)
    missing = [i for i in range(n) if i not in done]
    if missing and not allow_incomplete:
        raise StudyStorageError(f"{d.path}: {len(missing)} of {n} chunks are missing (first: {missing[0]}); "
                                "run the study again with the same --out to resume it")
    tables = [pq.read_table(d.chunk_path(i)) for i in range(n) if i in done]
    if tables:
        table = pa.concat_tables(tables, promote_options="permissive").to_pandas()
    else:
        table = pd.DataFrame()
    return StudyResult(spec, table, man, missing, d.path)

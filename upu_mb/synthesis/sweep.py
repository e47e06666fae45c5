"""Run a design sweep serially or on Dask, writing Parquet partitions as batches finish (resumable).

* **Tasks.** The designs are cut into batches of ``batch_size`` in design-id order; one task scores one
  batch: it receives the batch's geometry dicts (mm/deg, a few hundred bytes a design) and the
  :class:`~upu_mb.synthesis.scores.ScoreSettings`, builds every geometry on the worker and returns one
  row per design. No model, grid or array is shipped.
* **Executors.** ``workers=0``: in this process, no Dask (the reference). Otherwise
  ``dask.distributed``: a ``LocalCluster`` of ``workers`` single-threaded processes (default), or the
  scheduler at ``scheduler`` (``tcp://HOST:PORT``; workers started with ``dask worker``), reached
  within ``connect_timeout`` seconds or :class:`SchedulerUnreachable`. The scoring is deterministic,
  so the three give identical tables (tested).
* **Partitions.** The client writes each finished batch to ``DIR/parts/part-NNNNNN.parquet`` (pyarrow,
  temporary file in the same directory + ``os.replace``): a killed worker loses only the batch it was
  computing (Dask re-runs it elsewhere), an interrupted sweep keeps every finished batch, and a new
  run with the same space and scoring settings (``DIR/sweep.json`` fingerprint) computes only the
  missing batches. A different space in the same DIR is refused (or cleared with ``fresh=True``).
* **Progress.** A tqdm bar on stderr counts designs as batches complete.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import shutil
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from upu_mb.errors import GeometryError, InputError, UpuError
from upu_mb.fileio import atomic_path, write_text
from upu_mb.geometry import ARRANGEMENTS, geometry_from_dict
from upu_mb.synthesis.scores import ScoreSettings, score_columns, score_geometry
from upu_mb.synthesis.space import NUMERIC_KEYS, Space

PARTS = "parts"
MANIFEST = "sweep.json"
MARKER = ".upu-mb-synthesis"
_PART_RE = re.compile(r"^part-(\d{6})\.parquet$")
SCHEMA_VERSION = 1


class SchedulerUnreachable(UpuError):
    """The Dask scheduler at ``address`` did not answer within ``timeout`` seconds."""

    def __init__(self, address: str, timeout: float, detail: str = "") -> None:
        self.address = address
        self.timeout = timeout
        super().__init__(f"cannot reach the Dask scheduler at {address} within {timeout:g} s"
                         + (f" ({detail})" if detail else "") + "; is `dask scheduler` running there?")


# ----------------------------------------------------------------------------- one batch (runs on a worker)
def design_row(design_id: int, design: dict[str, Any], settings: ScoreSettings) -> dict[str, Any]:
    """One output row: id, every geometry key (mm/deg), ``status`` ("ok" or why the design is invalid), scores.

    An invalid geometry (platform not smaller than the base, stroke too short to stand above the
    base, …) is a row with its reason and empty (null) scores, never an error of the sweep.
    """
    row: dict[str, Any] = {"design_id": design_id}
    row.update({k: None for k in NUMERIC_KEYS})
    row["arrangement"] = design.get("arrangement", "tangent")
    row.update(design)
    try:
        geom = geometry_from_dict(dict(design), name=f"design-{design_id}")
        row.update({k: v for k, v in geom.to_toml_dict().items() if k in NUMERIC_KEYS})
        scores = score_geometry(geom, settings)
        status = "ok"
    except (GeometryError, InputError) as exc:
        scores = {}
        status = str(exc)
    for c in score_columns(settings):
        row[c.name] = scores.get(c.name)
    row["status"] = status
    return row


def evaluate_batch(first_id: int, designs: list[dict[str, Any]], settings: ScoreSettings) -> list[dict[str, Any]]:
    """Rows of designs ``first_id, first_id + 1, …`` (the Dask task; pure and deterministic)."""
    return [design_row(first_id + k, d, settings) for k, d in enumerate(designs)]


# ----------------------------------------------------------------------------- partitions
def arrow_schema(settings: ScoreSettings) -> Any:
    """The pyarrow schema of the designs table (same for every partition)."""
    import pyarrow as pa

    fields = [pa.field("design_id", pa.int64())]
    fields += [pa.field(k, pa.float64()) for k in NUMERIC_KEYS]
    fields += [pa.field("arrangement", pa.string())]
    fields += [pa.field(c.name, pa.float64()) for c in score_columns(settings)]
    fields += [pa.field("status", pa.string())]
    return pa.schema(fields)


def write_parquet_atomic(table: Any, path: Path) -> None:
    """Write a pyarrow table to ``path`` atomically (:func:`upu_mb.fileio.atomic_path`)."""
    import pyarrow.parquet as pq

    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)


def _write_part(out: Path, batch: int, rows: list[dict[str, Any]], settings: ScoreSettings) -> None:
    import pyarrow as pa

    table = pa.Table.from_pylist(rows, schema=arrow_schema(settings))
    write_parquet_atomic(table, out / PARTS / f"part-{batch:06d}.parquet")


def finished_batches(out: Path, n_batches: int) -> set[int]:
    """Batch ids whose partition file exists and is a readable Parquet file."""
    import pyarrow.parquet as pq

    done: set[int] = set()
    parts = out / PARTS
    if not parts.is_dir():
        return done
    for p in parts.iterdir():
        m = _PART_RE.match(p.name)
        if not m or int(m.group(1)) >= n_batches:
            continue
        try:
            pq.read_metadata(p)
        except Exception:  # an unreadable file is recomputed (cannot happen with atomic writes)
            continue
        done.add(int(m.group(1)))
    return done


def read_parts(out: Path) -> Any:
    """All partitions of ``out`` as one pyarrow table sorted by design id."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    files = sorted(p for p in (out / PARTS).iterdir() if _PART_RE.match(p.name))
    table = pa.concat_tables([pq.read_table(p) for p in files])
    return table.sort_by("design_id")


# ----------------------------------------------------------------------------- the sweep
@dataclass(frozen=True)
class SweepRun:
    """What one call of :func:`run_sweep` did.

    Attributes:
        out_dir: the sweep directory; n_designs, n_batches, batch_size: the plan.
        computed_batches: batches computed in this run (the others were found on disk).
        executor: "serial", "local-cluster (N workers)" or "scheduler tcp://…".
        elapsed: wall-clock seconds of the compute phase; fingerprint: of the space and scoring.
    """

    out_dir: Path
    n_designs: int
    n_batches: int
    batch_size: int
    computed_batches: int
    executor: str
    elapsed: float
    fingerprint: str


#: modules whose source code the scores depend on (part of the sweep fingerprint)
SCORE_SOURCES: tuple[str, ...] = (
    "upu_mb.synthesis.scores", "upu_mb.synthesis.sweep", "upu_mb.geometry", "upu_mb.kinematics.closed_form",
    "upu_mb.properties.workspace", "upu_mb.properties.conditioning", "upu_mb.properties.singularity",
    "upu_mb.clearance.model", "upu_mb.clearance.bounds", "upu_mb.clearance.design",
)


def _source_hash(modname: str) -> str:
    import importlib.util

    spec = importlib.util.find_spec(modname)
    if spec is None or spec.origin is None or not os.path.isfile(spec.origin):
        return "<missing>"
    return hashlib.sha256(Path(spec.origin).read_bytes()).hexdigest()


def fingerprint(designs: list[dict[str, Any]], settings: ScoreSettings) -> str:
    """Hash of everything the scores depend on: the designs, the scoring settings, the score columns and
    the source code of the scoring modules (:data:`SCORE_SOURCES`) — a changed analysis is not resumed."""
    payload = {"designs": designs, "settings": asdict(settings), "schema": SCHEMA_VERSION,
               "columns": [c.name for c in score_columns(settings)],
               "sources": {m: _source_hash(m) for m in SCORE_SOURCES}}
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()[:24]


def check_out_dir(out: Path, fp: str, fresh: bool) -> None:
    """Prepare ``out``: create it, or check it holds this sweep (resume), or clear it (``fresh``)."""
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {str(out)!r} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()):
        if not (out / MARKER).exists():
            raise InputError(f"refusing to write into {str(out)!r}: a non-empty directory that is not a upu_mb "
                             "sweep; choose a new or empty directory")
        man = out / MANIFEST
        try:
            old = json.loads(man.read_text(encoding="utf-8")).get("fingerprint") if man.exists() else None
        except (OSError, ValueError):
            old = None
        if old != fp:
            if not fresh:
                raise InputError(f"{str(out)!r} holds a different sweep (other space or scoring settings); "
                                 "choose another --out or pass --fresh to discard it")
            shutil.rmtree(out / PARTS, ignore_errors=True)
    try:
        (out / PARTS).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot create {str(out)!r}: {exc.strerror or exc}") from None
    (out / MARKER).touch()


def _validate_address(address: str) -> None:
    if not re.fullmatch(r"(tcp|tls|ws|wss)://[A-Za-z0-9.\-\[\]:]+:\d{1,5}", address):
        raise InputError(f"scheduler address must look like tcp://HOST:PORT, got {address!r}")


def connect(scheduler: str | None, workers: int, timeout: float) -> tuple[Any, Any, str]:
    """A ``dask.distributed`` client (and the LocalCluster it owns, or None) and a description."""
    import logging

    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        _validate_address(scheduler)
        logging.getLogger("distributed").setLevel(logging.CRITICAL)
        try:
            client = Client(scheduler, timeout=f"{timeout}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachable(scheduler, timeout, type(exc).__name__) from None
        return client, None, f"scheduler {scheduler}"
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.CRITICAL)  # a worker's transient heartbeat hiccup is
    # recovered by dask and must not print a traceback; task failures still reach us through the futures
    client = Client(cluster, set_as_default=False)
    return client, cluster, f"local-cluster ({workers} worker{'s' if workers != 1 else ''})"


def run_sweep(space: Space, settings: ScoreSettings, out_dir: str | Path, workers: int = 2,
              scheduler: str | None = None, batch_size: int = 50, progress: bool = True, fresh: bool = False,
              connect_timeout: float = 10.0, designs: list[dict[str, Any]] | None = None,
              on_batch: Callable[[int], None] | None = None) -> SweepRun:
    """Score every design of ``space`` into ``out_dir/parts`` (see the module docstring).

    Args:
        space: the design space; settings: the scoring settings.
        out_dir: the sweep directory (created; resumed if it holds the same sweep).
        workers: 0 = serial in this process; N >= 1 = LocalCluster of N processes (ignored with ``scheduler``).
        scheduler: address of an existing Dask scheduler.
        batch_size: designs per task (>= 1).
        progress: tqdm progress bar on stderr.
        fresh: discard a different sweep found in ``out_dir``.
        connect_timeout: seconds to reach ``scheduler``.
        designs: the designs (default: ``space.designs()``).
        on_batch: called with each batch id once its partition is written (tests).

    Raises:
        InputError: bad arguments or output directory; SchedulerUnreachable: no scheduler at the address.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 0:
        raise InputError(f"workers must be an integer >= 0 (0: serial), got {workers!r}")
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
        raise InputError(f"batch size must be an integer >= 1, got {batch_size!r}")
    if not (math.isfinite(connect_timeout) and connect_timeout > 0):
        raise InputError(f"connect timeout must be > 0 s, got {connect_timeout!r}")
    for d in designs or ():
        if d.get("arrangement", "tangent") not in ARRANGEMENTS:
            raise InputError(f"unknown arrangement {d.get('arrangement')!r}")
    out = Path(out_dir).expanduser().absolute()
    des = space.designs() if designs is None else designs
    fp = fingerprint(des, settings)
    check_out_dir(out, fp, fresh)
    n_batches = max(1, math.ceil(len(des) / batch_size))
    manifest = {"fingerprint": fp, "n_designs": len(des), "batch_size": batch_size, "n_batches": n_batches,
                "settings": asdict(settings), "space": space.raw, "schema": SCHEMA_VERSION}
    write_text(out / MANIFEST, json.dumps(manifest, indent=2, default=str))
    done = finished_batches(out, n_batches)
    todo = [b for b in range(n_batches) if b not in done]
    batches = {b: des[b * batch_size:(b + 1) * batch_size] for b in todo}

    from tqdm import tqdm

    bar = tqdm(total=len(des), initial=len(des) - sum(len(v) for v in batches.values()), unit="design",
               desc="synthesize", disable=not progress, file=sys.stderr, smoothing=0.1)
    t0 = time.perf_counter()

    def finish(b: int, rows: list[dict[str, Any]]) -> None:
        _write_part(out, b, rows, settings)
        bar.update(len(rows))
        if on_batch is not None:
            on_batch(b)

    try:
        if workers == 0 and scheduler is None:
            executor = "serial"
            for b, chunk in batches.items():
                finish(b, evaluate_batch(b * batch_size, chunk, settings))
        elif todo:
            client, cluster, executor = connect(scheduler, workers, connect_timeout)
            try:
                _run_dask(client, batches, batch_size, settings, fp, finish)
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
        else:
            executor = "none (all batches on disk)"
    finally:
        bar.close()
    return SweepRun(out, len(des), n_batches, batch_size, len(todo), executor, time.perf_counter() - t0, fp)


def _run_dask(client: Any, batches: dict[int, list[dict[str, Any]]], batch_size: int, settings: ScoreSettings,
              fp: str, finish: Callable[[int, list[dict[str, Any]]], None]) -> None:
    from dask.distributed import as_completed

    futures = {}
    for b, chunk in batches.items():
        fut = client.submit(evaluate_batch, b * batch_size, chunk, settings, key=f"upu-synth-{fp[:12]}-{b}",
                            pure=False, retries=2)
        futures[fut.key] = (b, fut)
    try:
        for fut in as_completed([f for _, f in futures.values()], loop=client.loop):
            b, _ = futures[fut.key]
            finish(b, fut.result())
    finally:  # on an interrupt: one cancel for every pending task (finished ones are on disk)
        pending = [f for _, f in futures.values() if not f.done()]
        if pending:
            client.cancel(pending)


__all__ = [
    "MANIFEST",
    "PARTS",
    "SchedulerUnreachable",
    "SweepRun",
    "arrow_schema",
    "connect",
    "design_row",
    "evaluate_batch",
    "fingerprint",
    "finished_batches",
    "read_parts",
    "run_sweep",
    "write_parquet_atomic",
]

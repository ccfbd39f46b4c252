"""Run a batch: skip what is done, run the rest on an executor, store each job as it finishes,
keep the index current.

    result = run_batch("assets/batches/elastica_grid.toml", workers=2)
    results = run_scenes([scene_a, scene_b_dict, "c.toml"])   # [JobResult], trajectories loaded
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Sequence

from ..errors import ResultError
from ..result import load_run, read_summary
from ..scene.load import Scene, portable, read_toml
from ..trajectory import Trajectory
from .executors import DaskCluster, LocalPool
from .index import (
    INDEX_JSON, finished, job_folder, pending_record, remove_temporary, store, write_index,
)
from .job import COMPLETED, FAILED, PENDING
from .spec import Batch, BatchError, batch_of_documents, load_batch

Events = Callable[[dict[str, Any]], None]
"""Receives the batch's progress: {"event": "start", ...}, one {"event": "job", ...} per finished
job (its id, status, message, wall time, and the running counts done / failed / to_run, elapsed
and eta seconds) and {"event": "end", ...} with the final counts."""

INDEX_INTERVAL = 0.5
"""Seconds between rewrites of the index while jobs finish (it is always written at the end)."""


@dataclass(frozen=True)
class BatchResult:
    """The output folder, the batch, one index row per job (in job order), and how many jobs ran
    this time and how many were skipped as done."""

    folder: Path
    batch: Batch
    rows: list[dict[str, Any]]
    ran: int
    skipped: int

    def count(self, status: str) -> int:
        return sum(row["status"] == status for row in self.rows)

    @property
    def ok(self) -> bool:
        return all(row["status"] == COMPLETED for row in self.rows)


@dataclass(frozen=True)
class JobResult:
    """One scene's result from run_scenes: status and error, wall time [s], summary.json, and
    the Trajectory (None when it failed before its first step); `folder` when written to disk."""

    id: str
    status: str
    message: str
    wall_seconds: float | None
    summary: dict | None
    trajectory: Trajectory | None
    folder: Path | None


def run_batch(batch: Batch | str | os.PathLike, out_dir: str | os.PathLike | None = None, *,
              workers: int | None = None, executor: LocalPool | DaskCluster | None = None,
              resume: bool = False, overwrite: bool = False, progress: Events | None = None) -> BatchResult:
    """Run every job of `batch` (a Batch or a batch file) into `out_dir` (default: the batch's
    output folder), on `executor` (default: a LocalPool of `workers` processes, all cores).

    A folder that holds a batch already is refused unless `resume` (run only the jobs that have
    not completed with the same scene) or `overwrite` (run every job again). A failing job is
    recorded in the index with its error and does not stop the others.
    """
    if executor is None:
        executor = LocalPool(workers)
    executor.start()  # the workers' fork server loads ropekit while this process loads the batch
    if not isinstance(batch, Batch):
        batch = load_batch(batch)
    root = Path(out_dir if out_dir is not None else batch.output)
    if root.exists() and not root.is_dir():
        raise BatchError(f"{root}: exists and is not a folder; give an output folder")
    if (root / INDEX_JSON).exists() and not (resume or overwrite):
        raise BatchError(f"{root}: holds a batch already ({INDEX_JSON}); resume it (--resume) "
                         "or run every job again (--overwrite)")
    created = not root.exists()
    root.mkdir(parents=True, exist_ok=True)
    remove_temporary(root)

    rows = {job.id: (finished(root, job) if resume else None) or pending_record(job) for job in batch.jobs}
    todo = [job for job in batch.jobs if rows[job.id]["status"] != COMPLETED]
    skipped = len(batch.jobs) - len(todo)
    jobs = {job.id: job for job in todo}
    start = time.perf_counter()
    emit = progress or (lambda event: None)
    emit({"event": "start", "batch": batch.name, "folder": str(root), "jobs": len(batch.jobs), "skipped": skipped,
          "to_run": len(todo), "executor": executor.describe()})
    done = failed = 0
    written = time.perf_counter()
    try:
        calls = [(job.id, job.document, f"{batch.source} {job.id}") for job in todo]
        for job_id, outcome in executor.run(calls):
            rows[job_id] = store(root, jobs[job_id], outcome, batch.record)
            done += 1
            failed += outcome.status == FAILED
            elapsed = time.perf_counter() - start
            emit({"event": "job", "id": job_id, "status": outcome.status, "message": outcome.message,
                  "wall_seconds": outcome.wall_seconds, "done": done, "failed": failed, "to_run": len(todo),
                  "elapsed": elapsed, "eta": elapsed / done * (len(todo) - done)})
            if time.perf_counter() - written >= INDEX_INTERVAL:
                write_index(root, batch, list(rows.values()))
                written = time.perf_counter()
    finally:
        if done or skipped or not todo:
            write_index(root, batch, list(rows.values()))  # an interrupted batch's index lists what finished
        elif created and not any(root.iterdir()):
            root.rmdir()  # nothing ran (a cluster that cannot be reached, an interrupt): leave nothing behind
    result = BatchResult(root, batch, list(rows.values()), done, skipped)
    emit({"event": "end", "completed": result.count(COMPLETED), "failed": result.count(FAILED),
          "pending": result.count(PENDING), "ran": done, "skipped": skipped, "elapsed": time.perf_counter() - start})
    return result


def run_scenes(scenes: Sequence[Scene | dict | str | os.PathLike], out_dir: str | os.PathLike | None = None, *,
               workers: int | None = None, executor: LocalPool | DaskCluster | None = None,
               progress: Events | None = None) -> list[JobResult]:
    """Run scenes (Scene objects, scene documents or scene files) in parallel and return their
    results in the same order. With `out_dir`, each run folder is kept in out_dir/jobs/<id> and
    an existing batch there is run again; without, they live in a temporary folder until their
    trajectories are loaded."""
    batch = batch_of_documents([_document(scene) for scene in scenes])
    if out_dir is not None:
        return _results(run_batch(batch, out_dir, workers=workers, executor=executor, overwrite=True,
                                  progress=progress), keep=True)
    with tempfile.TemporaryDirectory(prefix="ropekit-scenes-") as tmp:
        return _results(run_batch(batch, tmp, workers=workers, executor=executor, progress=progress), keep=False)


def _document(scene: Scene | dict | str | os.PathLike) -> dict:
    """A scene as a self-contained document (file names absolute, so any worker can load it)."""
    if isinstance(scene, Scene):
        if scene.document is None:
            raise ValueError(f"scene {scene.name!r} has no document to send to a worker; "
                             "build it with load_scene or scene_from_dict")
        return scene.document
    if isinstance(scene, dict):
        return portable(scene, os.getcwd())
    source = os.fspath(scene)
    return portable(read_toml(source), os.path.dirname(os.path.abspath(source)))


def _results(result: BatchResult, keep: bool) -> list[JobResult]:
    out = []
    for job, row in zip(result.batch.jobs, result.rows):
        folder = job_folder(result.folder, job)
        try:
            run = load_run(folder)
        except ResultError:
            run = None  # failed before its first step: no trajectory, perhaps a summary
        summary = run.summary if run is not None else read_summary(folder)
        out.append(JobResult(row["id"], row["status"], row["message"], row["wall_seconds"], summary,
                             run.trajectory if run is not None else None, folder if keep else None))
    return out


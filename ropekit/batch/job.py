"""One job of a batch, as a worker process runs it: load the scene, run it in a private temporary
folder, and send everything it wrote back to the process that owns the output tree.

Shipping the files back (rather than writing into the output tree from the worker) is what lets
the same job run in a local process pool and on a cluster whose machines do not share a file
system, and it keeps every write to the output tree in one process, which writes each job's
folder whole or not at all.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import RopekitError

COMPLETED, FAILED, PENDING = "completed", "failed", "pending"
FOLDER_PREFIX = "ropekit-job-"
"""A job's private temporary folder: FOLDER_PREFIX, the worker's process id, a dash, a random tail."""


@dataclass(frozen=True)
class Outcome:
    """What a job did: its status ("completed" or "failed"), the one-line error of a failure,
    its wall time [s] in the worker, its summary.json (None when it failed before solving) and the
    files it wrote, by path relative to its folder."""

    id: str
    status: str
    message: str
    wall_seconds: float
    summary: dict | None
    files: dict[str, bytes] = field(repr=False, default_factory=dict)


def run_job(job_id: str, document: dict, source: str, threads: int | None = 1) -> Outcome:
    """Run one scene document; never raises for a bad scene or a failed solve (the failure is the
    outcome), only for an interrupt. `source` names the job in error messages. `threads` caps the
    compiled kernels' threads for this job (None: numba's default, all cores): a Dask worker runs
    each job on one thread of its own, and kernels that also took every core would oversubscribe
    a machine that runs one worker per core."""
    # the solvers are imported here, not with this module, so that the executors (which import
    # this module) load in a moment and `ropekit batch` can start its pool's fork server first
    from ..run import SUMMARY_FILE, run_scene
    from ..scene.load import scene_from_dict

    start = time.perf_counter()
    if threads is not None:
        import numba

        numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    with tempfile.TemporaryDirectory(prefix=f"{FOLDER_PREFIX}{os.getpid()}-") as tmp:
        status, message = COMPLETED, ""
        try:
            scene = scene_from_dict(document, source=source)
            run_scene(scene, tmp, command=["ropekit", "batch", source])
        except RopekitError as exc:
            status, message = FAILED, _one_line(str(exc))
        except Exception as exc:  # a bug, or an OSError of the worker's disk: still only this job's failure
            status, message = FAILED, _one_line(f"{type(exc).__name__}: {exc}")
        files = _read_tree(Path(tmp))
    summary = json.loads(files[SUMMARY_FILE]) if SUMMARY_FILE in files else None
    return Outcome(job_id, status, message, time.perf_counter() - start, summary, files)


def remove_folders(pid: int) -> None:
    """Remove the temporary folders of the jobs that process `pid` is running (or was, when it was
    killed)."""
    for path in Path(tempfile.gettempdir()).glob(f"{FOLDER_PREFIX}{pid}-*"):
        shutil.rmtree(path, ignore_errors=True)


def _read_tree(folder: Path) -> dict[str, bytes]:
    files = {}
    for root, _, names in os.walk(folder):
        for name in sorted(names):
            path = Path(root) / name
            files[path.relative_to(folder).as_posix()] = path.read_bytes()
    return dict(sorted(files.items()))


def _one_line(text: str) -> str:
    return " ".join(text.split())

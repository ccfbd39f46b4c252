"""Run a loaded scene: solve it, then write DIR/result.npz and DIR/summary.json.

Both files are written atomically (a temporary file in DIR, then a rename), so a reader never
sees half a file. A solve that fails still writes its converged steps, with status "failed".
"""

from __future__ import annotations

import json
import math
import os
import time
import uuid
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .errors import ConvergenceError
from .scene.load import Scene
from .solvers.static import solve_static
from .trajectory import Trajectory

RESULT_FILE = "result.npz"
SUMMARY_FILE = "summary.json"

Progress = Callable[[float, dict], None]
"""Called after each converged step with the load factor (or time) and the step's statistics."""

_SOLVERS: dict[str, Callable[[Scene, Progress | None], Trajectory]] = {
    "static": lambda scene, progress: solve_static(scene.model, scene.analysis.settings, progress=progress),
}
"""The solver of each analysis kind (the schema's ANALYSIS variants)."""


def run_scene(scene: Scene, out_dir: str | os.PathLike | None = None,
              progress: Progress | None = None) -> Trajectory:
    """Solve `scene` and write its outputs to `out_dir` (default: the scene's output.dir).

    On ConvergenceError the converged steps are written with status "failed" and the error is
    re-raised; any other failure of the solver writes a "failed" summary and is re-raised too.
    """
    folder = Path(out_dir if out_dir is not None else scene.output.dir)
    solve = _SOLVERS[scene.analysis.kind]
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    try:
        trajectory = solve(scene, progress)
    except ConvergenceError as exc:
        _write(folder, scene, exc.result, "failed", str(exc), time.perf_counter() - start)
        raise
    except Exception as exc:
        _write(folder, scene, None, "failed", f"{type(exc).__name__}: {exc}", time.perf_counter() - start)
        raise
    _write(folder, scene, trajectory, "completed", "", time.perf_counter() - start)
    return trajectory


def _write(folder: Path, scene: Scene, trajectory: Trajectory | None, status: str, message: str,
           wall_seconds: float) -> None:
    result = folder / RESULT_FILE
    if trajectory is not None and len(trajectory) > 0:
        trajectory.save(result)
    else:
        trajectory = None
        if result.exists():
            result.unlink()  # a stale result from an earlier run would contradict the summary
    write_json_atomic(folder / SUMMARY_FILE, summary(scene, trajectory, status, message, wall_seconds))
    if trajectory is not None:
        # Trajectory.save writes through mkstemp, whose files are private (0600); give the
        # result the permissions an ordinary new file gets, as summary.json has
        os.chmod(result, os.stat(folder / SUMMARY_FILE).st_mode & 0o777)


def summary(scene: Scene, trajectory: Trajectory | None, status: str, message: str,
            wall_seconds: float) -> dict[str, Any]:
    """The contents of summary.json: status, per-step statistics and the probes' final fields."""
    steps, probes, final = [], [], None
    if trajectory is not None and len(trajectory) > 0:
        final = float(trajectory.time[-1])
        steps = [{"load_factor": s.get("load_factor"), "iterations": s.get("iterations"),
                  "residuals": list(s.get("residuals", []))} for s in trajectory.steps]
        for probe in scene.output.probes:
            f = trajectory.sample(probe.rod, [probe.s])
            probes.append({
                "rod": probe.rod, "at": probe.at, "s": probe.s,
                "position": f.positions[0], "frame": f.frames[0], "strains": f.strains[0],
                "forces": f.forces[0], "moments": f.moments[0],
            })
    return _plain({
        "scene": scene.name,
        "source": scene.source,
        "analysis": scene.analysis.kind,
        "status": status,
        "message": message,
        "wall_seconds": wall_seconds,
        "load_factor": final,
        "result": RESULT_FILE if trajectory is not None else None,
        "steps": steps,
        "probes": probes,
    })


def _plain(value: Any) -> Any:
    """JSON-ready: numpy arrays and scalars to lists and numbers, non-finite floats to null."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def write_json_atomic(path: str | os.PathLike, data: Any) -> None:
    """json.dump to a temporary file in the target folder, then rename it into place."""
    path = os.fspath(path)
    # open(..., "x") rather than mkstemp: the file gets the usual permissions (umask), not 0600
    tmp = os.path.join(os.path.dirname(os.path.abspath(path)), f".tmp-{os.getpid()}-{uuid.uuid4().hex}.json")
    try:
        with open(tmp, "x", encoding="utf-8") as fh:
            json.dump(data, fh, indent=2, allow_nan=False)
            fh.write("\n")
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise

"""Run a loaded scene: solve it, then write DIR/result.npz and DIR/summary.json.

Both files are written atomically (a temporary file in DIR, then a rename), so a reader never
sees half a file. A solve that fails still writes its converged steps, with status "failed".

DIR/scene.json keeps the scene as run, so `ropekit bake DIR` can rebuild the model later; with
`[output] usd = true` a completed run is then baked to a USD stage in DIR.

DIR/run.mcap, the run log (ropekit.runlog), is written last, for failed runs too; with
`[output] preview = true` a completed run's preview (DIR/preview/) is rendered before it and
its frames go into the log.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .atomic import write_bytes_atomic
from .errors import ConvergenceError
from .runlog import RUN_LOG, StepRecorder, log_scene
from .scene.load import Scene
from .solvers.arclength import critical_points, solve_arclength
from .solvers.dynamic import solve_dynamic
from .solvers.static import solve_static
from .trajectory import Trajectory

RESULT_FILE = "result.npz"
SUMMARY_FILE = "summary.json"
SCENE_FILE = "scene.json"
"""The scene as run (its parsed document), kept so that `ropekit bake` can rebuild the model."""

Progress = Callable[[float, dict], None]
"""Called after each converged load step with its load factor and statistics (statics), or after
each output frame with its time [s] and the last step's statistics plus "duration", "frame",
"frames", "steps" (the number of time steps so far) and "total_iterations" (Newton iterations
so far) (dynamics)."""


def _static(scene: Scene, progress: Progress | None, on_step: Callable | None = None) -> Trajectory:
    # on_step is for the time steppers: the static solver keeps every load step's statistics itself
    return solve_static(scene.model, scene.analysis.settings, progress=progress)


def _dynamic(scene: Scene, progress: Progress | None, on_step: Callable | None = None) -> Trajectory:
    """solve_dynamic with the frame numbers added to the progress report; `on_step(state,
    info)` after every accepted step."""
    settings = scene.analysis.settings
    frames = math.floor(settings.duration * settings.fps + 1e-9)
    iterations = 0

    def step(state, info: dict) -> None:
        nonlocal iterations
        iterations += info["iterations"]
        if on_step is not None:
            on_step(state, info)

    def report(t: float, duration: float, info: dict) -> None:
        if progress is not None:
            progress(t, {**info, "duration": duration, "frame": round(t * settings.fps), "frames": frames,
                         "total_iterations": iterations})

    return solve_dynamic(scene.model, settings, progress=report, on_step=step)


def _arclength(scene: Scene, progress: Progress | None, on_step: Callable | None = None) -> Trajectory:
    return solve_arclength(scene.model, scene.analysis.settings, progress=progress)


_SOLVERS: dict[str, Callable[..., Trajectory]] = {
    "static": _static,
    "dynamic": _dynamic,
    "arclength": _arclength,
}
"""The solver of each analysis kind (the schema's ANALYSIS variants)."""


def run_scene(scene: Scene, out_dir: str | os.PathLike | None = None,
              progress: Progress | None = None, command: Sequence[str] | None = None) -> Trajectory:
    """Solve `scene` and write its outputs to `out_dir` (default: the scene's output.dir).

    On ConvergenceError the converged steps are written with status "failed" and the error is
    re-raised; any other failure of the solver writes a "failed" summary and is re-raised too.
    `command`: the command line recorded in the run log (default: sys.argv). An interrupted run
    (Ctrl-C, SIGTERM in the command) removes the folders it made if nothing was written in them.
    """
    folder = Path(out_dir if out_dir is not None else scene.output.dir)
    made = _make_folders(folder)  # before the solve: a long run should not end in a folder it cannot make
    try:
        return _run(scene, folder, progress, command)
    except KeyboardInterrupt:
        for path in made:
            try:
                path.rmdir()
            except OSError:  # something was written there: what was written stays
                break
        raise


def _make_folders(folder: Path) -> list[Path]:
    """Make `folder` and its missing parents; those that were missing, deepest first."""
    missing = []
    path = folder.absolute()
    while not path.exists():
        missing.append(path)
        path = path.parent
    folder.mkdir(parents=True, exist_ok=True)
    return missing


def _run(scene: Scene, folder: Path, progress: Progress | None, command: Sequence[str] | None) -> Trajectory:
    solve = _SOLVERS[scene.analysis.kind]
    if scene.output.preview:
        from .preview.gl import require_gl

        require_gl()  # before the solve: a long run should not end in a renderer that cannot start
    recorder = StepRecorder()
    start = time.perf_counter()
    try:
        trajectory = solve(scene, progress, on_step=recorder if scene.output.mcap else None)
    except ConvergenceError as exc:
        _write(folder, scene, exc.result, "failed", str(exc), time.perf_counter() - start)
        _log(folder, scene, exc.result, recorder, "failed", str(exc), command)
        raise
    except Exception as exc:
        _write(folder, scene, None, "failed", f"{type(exc).__name__}: {exc}", time.perf_counter() - start)
        _log(folder, scene, None, recorder, "failed", f"{type(exc).__name__}: {exc}", command)
        raise
    _write(folder, scene, trajectory, "completed", "", time.perf_counter() - start)
    if scene.output.usd:
        from .bake.outputs import bake_scene

        bake_scene(folder, scene, trajectory)
    images = ()
    if scene.output.preview:
        from .preview.outputs import preview_scene

        images = preview_scene(folder, scene, trajectory, keep_images=scene.output.mcap).images
    _log(folder, scene, trajectory, recorder, "completed", "", command, images)
    return trajectory


def _log(folder: Path, scene: Scene, trajectory: Trajectory | None, recorder: StepRecorder, status: str,
         message: str, command: Sequence[str] | None, images=()) -> None:
    """DIR/run.mcap, when the scene asks for it (a failed run without steps removes a stale one)."""
    if not scene.output.mcap:
        return
    if trajectory is None or len(trajectory) == 0:
        (folder / RUN_LOG).unlink(missing_ok=True)
        return
    log_scene(folder, scene, trajectory, recorder.records, status, message, command, images)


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
    if scene.document is not None:
        write_json_atomic(folder / SCENE_FILE, scene.document)


def summary(scene: Scene, trajectory: Trajectory | None, status: str, message: str,
            wall_seconds: float) -> dict[str, Any]:
    """The contents of summary.json: status, per-step statistics and the probes' final fields.

    Statics list the load steps; dynamics give the time steps as columns (one array per
    statistic: thousands of steps stay readable), the energies per frame and the frame count.
    """
    done = trajectory is not None and len(trajectory) > 0
    probes = []
    if done:
        for probe in scene.output.probes:
            f = trajectory.sample(probe.rod, [probe.s])
            probes.append({
                "rod": probe.rod, "at": probe.at, "s": probe.s,
                "position": f.positions[0], "frame": f.frames[0], "strains": f.strains[0],
                "forces": f.forces[0], "moments": f.moments[0],
            })
    head = {
        "scene": scene.name,
        "source": scene.source,
        "analysis": scene.analysis.kind,
        "status": status,
        "message": message,
        "wall_seconds": wall_seconds,
        "chart": scene.analysis.settings.chart,
        "reanchors": trajectory.reanchors if done else 0,
    }
    if scene.analysis.kind == "dynamic":
        settings = scene.analysis.settings
        steps = trajectory.steps if done else []
        body = {
            "time": float(trajectory.time[-1]) if done else None,
            "duration": settings.duration,
            "fps": settings.fps,
            "frames": len(trajectory) if done else 0,
            "result": RESULT_FILE if done else None,
            "steps": {
                "count": len(steps),
                **{key: [s.get(key) for s in steps] for key in ("time", "dt", "iterations", "residual")},
            },
            "energy": {key.split("/", 1)[1]: value for key, value in (trajectory.series.items() if done else ())
                       if key.startswith("energy/")},
        }
        contact = {key.split("/", 1)[1]: value for key, value in (trajectory.series.items() if done else ())
                   if key.startswith("contact/")}
        if contact:  # per frame: active pairs, smallest gap [m], total contact force [N]
            body["contact"] = contact
    else:
        steps = []
        if done:
            steps = [{"load_factor": s.get("load_factor"), "iterations": s.get("iterations"),
                      "residuals": list(s.get("residuals", []))} for s in trajectory.steps]
        body = {
            "load_factor": float(trajectory.time[-1]) if done else None,
            "result": RESULT_FILE if done else None,
            "steps": steps,
        }
    if scene.analysis.kind == "arclength":
        body["path"] = _path(scene, trajectory) if done else None
    return _plain({**head, **body, "probes": probes})


def _path(scene: Scene, trajectory: Trajectory) -> dict[str, Any]:
    """An arc-length path as columns: load factor, arc length, stability per point, the critical
    points crossed, and each probe's position, forces and moments at every point."""
    probes = []
    for probe in scene.output.probes:
        fields = [trajectory.sample(probe.rod, [probe.s], frame=i) for i in range(len(trajectory))]
        probes.append({"rod": probe.rod, "at": probe.at, "s": probe.s,
                       **{key: [getattr(f, key)[0] for f in fields] for key in ("positions", "forces", "moments")}})
    return {
        "load_factor": trajectory.time,
        "arc_length": trajectory.series.get("path/arc_length"),
        "negative_eigenvalues": trajectory.series.get("stability/negative"),
        "eigenvalues": trajectory.series.get("stability/eigenvalues"),
        "critical_points": critical_points(trajectory),
        "probes": probes,
    }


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


def dumps(data: Any, indent: int = 2) -> str:
    """JSON with tables indented and arrays that hold no tables on one line (compact columns)."""

    def render(value: Any, depth: int) -> str:
        if isinstance(value, dict) and value:
            pad, inner = " " * (indent * depth), " " * (indent * (depth + 1))
            items = [f"{inner}{json.dumps(str(k))}: {render(v, depth + 1)}" for k, v in value.items()]
            return "{\n" + ",\n".join(items) + f"\n{pad}}}"
        if isinstance(value, list) and any(isinstance(v, dict) for v in value):
            pad, inner = " " * (indent * depth), " " * (indent * (depth + 1))
            return "[\n" + ",\n".join(f"{inner}{render(v, depth + 1)}" for v in value) + f"\n{pad}]"
        return json.dumps(value, allow_nan=False)

    return render(data, 0)


def write_json_atomic(path: str | os.PathLike, data: Any) -> None:
    """The JSON of `data` (see dumps), written atomically (ropekit.atomic)."""
    write_bytes_atomic(path, (dumps(data) + "\n").encode("utf-8"))

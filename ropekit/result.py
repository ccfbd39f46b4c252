"""Reading a run folder back: the scene it ran (scene.json) and its results (result.npz).

`ropekit run` keeps the scene next to result.npz, so a later `ropekit bake` rebuilds the same
model and the same Trajectory without solving again. The Trajectory gets every array of
result.npz that is named after one of its fields (time, q, load_factor, qdot, ...), whatever
fields it has; arrays named "group/name" are its per-sample series, except the per-rod fields
(rod/positions, ...) that `Trajectory.arrays` derives from the states.
"""

from __future__ import annotations

import dataclasses
import json
import os
import zipfile
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .errors import ResultError, SceneError
from .run import RESULT_FILE, SCENE_FILE, SUMMARY_FILE
from .scene.load import Scene, scene_from_dict
from .trajectory import Trajectory

ROD_ARRAYS = ("s", "positions", "frames", "strains", "forces", "moments")
"""The per-rod arrays of result.npz, derived from the states (not read back)."""


class Run(NamedTuple):
    folder: Path
    scene: Scene
    trajectory: Trajectory
    summary: dict | None  # summary.json, when there is one
    extra: dict[str, np.ndarray]  # arrays of result.npz that the Trajectory has no field for


def load_run(folder: str | os.PathLike) -> Run:
    """The scene and the Trajectory of a run folder written by `ropekit run`."""
    folder = Path(folder)
    if not folder.is_dir():
        raise ResultError(f"{folder}: no such folder (give the output folder of `ropekit run`)")
    scene_path, result_path = folder / SCENE_FILE, folder / RESULT_FILE
    for path in (result_path, scene_path):
        if not path.is_file():
            raise ResultError(f"{folder}: no {path.name} (a folder written by `ropekit run` has both "
                              f"{RESULT_FILE} and {SCENE_FILE})")
    try:
        document = json.loads(scene_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultError(f"{scene_path}: cannot read the scene: {exc}") from None
    try:
        scene = scene_from_dict(document, source=str(scene_path))
    except SceneError as exc:
        raise ResultError(f"the saved scene no longer loads: {exc}") from None
    arrays = read_arrays(result_path)
    trajectory, extra = trajectory_from_arrays(scene.model, arrays, dynamic=scene.analysis.kind == "dynamic",
                                               source=str(result_path))
    summary = read_summary(folder)
    if summary is not None:
        trajectory.status = summary.get("status", trajectory.status)
        trajectory.message = summary.get("message", trajectory.message)
    return Run(folder, scene, trajectory, summary, extra)


def read_summary(folder: str | os.PathLike) -> dict | None:
    """A run folder's summary.json, or None when there is none or it cannot be read (it is only
    informative: the result itself is complete without it)."""
    try:
        return json.loads((Path(folder) / SUMMARY_FILE).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None


def read_arrays(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Every array of an .npz file, loaded into memory."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise ResultError(f"{path}: not a readable .npz file ({exc})") from None


def trajectory_from_arrays(model, arrays: dict[str, np.ndarray], dynamic: bool,
                           source: str = RESULT_FILE) -> tuple[Trajectory, dict[str, np.ndarray]]:
    """A Trajectory of `model` from result.npz arrays, and the arrays it has no field for."""
    for key in ("time", "q"):
        if key not in arrays:
            raise ResultError(f"{source}: not a ropekit result (no {key!r} array)")
    q = arrays["q"]
    if q.ndim != 2 or q.shape[1] != model.mesh.dof_count or len(arrays["time"]) != len(q):
        raise ResultError(f"{source}: q has shape {q.shape}, but the scene's model has "
                          f"{model.mesh.dof_count} unknowns per sample and {len(arrays['time'])} times")
    names = {f.name for f in dataclasses.fields(Trajectory)} - {"model", "series"}
    derived = {f"{rod.name}/{key}" for rod in model.rods for key in ROD_ARRAYS}
    fields, series, extra = {}, {}, {}
    for key, value in arrays.items():
        if key in derived:
            continue
        if key in names:
            fields[key] = value
        elif "/" in key:
            series[key] = value
        else:
            extra[key] = value
    if "load_factor" not in fields and dynamic:
        fields["load_factor"] = np.ones(len(q))  # results written before load_factor was saved
    return Trajectory(model, series=series, **fields), extra

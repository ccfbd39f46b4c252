"""The bake's entry points: a USD stage of a trajectory, and the tubes of one frame as a mesh file."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import BakeError
from ..model.colliders import display_meshes, display_motions
from .options import BakeOptions
from .groom import bake_grooms
from .rods import bake_rods
from .space import Space
from .timing import timing
from .tube import MESH_FORMATS, export_meshes, sweep, to_trimesh


def bake_usd(trajectory, path: str | os.PathLike, options: BakeOptions = BakeOptions(), fps: float | None = None,
             colliders: dict | None = None, collider_motions: dict | None = None) -> None:
    """Write `trajectory` as a USD stage at `path` (.usda, .usdc or .usdz). Time codes: seconds
    times `options.fps`, or else `fps` (a dynamic run's frame rate), or else the sample spacing;
    static results get one time code per load step. `colliders` (name -> trimesh.Trimesh) are
    written as meshes, time-sampled where `collider_motions` (name -> vertices as a function of
    time [s]) moves them."""
    from ..usd import write_stage

    rods = bake_rods(trajectory, options)
    grooms, rods = bake_grooms(trajectory.model, rods, trajectory.time, options.curves)
    write_stage(path, rods, timing(trajectory, options.fps or fps), options, colliders, grooms, collider_motions)


def bake_scene(folder: str | os.PathLike, scene, trajectory, options: BakeOptions | None = None,
               path: str | os.PathLike | None = None) -> Path:
    """The stage of a scene's run: `options` (default the scene's [output.bake]) written to `path`
    (default FOLDER/<name>.<format>). Returns the path written."""
    options = scene.output.bake if options is None else options
    path = Path(folder) / f"{scene.output.usd_name}.{options.format}" if path is None else Path(path)
    dynamic = scene.analysis.kind == "dynamic"
    fps = scene.analysis.settings.fps if dynamic else None
    bake_usd(trajectory, path, options, fps, display_meshes(scene.model),
             display_motions(scene.model) if dynamic else None)
    return path


def frame_meshes(trajectory, frame: int = -1, options: BakeOptions = BakeOptions(), space: Space | None = None) -> dict:
    """The tube of every rod in time sample `frame` as a trimesh.Trimesh (rod name -> mesh), in
    `space` (default the options' up axis and unit)."""
    count = len(trajectory)
    if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)) or not -count <= frame < count:
        raise BakeError(f"frame {frame!r} is out of range: the result has {count} time samples (0 .. {count - 1})")
    space = options.space if space is None else space
    meshes = {}
    for rod in bake_rods(trajectory, options.with_changes(skin=False), frames=[int(frame) % count]):
        points, normals = sweep(rod.tube, rod.samples.positions[0], rod.samples.frames[0])
        meshes[rod.name] = to_trimesh(rod.tube, space.points(points), space.vectors(normals), rod.name,
                                      options.color, options.roughness)
    return meshes


def export_frame(trajectory, path: str | os.PathLike, frame: int = -1, options: BakeOptions = BakeOptions()) -> None:
    """The tubes of time sample `frame` to one GLB, OBJ (with its .mtl) or PLY file. glTF fixes
    its axes and unit, so a GLB is always Y up in metres; OBJ and PLY follow the options."""
    ext = os.path.splitext(os.fspath(path))[1].lower().lstrip(".")
    if ext not in MESH_FORMATS:
        raise BakeError(f"{path}: mesh files must end in .glb, .obj or .ply")
    space = Space("Y", 1.0) if ext == "glb" else options.space
    export_meshes(path, frame_meshes(trajectory, frame, options, space))


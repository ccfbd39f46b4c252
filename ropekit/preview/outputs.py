"""The preview's entry points: frames of a trajectory as images, and a preview folder of PNG
frames and a movie.

A preview folder is written whole or not at all: the frames and the movie go into a temporary
folder beside it, which then takes the folder's place. An existing folder is replaced only if
it holds nothing but preview files, so a mistyped output path never deletes other work.
"""

from __future__ import annotations

import os
import re
import shutil
import uuid
from pathlib import Path
from typing import Iterator, NamedTuple

import numpy as np

from ..bake.texture import png_bytes, stripe_image
from ..errors import PreviewError
from ..model.colliders import display_meshes, display_motions
from . import framing
from .geometry import FIELD_TITLES, SIGNED_FIELDS, field_range, groom_geometry, ground_grid, rod_geometry
from .options import PreviewOptions
from .timeline import Timeline, timeline

COLOR_BAR_MARGIN = 0.24
"""The framing's margin when a colour bar takes the bottom of the image."""

PNG_LEVEL = 6
"""zlib level of the PNG frames: a 640x480 frame deflates in ~5 ms at 6, ~19 ms at 9 (2 % smaller)."""

PREVIEW_DIR = "preview"
MOVIE_NAME = "preview"
_PREVIEW_FILE = re.compile(r"^(frame_\d+\.png|preview\.(mp4|gif))$")


class Frame(NamedTuple):
    index: int  # frame number in the preview
    sample: int  # the trajectory's time sample it shows
    time: float  # when it plays [s] (a dynamic run's simulation time)
    image: np.ndarray  # (height, width, 3) uint8, row 0 at the top
    camera: framing.Camera


class Preview(NamedTuple):
    folder: Path
    frames: list[Path]  # the PNG files (empty unless options.frames)
    movie: Path | None
    timeline: Timeline
    images: list[tuple[float, bytes]]  # (time [s], PNG bytes) of every frame, when kept


def cameras(options: PreviewOptions, box: framing.Bounds, count: int, mode: str) -> list[framing.Camera]:
    """The camera of each of `count` frames: placed as asked, or framed on `box` (and turning
    round the view-up axis for a turntable)."""
    aspect = options.width / options.height
    margin = framing.MARGIN if options.color_by == "none" else COLOR_BAR_MARGIN
    target = box.center if options.look_at is None else np.asarray(options.look_at)
    if options.camera_position is not None:
        start = framing.placed(options.camera_position, target, options.view_up)
        if mode != "turntable":
            return [start] * count
        away = start.position - target
        return framing.turntable(box, away, options.view_up, aspect, count, target,
                                 distance=float(np.linalg.norm(away)))
    if mode == "turntable":
        return framing.turntable(box, options.camera_direction, options.view_up, aspect, count, options.look_at,
                                 margin=margin)
    return [framing.frame_box(box, options.camera_direction, options.view_up, aspect, options.look_at,
                              margin=margin)] * count


def render_frames(trajectory, options: PreviewOptions = PreviewOptions(), run_fps: float | None = None,
                  colliders: dict | None = None, collider_motions: dict | None = None) -> Iterator[Frame]:
    """Render the preview of `trajectory` frame by frame (one plotter for all of them).
    `run_fps`: a dynamic run's frame rate (the default movie rate). `colliders`: name -> a
    triangle mesh (anything with `vertices` (V, 3) [m] and `faces` (F, 3), e.g. a
    trimesh.Trimesh), drawn grey, and moved where `collider_motions` (name -> vertices as a
    function of time [s]) moves it; the framing contains the rods only."""
    from .render import SKIN_COLOR, Renderer

    plan = timeline(trajectory, options, run_fps)
    rods = rod_geometry(trajectory, plan.samples, options.samples, options.sides)
    grooms = groom_geometry(trajectory, plan.samples)
    radius = max([float(np.max(r.samples.radius)) for r in rods], default=0.0)
    points = [r.samples.positions.reshape(-1, 3) for r in rods] + [g.strands.reshape(-1, 3) for g in grooms]
    points += [g.surface.reshape(-1, 3) for g in grooms]
    box = framing.bounds(np.concatenate(points), radius)
    views = cameras(options, box, len(plan.samples), plan.mode)
    field = None
    if options.color_by != "none":
        span = options.color_range or field_range(rods, options.color_by)
        field = (FIELD_TITLES[options.color_by], span, options.color_by in SIGNED_FIELDS)
    # the bake's stripe (an eighth of the way round, bake/texture.py), so a preview shows the twist as a bake does
    stripe = stripe_image(64, 4, dark=0.25) if options.stripes else None
    with Renderer(options.width, options.height, options.background, options.anti_aliasing) as renderer:
        if options.grid:
            size = float(np.max(box.upper - box.lower))
            renderer.add_lines(*ground_grid(box.lower, box.upper, options.view_up, gap=0.05 * size))
        motions = collider_motions or {}
        moving = []
        for name, mesh in (colliders or {}).items():
            drawn = renderer.add_mesh(np.asarray(mesh.vertices), np.asarray(mesh.faces))
            if name in motions:
                moving.append((drawn, motions[name]))
        tubes = [renderer.add_tube(r.tube, options.color, stripe, field) for r in rods]
        # strands are thinner than a pixel: drawn as lines, with the root surface they grow on
        hair = [(renderer.add_strands(g.strands.shape[1], g.strands.shape[2]),
                 renderer.add_mesh(g.surface[0], g.faces, color=SKIN_COLOR)) for g in grooms]
        shown = None
        for index, (sample, time, camera) in enumerate(zip(plan.samples, plan.times, views)):
            if sample != shown:  # a still, a turntable or a slowed-down run repeats samples
                for rod, tube in zip(rods, tubes):
                    points, normals = rod.tube_at(sample)
                    values = rod.field_at(options.color_by, sample) if field is not None else None
                    renderer.update_tube(tube, points, normals, values)
                for groom, (lines, surface) in zip(grooms, hair):
                    k = groom.index[int(sample)]
                    renderer.update_points(lines, groom.strands[k].reshape(-1, 3))
                    renderer.update_points(surface, groom.surface[k])
                for surface, placed in moving:
                    renderer.update_points(surface, placed(float(trajectory.time[int(sample)])))
                shown = sample
            renderer.set_camera(camera)
            yield Frame(index, int(sample), float(time), renderer.image(), camera)


def write_preview(trajectory, folder: str | os.PathLike, options: PreviewOptions = PreviewOptions(),
                  run_fps: float | None = None, colliders: dict | None = None, keep_images: bool = False,
                  collider_motions: dict | None = None) -> Preview:
    """Render the preview of `trajectory` into `folder`: frame_NNNN.png (with options.frames)
    and preview.mp4 or preview.gif (options.movie; a still gets no movie). With `keep_images`
    the PNG bytes of every frame come back too (for the run log). `colliders` and
    `collider_motions` as for render_frames."""
    from .movie import MovieWriter

    folder = Path(folder)
    check_folder(folder)
    plan = timeline(trajectory, options, run_fps)  # bad frames and options fail before anything is written
    folder.parent.mkdir(parents=True, exist_ok=True)
    tmp = folder.parent / f".tmp-{folder.name}-{uuid.uuid4().hex}"
    tmp.mkdir()
    digits = max(4, len(str(len(plan.samples) - 1)))
    movie_name = None if options.movie == "none" or plan.mode == "still" else f"{MOVIE_NAME}.{options.movie}"
    movie = None
    names, images = [], []
    try:
        if movie_name is not None:
            movie = MovieWriter(tmp / movie_name, plan.fps)
        for frame in render_frames(trajectory, options, run_fps, colliders, collider_motions):
            data = png_bytes(frame.image, PNG_LEVEL) if options.frames or keep_images else b""
            if options.frames:
                name = f"frame_{frame.index:0{digits}d}.png"
                (tmp / name).write_bytes(data)
                names.append(name)
            if keep_images:
                images.append((frame.time, data))
            if movie is not None:
                movie.append(frame.image)
        if movie is not None:
            movie.close()
        _replace_folder(tmp, folder)
    except BaseException:
        if movie is not None:
            movie.abort()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return Preview(folder, [folder / n for n in names], folder / movie_name if movie_name else None, plan, images)


def preview_scene(folder: str | os.PathLike, scene, trajectory, options: PreviewOptions | None = None,
                  path: str | os.PathLike | None = None, keep_images: bool = False) -> Preview:
    """The preview of a scene's run: `options` (default the scene's [output.render]) written to
    `path` (default FOLDER/preview), at the run's fps unless the options give one (a static
    run's load steps at its [output.bake] fps, as in its bake and its run log)."""
    options = scene.output.render if options is None else options
    path = Path(folder) / PREVIEW_DIR if path is None else Path(path)
    colliders = display_meshes(scene.model, planes=False)  # the ground grid stands in for planes
    if scene.analysis.kind == "dynamic":
        return write_preview(trajectory, path, options, scene.analysis.settings.fps, colliders, keep_images,
                             display_motions(scene.model, planes=False))
    options = options.with_changes(fps=options.fps or scene.output.bake.fps)
    return write_preview(trajectory, path, options, colliders=colliders, keep_images=keep_images)


def check_folder(folder: Path) -> None:
    """Refuse an output folder that exists and holds anything but preview files."""
    if folder.exists() and not folder.is_dir():
        raise PreviewError(f"{folder}: exists and is not a folder")
    if folder.is_dir():
        others = sorted(p.name for p in folder.iterdir() if not _PREVIEW_FILE.match(p.name))
        if others:
            raise PreviewError(f"{folder}: holds files that are not preview frames ({others[0]!r}); "
                               "give an empty or new folder")


def _replace_folder(tmp: Path, folder: Path) -> None:
    """Move the finished folder `tmp` to `folder`, replacing an earlier preview there."""
    if not folder.exists():
        os.replace(tmp, folder)
        return
    old = folder.parent / f".old-{folder.name}-{uuid.uuid4().hex}"
    os.replace(folder, old)
    os.replace(tmp, folder)
    shutil.rmtree(old, ignore_errors=True)

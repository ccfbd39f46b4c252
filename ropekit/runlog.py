"""The run log: a run as an MCAP file that Foxglove opens (see docs/preview.md).

Channels, all at the simulation time (a static run's load step k at k / fps, as in a bake):

    /rods     foxglove.SceneUpdate      per sample: each rod's centerline as a line strip, and
                                        its tube as a triangle list when tubes are logged
                                        (not for the strands of grooms: lines only)
    /colliders foxglove.SceneUpdate     the colliders as triangle lists: static ones once (at the
                                        first sample, for the whole run), moving ones per sample
    /frames   foxglove.FrameTransforms  per sample: "world" -> "<rod>/start", "<rod>/end" and
                                        "<rod>/probe<i>" (the [output] probes), the section frame
    /solver   JSON, ropekit.SolverStep  per step: time, dt, Newton iterations and residual norms,
                                        re-anchorings, cut-back steps; energies on output frames
    /preview  foxglove.CompressedImage  the preview's PNG frames, when one was rendered

plus one metadata record, "ropekit": the version, the command line, the scene file's text and
the run's status. Writing is done by foxglove-sdk (its only import in ropekit), after the
solve, from the Trajectory and the per-step statistics that `StepRecorder` collected from the
dynamic solver's on_step hook; reading back uses the `mcap` package. Every message carries the
simulation time as both log and publish time, so the file holds no wall-clock time: the same
run gives the same bytes.
"""

from __future__ import annotations

import json
import os
import shlex
import struct
import sys
import uuid
from pathlib import Path
from typing import Iterable, NamedTuple, Sequence

import numpy as np

from .bake.options import BakeOptions
from .bake.sampling import kinematic_view, sample_arc_lengths
from .bake.skin import quaternions
from .bake.timing import timing
from .bake.tube import TubeTopology, section_profile, sweep, tube_topology
from .errors import DependencyError, RunLogError

RUN_LOG = "run.mcap"
WORLD = "world"
SOLVER_SCHEMA_NAME = "ropekit.SolverStep"
METADATA_NAME = "ropekit"

SOLVER_SCHEMA = {
    "title": SOLVER_SCHEMA_NAME,
    "description": "Statistics of one solver step of a ropekit run (step 0: the initial state).",
    "type": "object",
    "properties": {
        "step": {"type": "integer", "description": "accepted step (dynamics) or load step (statics); 0 = start"},
        "time": {"type": "number", "description": "simulation time at the end of the step [s]"},
        "dt": {"type": "number", "description": "time step [s] (dynamics)"},
        "load_factor": {"type": "number", "description": "load factor reached (statics)"},
        "iterations": {"type": "integer", "description": "Newton iterations of the step"},
        "residual": {"type": "number", "description": "final residual norm [N]"},
        "residuals": {"type": "array", "items": {"type": "number"},
                      "description": "reduced residual norm before the first Newton iteration and after each [N]"},
        "reanchored": {"type": "integer", "description": "elements whose frame chart was re-anchored after the step"},
        "failed_steps": {"type": "integer", "description": "steps cut back and retried so far (dynamics)"},
        "driver_work": {"type": "number", "description": "work of the moving supports over the step [J]"},
        "energy": {"type": "object", "description": "energies [J] of the state, on steps that end on an output frame",
                   "properties": {k: {"type": "number"} for k in ("kinetic", "strain", "gravity", "driver_work")}},
        "contact": {"type": "object", "description": "contact in the state, on steps that end on an output frame "
                                                     "of a run with contact",
                    "properties": {"pairs": {"type": "number", "description": "active contact pairs"},
                                   "min_gap": {"type": ["number", "null"],
                                               "description": "smallest gap [m] (null: no pair near contact)"},
                                   "force": {"type": "number", "description": "total contact force [N]"}}},
    },
}
"""The JSON schema of /solver."""

LINE_COLOR = (0.15, 0.15, 0.15, 1.0)
TUBE_COLOR = (0.80, 0.55, 0.30, 1.0)
COLLIDER_COLOR = (0.55, 0.58, 0.62, 1.0)  # the preview's collider grey


class StepRecorder:
    """The dynamic solver's on_step hook: keeps what the Trajectory does not of each accepted
    step (the residual norm before and after every Newton iteration, re-anchorings, cut-backs so
    far, the supports' work), in step order, so record k belongs to trajectory.steps[k]."""

    def __init__(self) -> None:
        self.records: list[dict] = []

    def __call__(self, state, info: dict) -> None:
        self.records.append({
            "residuals": [float(r) for r in info.get("residuals", ())],
            "reanchored": int(info.get("reanchored", 0)),
            "failed_steps": int(info.get("failed_steps", 0)),
            "driver_work": float(info.get("driver_work", 0.0)),
        })


class Probe(NamedTuple):
    rod: str
    s: float  # arc length [m]


def solver_messages(trajectory, seconds: np.ndarray, records: Sequence[dict] = ()) -> list[tuple[float, dict]]:
    """The /solver messages (time [s], message) of a trajectory, with the step records of a
    StepRecorder merged in where there are any."""
    steps = trajectory.steps
    if trajectory.qdot is None:  # statics: one entry per sample, entry 0 the unloaded start
        out = []
        for k, step in enumerate(steps[: len(seconds)]):
            residuals = [float(r) for r in step.get("residuals", ())]
            message = {"step": k, "time": float(seconds[k]), "load_factor": float(step.get("load_factor", 0.0)),
                       "iterations": int(step.get("iterations", 0)), "residuals": residuals,
                       "reanchored": int(step.get("reanchored", 0))}
            if residuals:
                message["residual"] = residuals[-1]
            out.append((float(seconds[k]), message))
        return out
    energies = {key.split("/", 1)[1]: np.asarray(value) for key, value in trajectory.series.items()
                if key.startswith("energy/")}
    contact = {key.split("/", 1)[1]: np.asarray(value) for key, value in trajectory.series.items()
               if key.startswith("contact/")}
    frame_times = np.asarray(trajectory.time, dtype=float)

    def energy(sample: int) -> dict:
        return {key: float(value[sample]) for key, value in energies.items() if sample < len(value)}

    def frame_state(sample: int) -> dict:
        """The frame's energies, and its contact where the run has contact (inf gaps as null)."""
        out = {"energy": energy(sample)}
        if contact:
            out["contact"] = {key: (float(value[sample]) if np.isfinite(value[sample]) else None)
                              for key, value in contact.items() if sample < len(value)}
        return out

    out = [(float(frame_times[0]), {"step": 0, "time": float(frame_times[0]), "iterations": 0, **frame_state(0)})]
    times = np.array([float(s["time"]) for s in steps])
    # the step that ends on each output frame (its time is the frame's up to round-off)
    at = np.searchsorted(times, frame_times - 1e-9 * np.maximum(1.0, np.abs(frame_times)))
    lands = {int(i): k for k, i in enumerate(at) if k > 0 and i < len(times)
             and abs(times[i] - frame_times[k]) <= 1e-9 * max(1.0, abs(frame_times[k]))}
    for i, step in enumerate(steps):
        message = {"step": i + 1, "time": float(step["time"]), "dt": float(step["dt"]),
                   "iterations": int(step["iterations"]), "residual": float(step["residual"])}
        if i < len(records):
            message.update(records[i])
        if i in lands:
            message.update(frame_state(lands[i]))
        out.append((float(step["time"]), message))
    return out


class LoggedRod(NamedTuple):
    """One rod as the log shows it, in every time sample."""

    name: str
    closed: bool
    positions: np.ndarray  # (T, n, 3) centerline samples [m]
    frames: np.ndarray  # (T, n, 3, 3) rows i1, i2, i3 at the samples
    anchors: list[str]  # names of the frames on /frames: the ends, then the rod's probes
    anchor_positions: np.ndarray  # (T, a, 3) [m]
    anchor_rotations: np.ndarray  # (T, a, 4) unit quaternions (x, y, z, w) of the frames (columns i1, i2, i3)
    tube: TubeTopology | None  # when tubes are logged
    tube_indices: list[int]  # its triangles' vertex indices, flat (the same in every sample)


def logged_rods(trajectory, per_element: int, probes: Sequence[Probe] = (),
                tubes: BakeOptions | None = None) -> list[LoggedRod]:
    """Every rod sampled as a bake samples it (`per_element` points per element, or the tube
    options' samples), with its probes, all rods in one Trajectory.sample_rods per time sample."""
    view = kinematic_view(trajectory)  # positions and frames only: no inertia in the forces
    per_element = tubes.samples if tubes is not None else per_element
    rods = trajectory.model.rods
    arcs = [sample_arc_lengths(rod.length, rod.elements, per_element, rod.closed) for rod in rods]
    theirs = [[i for i, p in enumerate(probes) if p.rod == rod.name] for rod in rods]
    ats = [np.concatenate([s, [probes[i].s for i in mine]]) for s, mine in zip(arcs, theirs)]
    moved = [np.empty((len(trajectory), len(at), 3)) for at in ats]
    turned = [np.empty((len(trajectory), len(at), 3, 3)) for at in ats]
    for k in range(len(trajectory)):  # filled sample by sample: a groom's fields of every sample would not fit
        for r, fields in enumerate(view.sample_rods([rod.name for rod in rods], ats, frame=k)):
            moved[r][k], turned[r][k] = fields.positions, fields.frames
    out = []
    for rod, s, mine, at, positions, frames in zip(rods, arcs, theirs, ats, moved, turned):
        tube = None
        if tubes is not None and rod.name not in trajectory.model.strands:  # strands: lines only
            tube = tube_topology(s, rod.length, rod.closed, section_profile(rod.section, tubes.sides))
        n = len(s)
        ends = [0] if rod.closed else [0, n - 1]
        anchors = [f"{rod.name}/start", f"{rod.name}/end"][:len(ends)] + [f"{rod.name}/probe{i}" for i in mine]
        pick = ends + list(range(n, len(at)))
        indices = [] if tube is None else tube.triangles.ravel().tolist()
        out.append(LoggedRod(rod.name, rod.closed, positions[:, :n], frames[:, :n], anchors, positions[:, pick],
                             quaternions(frames[:, pick]), tube, indices))
    return out


def write_run_log(path: str | os.PathLike, trajectory, *, records: Sequence[dict] = (),
                  tubes: BakeOptions | None = None, samples: int = 4, probes: Sequence[Probe] = (),
                  images: Iterable[tuple[float, bytes]] = (), metadata: dict[str, str] | None = None,
                  fps: float | None = None, colliders: dict | None = None,
                  collider_motions: dict | None = None) -> Path:
    """Write the run log of `trajectory` to `path` (written under a temporary name, then renamed).

    `records`: a StepRecorder's records; `tubes`: bake options whose tube (samples, sides) goes
    into /rods as triangle lists (None: centerlines only, `samples` points per element);
    `probes`: points given a frame on /frames; `images`: (time [s], PNG bytes) for /preview;
    `fps`: a dynamic run's frame rate, or the load steps per second of a static one;
    `colliders` (name -> triangle mesh) go to /colliders, moved by `collider_motions` (name ->
    vertices as a function of time [s], model.colliders.display_motions).
    """
    foxglove, messages, channels, mcap = _foxglove()
    path = Path(path)
    if len(trajectory):
        clock = timing(trajectory, fps)
        seconds = clock.codes / clock.per_second
        rods = logged_rods(trajectory, samples, probes, tubes)
        steps = solver_messages(trajectory, seconds, records)
    else:
        seconds, rods, steps = np.zeros(0), [], []

    tmp = path.parent / f".tmp-{uuid.uuid4().hex}.mcap"
    context = foxglove.Context()
    # one compression thread: the run is on the other cores' time, and the bytes stay the same
    writer = foxglove.open_mcap(tmp, context=context, writer_options=mcap.MCAPWriteOptions(compression_threads=0))
    try:
        rods_channel = channels.SceneUpdateChannel("/rods", context=context)
        colliders_channel = channels.SceneUpdateChannel("/colliders", context=context) if colliders else None
        motions = collider_motions or {}
        frames_channel = channels.FrameTransformsChannel("/frames", context=context)
        solver_channel = foxglove.Channel("/solver", schema=SOLVER_SCHEMA, context=context)
        preview_channel = channels.CompressedImageChannel("/preview", context=context)
        pending = iter(steps)
        step = next(pending, None)
        for k, t in enumerate(seconds):
            ns = _nanoseconds(t)
            while step is not None and _nanoseconds(step[0]) <= ns:  # interleaved in time order
                solver_channel.log(step[1], log_time=_nanoseconds(step[0]))
                step = next(pending, None)
            stamp = _timestamp(messages, ns)
            rods_channel.log(messages.SceneUpdate(entities=[_entity(messages, rod, k, stamp) for rod in rods]),
                             log_time=ns)
            frames_channel.log(messages.FrameTransforms(transforms=_transforms(messages, rods, k, stamp)), log_time=ns)
            if colliders_channel is not None:
                shown = [_collider(messages, name, mesh, motions[name](float(t)) if name in motions else None, stamp)
                         for name, mesh in colliders.items() if k == 0 or name in motions]
                if shown:
                    colliders_channel.log(messages.SceneUpdate(entities=shown), log_time=ns)
        while step is not None:
            solver_channel.log(step[1], log_time=_nanoseconds(step[0]))
            step = next(pending, None)
        for t, data in images:
            ns = _nanoseconds(t)
            preview_channel.log(messages.CompressedImage(timestamp=_timestamp(messages, ns), frame_id="preview",
                                                         data=data, format="png"), log_time=ns)
        if metadata:
            writer.write_metadata(METADATA_NAME, {str(k): str(v) for k, v in metadata.items()})
        writer.close()
        for channel in (rods_channel, frames_channel, solver_channel, preview_channel, colliders_channel):
            if channel is not None:
                channel.close()
        os.replace(tmp, path)
    except BaseException:
        writer.close()
        if tmp.exists():
            tmp.unlink()
        raise
    return path


def _entity(messages, rod: LoggedRod, k: int, stamp):
    """The SceneEntity of one rod in sample k: its centerline, and its tube."""
    positions = rod.positions[k]
    kind = messages.LinePrimitiveLineType.LineLoop if rod.closed else messages.LinePrimitiveLineType.LineStrip
    line = messages.LinePrimitive(type=kind, thickness=2.0, scale_invariant=True, points=_points(messages, positions),
                                  color=messages.Color(**dict(zip("rgba", LINE_COLOR))))
    triangles = []
    if rod.tube is not None:
        points, _ = sweep(rod.tube, positions, rod.frames[k])
        triangles.append(messages.TriangleListPrimitive(points=_points(messages, points),
                                                        indices=rod.tube_indices,
                                                        color=messages.Color(**dict(zip("rgba", TUBE_COLOR)))))
    return messages.SceneEntity(timestamp=stamp, frame_id=WORLD, id=rod.name, lines=[line], triangles=triangles,
                                metadata=[messages.KeyValuePair(key="rod", value=rod.name)])


def _collider(messages, name: str, mesh, vertices: np.ndarray | None, stamp):
    """The SceneEntity of a collider: its triangles at `vertices` (default: the mesh's own)."""
    points = np.asarray(mesh.vertices if vertices is None else vertices, dtype=float)
    faces = np.asarray(mesh.faces, dtype=int).ravel().tolist()
    triangles = messages.TriangleListPrimitive(points=_points(messages, points), indices=faces,
                                               color=messages.Color(**dict(zip("rgba", COLLIDER_COLOR))))
    return messages.SceneEntity(timestamp=stamp, frame_id=WORLD, id=f"collider/{name}", triangles=[triangles],
                                metadata=[messages.KeyValuePair(key="collider", value=name)])


def _transforms(messages, rods: Sequence[LoggedRod], k: int, stamp) -> list:
    """World -> section frames at the rods' ends and at the probes, in sample k."""
    return [messages.FrameTransform(timestamp=stamp, parent_frame_id=WORLD, child_frame_id=name,
                                    translation=messages.Vector3(x=p[0], y=p[1], z=p[2]),
                                    rotation=messages.Quaternion(x=r[0], y=r[1], z=r[2], w=r[3]))
            for rod in rods for name, p, r in zip(rod.anchors, rod.anchor_positions[k].tolist(),
                                                  rod.anchor_rotations[k].tolist())]


def _points(messages, points: np.ndarray) -> list:
    # the SDK's messages take one Point3 object per point; tolist() makes the floats in one pass
    return [messages.Point3(x=x, y=y, z=z) for x, y, z in np.asarray(points, dtype=float).tolist()]


def _nanoseconds(seconds: float) -> int:
    return int(round(float(seconds) * 1e9))


def _timestamp(messages, ns: int):
    sec, nsec = divmod(ns, 1_000_000_000)
    return messages.Timestamp(sec=sec, nsec=nsec)


def _foxglove():
    try:
        import foxglove
        from foxglove import channels, mcap, messages
    except ImportError as exc:  # a dependency; a broken install still gets a clear message
        raise DependencyError("run logs need foxglove-sdk: pip install foxglove-sdk") from exc
    return foxglove, messages, channels, mcap


# ----------------------------------------------------------------------------- reading back


class LogChannel(NamedTuple):
    topic: str
    schema: str  # schema name, e.g. "foxglove.SceneUpdate"
    encoding: str  # message encoding: "protobuf" or "json"
    messages: int
    start: int | None  # first and last log time [ns]
    end: int | None


class RunLog(NamedTuple):
    path: Path
    library: str  # the writer, from the MCAP header
    channels: dict[str, LogChannel]  # by topic
    metadata: dict[str, dict[str, str]]  # by record name


def read_run_log(path: str | os.PathLike) -> RunLog:
    """The channels, message counts, time ranges and metadata of an MCAP file. Raises
    RunLogError for a missing file, or one that is truncated or damaged (saying how far it reads)."""
    from mcap.exceptions import EndOfFile, McapError
    from mcap.records import Channel, Footer, Header, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader

    path = Path(path)
    if path.is_dir():
        path = path / RUN_LOG
    if not path.is_file():
        raise RunLogError(f"{path}: no such file")
    library, schemas, known, counts, spans, metadata = "", {}, {}, {}, {}, {}
    seen_footer, read = False, 0
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise RunLogError(f"{path}: cannot read the file: {exc.strerror or exc}") from None
    try:
        with fh:
            for record in StreamReader(fh, skip_magic=False).records:
                if isinstance(record, Header):
                    library = record.library
                elif isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    known[record.id] = record
                elif isinstance(record, Message):
                    read += 1
                    counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
                    lo, hi = spans.get(record.channel_id, (record.log_time, record.log_time))
                    spans[record.channel_id] = (min(lo, record.log_time), max(hi, record.log_time))
                elif isinstance(record, Metadata):
                    metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Footer):
                    seen_footer = True
    except (EndOfFile, EOFError, struct.error):
        raise RunLogError(f"{path}: truncated MCAP file: it ends in the middle of a record "
                          f"({read} messages readable)") from None
    except (McapError, ValueError, OSError) as exc:
        raise RunLogError(f"{path}: damaged MCAP file after {read} readable messages "
                          f"({type(exc).__name__}: {exc})") from None
    if not seen_footer:
        raise RunLogError(f"{path}: truncated MCAP file: it ends without a footer ({read} messages readable)")
    channels = {}
    for cid, ch in known.items():
        start, end = spans.get(cid, (None, None))
        channels[ch.topic] = LogChannel(ch.topic, schemas.get(ch.schema_id, ""), ch.message_encoding,
                                        counts.get(cid, 0), start, end)
    return RunLog(path, library, channels, metadata)


def describe(log: RunLog) -> list[str]:
    """A few lines about a run log: its channels (messages, time span) and metadata."""
    lines = [f"{log.path}: written by {log.library or 'an unknown writer'}"]
    for ch in log.channels.values():
        span = "" if ch.start is None else f", {ch.start / 1e9:.6g} .. {ch.end / 1e9:.6g} s"
        lines.append(f"  {ch.topic}: {ch.messages} messages ({ch.schema}, {ch.encoding}{span})")
    for name, values in log.metadata.items():
        lines.append(f"  metadata {name!r}: {', '.join(sorted(values))}")
    return lines


def scene_metadata(scene, status: str, message: str, command: Sequence[str] | None) -> dict[str, str]:
    """The "ropekit" metadata of a scene's run: version, command line, scene text, status."""
    from . import __version__

    text = ""
    if scene.source and not scene.source.startswith("<") and os.path.isfile(scene.source):
        try:
            text = Path(scene.source).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            text = ""
    if not text and scene.document is not None:
        text = json.dumps(scene.document, indent=2, sort_keys=True)
    command = list(sys.argv) if command is None else list(command)
    return {"version": __version__, "command_line": shlex.join(command), "scene_file": scene.source,
            "scene": text, "status": status, "message": message}


def log_scene(folder: str | os.PathLike, scene, trajectory, records: Sequence[dict] = (), status: str = "completed",
              message: str = "", command: Sequence[str] | None = None,
              images: Iterable[tuple[float, bytes]] = ()) -> Path:
    """FOLDER/run.mcap of a scene's run: tubes as the scene bakes them (with its [output.log]
    tubes), the scene's probes, and the "ropekit" metadata. Returns the path written."""
    from .model.colliders import display_meshes, display_motions

    dynamic = scene.analysis.kind == "dynamic"
    bake = scene.output.bake
    return write_run_log(Path(folder) / RUN_LOG, trajectory, records=records,
                         tubes=bake if scene.output.mcap_tubes else None, samples=bake.samples,
                         probes=[Probe(p.rod, p.s) for p in scene.output.probes], images=images,
                         metadata=scene_metadata(scene, status, message, command),
                         fps=scene.analysis.settings.fps if dynamic else bake.fps,
                         colliders=display_meshes(scene.model),
                         collider_motions=display_motions(scene.model) if dynamic else None)

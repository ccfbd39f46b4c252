"""Preview and run-log benchmark: seconds per 640x480 off-screen frame of a 100-node rope tube,
and the cost of the MCAP run log as a share of a 20-element dynamic run. Prints JSON.

Rendering: the rope moves through prescribed states (a travelling helical wave with a varying
twist, no two frames alike), rendered by ropekit's preview (one plotter reused for every frame,
stripes, ground grid, 2x2 supersampling) and read back as an image; the first frame (plotter start-up) is
timed apart. Side by side, in the same run: anti-aliasing off, the PNG encoding of each frame,
the whole preview written (PNG frames and MP4), and the baseline of a fresh plotter for every
frame.

Run log: the shipped pendulum scene with 20 elements, run with and without its run.mcap in the
same process, alternately, `--repeats` times each (the fastest of each is reported); the log's
own writing is also timed directly on the finished run, with and without tube triangle lists.

    python scripts/bench/preview.py [--frames 120] [--nodes 100] [--baseline-frames 8] [--repeats 5]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import tempfile
import time
import tomllib
from pathlib import Path


from moving_rope import moving_rope

import ropekit as rk
from ropekit.bake.texture import png_bytes
from ropekit.preview import PreviewOptions, render_frames, write_preview
from ropekit.preview.outputs import PNG_LEVEL
from ropekit.preview.gl import require_gl
from ropekit.run import run_scene
from ropekit.runlog import StepRecorder, log_scene
from ropekit.scene import scene_from_dict

ROOT = Path(__file__).resolve().parents[2]
FPS = 60.0


def render(trajectory, options: PreviewOptions, encode: bool = False) -> dict:
    """Frames of one preview: set-up plus first frame, then seconds per later frame."""
    start = time.perf_counter()
    frames = render_frames(trajectory, options, run_fps=FPS)
    next(frames)
    first = time.perf_counter()
    count = 0
    for frame in frames:
        if encode:
            png_bytes(frame.image, PNG_LEVEL)
        count += 1
    done = time.perf_counter()
    per_frame = (done - first) / count
    return {"first_frame_s": round(first - start, 3), "frames": count, "s_per_frame": round(per_frame, 4),
            "frames_per_s": round(1.0 / per_frame, 1)}


def whole_preview(trajectory, options: PreviewOptions) -> dict:
    """write_preview end to end: sampling, set-up, rendering, PNG frames and the MP4."""
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        done = write_preview(trajectory, Path(folder) / "preview", options, run_fps=FPS)
        wall = time.perf_counter() - start
        size = sum(p.stat().st_size for p in (done.folder).iterdir())
    return {"what": "write_preview: PNG frames and an MP4", "frames": len(done.frames), "wall_s": round(wall, 3),
            "s_per_frame": round(wall / len(done.frames), 4), "bytes": size}


def fresh_plotter_per_frame(trajectory, options: PreviewOptions, count: int) -> dict:
    """The baseline: a new plotter (window, lights, meshes) for every frame."""
    start = time.perf_counter()
    for k in range(count):
        next(render_frames(trajectory, options.with_changes(mode="still", frame=k)))
    per_frame = (time.perf_counter() - start) / count
    return {"what": "a fresh plotter for every frame", "frames": count, "s_per_frame": round(per_frame, 4),
            "frames_per_s": round(1.0 / per_frame, 1)}


def pendulum(elements: int):
    doc = tomllib.loads((ROOT / "assets" / "scenes" / "pendulum_rope.toml").read_text())
    doc["rods"]["rope"]["elements"] = elements
    return scene_from_dict(doc, source=str(ROOT / "assets" / "scenes" / "pendulum_rope.toml"))


def run_log_cost(elements: int, repeats: int) -> dict:
    scene = pendulum(elements)
    quiet = dataclasses.replace(scene, output=dataclasses.replace(scene.output, mcap=False))
    with tempfile.TemporaryDirectory() as folder:
        run_scene(quiet, folder)  # warm-up: numba kernels, imports
        run_scene(scene, folder)
        times = {"with": [], "without": []}
        for _ in range(repeats):
            for key, case in (("without", quiet), ("with", scene)):
                start = time.perf_counter()
                trajectory = run_scene(case, folder, command=["bench"])
                times[key].append(time.perf_counter() - start)
        recorder = StepRecorder()
        trajectory = rk.solve_dynamic(scene.model, scene.analysis.settings, on_step=recorder)
        direct = {}
        for tubes in (False, True):
            case = dataclasses.replace(scene, output=dataclasses.replace(scene.output, mcap_tubes=tubes))
            start = time.perf_counter()
            path = log_scene(folder, case, trajectory, recorder.records, command=["bench"])
            direct[tubes] = (time.perf_counter() - start, os.path.getsize(path))
    without, with_log = min(times["without"]), min(times["with"])
    return {
        "scene": f"pendulum_rope.toml with {elements} elements: {scene.analysis.settings.duration:g} s at "
                 f"{scene.analysis.settings.fps:g} fps",
        "frames": len(trajectory), "steps": len(trajectory.steps),
        "run_without_log_s": round(without, 3), "run_with_log_s": round(with_log, 3),
        "log_share_of_run": round((with_log - without) / without, 4),
        "log_write_s": round(direct[False][0], 4), "log_bytes": direct[False][1],
        "log_write_share_of_run": round(direct[False][0] / without, 4),
        "log_with_tubes_write_s": round(direct[True][0], 4), "log_with_tubes_bytes": direct[True][1],
        "log_with_tubes_share_of_run": round(direct[True][0] / without, 4),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--nodes", type=int, default=100)
    parser.add_argument("--baseline-frames", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--elements", type=int, default=20)
    args = parser.parse_args()
    require_gl()
    trajectory = moving_rope(args.frames, args.nodes)
    options = PreviewOptions(width=640, height=480)
    render(moving_rope(3, args.nodes), options)  # warm-up: pyvista and VTK loading
    ropekit_frames = render(trajectory, options)
    print(json.dumps({
        "bench": "preview", "python": platform.python_version(), "processor": platform.machine(),
        "cpus": os.cpu_count(),
        "render": {
            "size": "640x480", "nodes": args.nodes, "samples_per_element": options.samples, "sides": options.sides,
            "contents": "stripes, ground grid, 2x2 supersampling, smooth shading",
            "ropekit": ropekit_frames,
            "ropekit_no_anti_aliasing": render(trajectory, options.with_changes(anti_aliasing=False)),
            "ropekit_with_png_encoding": render(trajectory, options, encode=True),
            "ropekit_whole_preview": whole_preview(trajectory, options),
            "baseline": fresh_plotter_per_frame(trajectory, options, args.baseline_frames),
        },
        "run_log": run_log_cost(args.elements, args.repeats),
    }, indent=2))


if __name__ == "__main__":
    main()

"""Bake benchmark: 1,000 frames of a 100-node rope to .usdc (curves, a 32-sided skinned tube and a
point-cached tube), wall time and file size.

The rope moves through prescribed states (a travelling helical wave with a slowly varying twist,
no two frames alike), so the benchmark times the bake, not a solve. Side by side, in the same run:
the same bake with its per-point work (the tube sweep of every frame and every numpy -> Vt array
conversion) done in Python loops, as a direct writer would do it. That baseline is timed on the
first `--baseline-frames` frames (it takes minutes for all of them) and is reported per frame and
scaled to the full run, next to ropekit's own bake of those same frames.

    python scripts/bench/bake.py [--frames 1000] [--nodes 100] [--baseline-frames 40]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from contextlib import contextmanager

import numpy as np
from pxr import Gf, Vt

from moving_rope import moving_rope

import ropekit.usd
from ropekit.bake.options import BakeOptions
from ropekit.bake.rods import bake_rods
from ropekit.bake.timing import timing
from ropekit.usd import write_stage

OPTIONS = BakeOptions(sides=32, skin=True, mesh=True, curves="bezier")
FPS = 60.0


# ----------------------------------------------------------------------------- the baseline


def vec3f_loop(values):
    return Vt.Vec3fArray([Gf.Vec3f(float(x), float(y), float(z)) for x, y, z in np.asarray(values)])


def floats_loop(values):
    return Vt.FloatArray([float(v) for v in np.asarray(values).ravel()])


def sweep_loop(topology, positions, frames):
    """The tube placed vertex by vertex."""
    points, normals = [], []
    for k, (y, z), n in zip(topology.sample, topology.offsets, topology.normals):
        r, f = positions[k], frames[k]
        points.append(r + y * f[1] + z * f[2])
        normals.append(n[0] * f[0] + n[1] * f[1] + n[2] * f[2])
    return np.array(points), np.array(normals)


@contextmanager
def per_point_loops():
    """ropekit.usd with its vectorized sweep and array conversions replaced by Python loops."""
    saved = ropekit.usd._f3, ropekit.usd._floats, ropekit.usd.sweep
    ropekit.usd._f3, ropekit.usd._floats, ropekit.usd.sweep = vec3f_loop, floats_loop, sweep_loop
    try:
        yield
    finally:
        ropekit.usd._f3, ropekit.usd._floats, ropekit.usd.sweep = saved


# ----------------------------------------------------------------------------- timing


def bake(trajectory, path) -> dict:
    """Sample, build and write one stage; seconds per stage and the file size."""
    start = time.perf_counter()
    rods = bake_rods(trajectory, OPTIONS)
    sampled = time.perf_counter()
    write_stage(path, rods, timing(trajectory, FPS), OPTIONS)
    done = time.perf_counter()
    return {"wall_s": round(done - start, 3), "sample_s": round(sampled - start, 3),
            "write_s": round(done - sampled, 3), "file_bytes": os.path.getsize(path)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--nodes", type=int, default=100)
    parser.add_argument("--baseline-frames", type=int, default=40)
    args = parser.parse_args()
    trajectory = moving_rope(args.frames, args.nodes)
    rods = bake_rods(moving_rope(2, args.nodes), OPTIONS)
    with tempfile.TemporaryDirectory() as folder:
        bake(moving_rope(2, args.nodes), os.path.join(folder, "warmup.usdc"))  # numba and usd-core loading
        full = bake(trajectory, os.path.join(folder, "rope.usdc"))
        few = moving_rope(args.baseline_frames, args.nodes)
        same = bake(few, os.path.join(folder, "few.usdc"))
        with per_point_loops():
            loops = bake(few, os.path.join(folder, "loops.usdc"))
        identical = open(os.path.join(folder, "few.usdc"), "rb").read() == open(os.path.join(folder, "loops.usdc"),
                                                                               "rb").read()
    scale = args.frames / args.baseline_frames
    print(json.dumps({
        "bench": "bake", "python": platform.python_version(), "processor": platform.machine(),
        "cpus": os.cpu_count(), "frames": args.frames, "nodes": args.nodes, "sides": OPTIONS.sides,
        "samples_per_element": OPTIONS.samples, "tube_vertices": rods[0].tube.vertex_count,
        "joints": len(rods[0].skin.joints), "contents": "bezier curves, skinned tube (UsdSkel), point-cached tube",
        "ropekit": full,
        "baseline": {"what": "same bake, per-point Python loops for the sweep and the Vt conversions",
                     "frames": args.baseline_frames, **loops,
                     "wall_s_scaled_to_all_frames": round(loops["wall_s"] * scale, 1),
                     "same_bytes_as_ropekit": identical},
        "ropekit_on_baseline_frames": same,
        "speedup_on_baseline_frames": round(loops["wall_s"] / same["wall_s"], 1),
    }, indent=2))


if __name__ == "__main__":
    main()

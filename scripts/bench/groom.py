"""Groom benchmark: N keratin strands x 12 elements (10 cm, 100 micrometres, slightly curly) on a
head turning about its vertical axis, under gravity, at 24 frames per second, generalized-alpha
with fixed steps of 1/240 s (10 per frame; --dt for others, and
scripts/validation/groom_time_steps.py for what the step costs in accuracy) and Newton's default
residual tolerance (--tolerance for others, and scripts/validation/groom_tolerances.py for what
a looser one costs).

Prints one JSON object per strand count: wall time, steps, Newton iterations, strands x steps
per second, and the cost per strand-step; then a summary with the growth of the cost from the
smallest to the largest count (1.0 is linear) and the issue's goal (1,000 strands for 2 s in
under 60 s on 2 cores), extrapolated linearly from the largest count run.

    python scripts/bench/groom.py [--strands 10 30 100] [--duration 0.25] [--dt 0.004166667] [--tolerance 1e-3]
                                  [--outputs] [--render COUNT]

With --render COUNT each row also times the USD bake of the result with COUNT render strands
blended from the simulated ones, as cubic Bezier, Catmull-Rom and B-spline curves side by side
(seconds per time sample and megabytes per time sample of the stage).

With --outputs each row also times what a run writes after the solve, from the result: the
node fields of result.npz (Trajectory.arrays: all strands of a time sample in one evaluation)
and the USD bake's samples (bake.sampling.sample_rods), per time sample, side by side with the
same fields sampled one strand at a time (Trajectory.sample per strand, as the writers did
before), on the first --baseline-frames time samples.

The issue's own counts (100, 1,000, 10,000 strands for 2 s) take far longer than a benchmark
run should today; the defaults measure the trend on a shorter run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import tempfile
import time

from ropekit.scene import scene_from_dict
from ropekit.solvers.dynamic import solve_dynamic

GOAL_SECONDS, GOAL_STRANDS, GOAL_DURATION = 60.0, 1000, 2.0


DT = 1 / 240


def groom_scene(strands: int, duration: float, dt: float = DT, tolerance: float | None = None, render: int = 0):
    """The benchmark's scene; `tolerance`: Newton's relative residual tolerance (default: the
    solver's, 1e-7; scripts/validation/groom_tolerances.py measures what looser ones cost);
    `render`: render strands blended from the simulated ones (none: 0)."""
    analysis = {"kind": "dynamic", "duration": duration, "fps": 24, "integrator": "generalized_alpha",
                "rho_inf": 0.5, "adaptive": False, "dt": dt}
    if tolerance is not None:
        analysis["tolerance"] = tolerance
    return scene_from_dict({
        "scene": {"name": "groom_bench", "gravity": [0, 0, -9.81]},
        "grooms": {"hair": {
            "root": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.1},
            "generate": {"count": strands, "length": 0.1, "length_spread": 0.2, "curl_radius": 0.003,
                         "curl_turns": 1.0, "seed": 1},
            "elements": 12, "width": 1e-4,
            "motion": {"kind": "spin", "axis": [0, 0, 1], "times": [0, 0.5, 1.0, 2.0], "omega": [0, 3, 0, 0]},
            **({"render": {"count": render, "seed": 1}} if render else {}),
        }},
        "damping": {"alpha": 4.0},
        "analysis": analysis,
        "output": {"mcap": False},
    })


def output_timings(result, baseline_frames: int) -> dict:
    """Seconds per time sample of the outputs' field sampling, and of the same fields sampled
    one strand at a time (the baseline), on a fresh result each (nothing kept between them)."""
    from ropekit.bake.sampling import sample_rods
    from ropekit.trajectory import Trajectory

    def fresh():
        return Trajectory(result.model, result.time, result.q, qdot=result.qdot, qddot=result.qddot,
                          poles=result.poles, branches=result.branches)

    frames = len(result)
    names = [rod.name for rod in result.model.rods]
    start = time.perf_counter()
    fresh().arrays()
    arrays = (time.perf_counter() - start) / frames
    start = time.perf_counter()
    sample_rods(fresh(), names, 4)
    bake = (time.perf_counter() - start) / frames
    one_by_one = fresh()
    count = min(baseline_frames, frames)
    start = time.perf_counter()
    for t in range(count):
        for name in names:
            one_by_one.sample(name, frame=t)
    baseline = (time.perf_counter() - start) / count
    return {"frames": frames, "node_fields_seconds_per_frame": round(arrays, 4),
            "bake_samples_seconds_per_frame": round(bake, 4),
            "node_fields_one_strand_at_a_time_seconds_per_frame": round(baseline, 4),
            "node_fields_speedup": round(baseline / arrays, 1)}


def render_timings(result, folder: str) -> dict:
    """The USD bake of the result with its render strands, once per cubic basis: seconds in all
    and per time sample, and the stage's size per time sample."""
    from ropekit.bake.options import BakeOptions
    from ropekit.bake.outputs import bake_usd
    from ropekit.trajectory import Trajectory

    # the first time sample alone, untimed: pxr's and the kernels' first use are not the bake's
    first = Trajectory(result.model, result.time[:1], result.q[:1], poles=result.poles[:1],
                       branches=result.branches[:1])
    bake_usd(first, os.path.join(folder, "warm_up.usdc"), BakeOptions(skin=False), fps=24.0)
    frames, out = len(result), {}
    for kind in ("bezier", "catmullRom", "bspline"):
        path = os.path.join(folder, f"groom_{kind}.usdc")
        start = time.perf_counter()
        bake_usd(result, path, BakeOptions(curves=kind, skin=False), fps=24.0)
        wall = time.perf_counter() - start
        out[f"bake_{kind}"] = {"seconds": round(wall, 2), "seconds_per_frame": round(wall / frames, 3),
                               "megabytes_per_frame": round(os.path.getsize(path) / frames / 1e6, 1)}
        os.remove(path)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--strands", type=int, nargs="+", default=[10, 30, 100])
    parser.add_argument("--duration", type=float, default=0.25, help="simulated seconds")
    parser.add_argument("--dt", type=float, default=DT, help="the fixed time step [s]")
    parser.add_argument("--tolerance", type=float, default=None,
                        help="Newton's relative residual tolerance (default: the solver's, 1e-7)")
    parser.add_argument("--outputs", action="store_true", help="also time the outputs' field sampling")
    parser.add_argument("--baseline-frames", type=int, default=2,
                        help="time samples for the one-strand-at-a-time baseline of --outputs")
    parser.add_argument("--render", type=int, default=0, metavar="COUNT",
                        help="also bake the result to USD with COUNT render strands, as Bezier, Catmull-Rom and "
                             "B-spline curves (levels of detail)")
    args = parser.parse_args()
    rows = []
    for n in args.strands:
        scene = groom_scene(n, args.duration, args.dt, args.tolerance, args.render)
        start = time.perf_counter()
        result = solve_dynamic(scene.model, scene.analysis.settings)
        wall = time.perf_counter() - start
        steps = len(result.steps)
        row = {"strands": n, "elements": 12 * n, "simulated_seconds": args.duration, "dt": args.dt,
               "tolerance": scene.analysis.settings.residual_tolerance,
               "wall_seconds": round(wall, 3),
               "steps": steps, "iterations": int(sum(s["iterations"] for s in result.steps)),
               "strand_steps_per_second": round(n * steps / wall, 1),
               "seconds_per_strand_step": wall / (n * steps)}
        if args.outputs:
            row.update(output_timings(result, args.baseline_frames))
        if args.render:
            with tempfile.TemporaryDirectory(prefix="ropekit-bench-groom-") as tmp:
                row.update(render_strands=args.render, **render_timings(result, tmp))
        rows.append(row)
        print(json.dumps(row), flush=True)
    small, large = rows[0], rows[-1]
    growth = (math.log(large["wall_seconds"] / small["wall_seconds"]) / math.log(large["strands"] / small["strands"])
              if len(rows) > 1 else None)
    per_strand_second = large["wall_seconds"] / (large["strands"] * args.duration)
    estimate = per_strand_second * GOAL_STRANDS * GOAL_DURATION
    print(json.dumps({
        "summary": True, "machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
        "cost_exponent_in_strands": round(growth, 3) if growth is not None else None,
        "estimated_wall_seconds_1000_strands_2s": round(estimate, 1), "goal_wall_seconds": GOAL_SECONDS,
        "goal_met": estimate < GOAL_SECONDS,
    }), flush=True)


if __name__ == "__main__":
    main()

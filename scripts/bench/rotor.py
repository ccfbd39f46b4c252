"""Rotor spin-up benchmark: the whole 4 s spin-up of assets/scenes/rotor_spinup.toml.

Prints one JSON object per run, then a summary. Each run reports its wall time, accepted
steps, failed (retried) steps, Newton iterations, and the tip's vertical displacement history
at the output frames (100 per second) against a fine-step reference computed in the same run
(the scene with dt_max = 0.5 ms): the largest difference relative to the initial sag (12.6 cm).

The scene steps with generalized-alpha (rho_inf = 0.8); the reference and the baselines step
with the paper's Newmark. Side by side in the same run, three baselines: the paper's reported
cost (Duan, Li & Pai 2013, 5.3: about 1.5 s per step in MATLAB on a 2.26 GHz laptop, at an
average step of 1.2 ms, i.e. about 3333 steps for the 4 s), as a constant; ropekit with Newmark
and adaptive steps (the scene before it moved to generalized-alpha); and ropekit with Newmark
and a fixed step of 1.2 ms, the paper's average (a step that would cross an output frame, every
10 ms, is shortened to land on it, so this takes 9 steps per frame, 3600 in all). The goal of the issue: the whole
spin-up in under 2 s of wall time with the tip history within 1% of the fine-step reference.

    python scripts/bench/rotor.py [--reference-dt 5e-4] [--check-reference]

--check-reference adds a run at half the reference's dt_max, to show the reference's own error.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from ropekit.scene import load_scene
from ropekit.solvers.dynamic import solve_dynamic

SCENE = Path(__file__).resolve().parents[2] / "assets" / "scenes" / "rotor_spinup.toml"
PAPER_SECONDS_PER_STEP = 1.5
PAPER_AVERAGE_DT = 0.0012
GOAL_WALL_SECONDS = 2.0
GOAL_HISTORY_ERROR = 0.01


def run(label: str, settings, model) -> dict:
    wall = time.perf_counter()
    traj = solve_dynamic(model, settings)
    wall = time.perf_counter() - wall
    rod = model.rods[0]
    tip = np.array([traj.sample(rod.name, [rod.length], frame=i).positions[0] for i in range(len(traj))])
    iterations = np.array([s["iterations"] for s in traj.steps])
    dts = np.array([s["dt"] for s in traj.steps])
    return {
        "label": label,
        "status": traj.status,
        "integrator": settings.integrator,
        "adaptive": settings.adaptive,
        "dt_s": settings.dt,
        "dt_max_s": settings.max_step,
        "wall_seconds": wall,
        "steps": len(traj.steps),
        "failed_steps": traj.failed_steps,
        "newton_iterations_mean": float(iterations.mean()),
        "newton_iterations_total": int(iterations.sum()),
        "dt_mean_s": float(dts.mean()),
        "seconds_per_step": wall / len(traj.steps),
        "_time": traj.time,
        "_tip_z": tip[:, 2],
    }


def compare(result: dict, reference: dict) -> None:
    """Tip-z history difference at the common frames, relative to the initial sag."""
    assert np.allclose(result["_time"], reference["_time"])
    diff = result["_tip_z"] - reference["_tip_z"]
    sag = abs(reference["_tip_z"][0])
    result["tip_z_max_abs_difference_m"] = float(np.abs(diff).max())
    result["tip_z_rms_difference_m"] = float(np.sqrt(np.mean(diff**2)))
    result["tip_z_max_difference_relative_to_sag"] = float(np.abs(diff).max() / sag)
    result["tip_z_final_m"] = float(result["_tip_z"][-1])


def public(result: dict) -> dict:
    """The JSON fields of a run (the comparison fields are against the fine-step reference;
    for the reference itself, with --check-reference, against the run at half its step)."""
    return {k: v for k, v in result.items() if not k.startswith("_")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=str(SCENE))
    parser.add_argument("--reference-dt", type=float, default=5e-4)
    parser.add_argument("--check-reference", action="store_true")
    args = parser.parse_args()

    scene = load_scene(args.scene)
    model, base = scene.model, scene.analysis.settings
    print(json.dumps({"bench": "machine", "python": platform.python_version(), "processor": platform.machine(),
                      "cpus": os.cpu_count(), "numpy": np.__version__}), flush=True)
    solve_dynamic(model, replace(base, duration=0.05))  # compile and warm caches

    shipped = run("scene as shipped", base, model)
    # the baselines and the reference step with the paper's integrator, Newmark average acceleration,
    # at the default error tolerance (1e-4; the fixed-step baseline has no error control)
    newmark = replace(base, integrator="newmark", rho_inf=1.0, error_tolerance=1e-4)
    adaptive_newmark = run("baseline: Newmark with adaptive steps (error tolerance 1e-4)", newmark, model)
    fixed = run("baseline: Newmark, fixed dt = 1.2 ms (the paper's average step)",
                replace(newmark, adaptive=False, dt=PAPER_AVERAGE_DT, dt_max=PAPER_AVERAGE_DT), model)
    h = args.reference_dt
    reference = run(f"reference: Newmark, dt_max = {h * 1e3:g} ms", replace(newmark, dt=min(base.dt, h), dt_max=h),
                    model)
    runs = [shipped, adaptive_newmark, fixed]
    for r in runs:
        compare(r, reference)
    runs.append(reference)
    if args.check_reference:
        finer = run(f"reference check: Newmark, dt_max = {h * 500:g} ms",
                    replace(newmark, dt=min(base.dt, h / 2), dt_max=h / 2), model)
        compare(reference, finer)  # the reference's own error, against half its step
        runs.append(finer)
    for r in runs:
        print(json.dumps({"bench": "rotor_spinup_run", **public(r)}), flush=True)

    paper_steps = round(base.duration / PAPER_AVERAGE_DT)
    print(json.dumps({
        "bench": "rotor_spinup",
        "duration_s": base.duration,
        "wall_seconds": shipped["wall_seconds"],
        "steps": shipped["steps"],
        "failed_steps": shipped["failed_steps"],
        "newton_iterations_mean": shipped["newton_iterations_mean"],
        "tip_z_max_difference_relative_to_sag": shipped["tip_z_max_difference_relative_to_sag"],
        "reference_wall_seconds": reference["wall_seconds"],
        "reference_steps": reference["steps"],
        "baseline_newmark_adaptive_wall_seconds": adaptive_newmark["wall_seconds"],
        "baseline_newmark_adaptive_steps": adaptive_newmark["steps"],
        "baseline_newmark_adaptive_tip_z_max_difference_relative_to_sag":
            adaptive_newmark["tip_z_max_difference_relative_to_sag"],
        "baseline_fixed_1p2ms_wall_seconds": fixed["wall_seconds"],
        "baseline_fixed_1p2ms_steps": fixed["steps"],
        "baseline_fixed_1p2ms_tip_z_max_difference_relative_to_sag": fixed["tip_z_max_difference_relative_to_sag"],
        "baseline_paper_wall_seconds": PAPER_SECONDS_PER_STEP * paper_steps,
        "baseline_paper_steps": paper_steps,
        "speedup_vs_paper": PAPER_SECONDS_PER_STEP * paper_steps / shipped["wall_seconds"],
        "speedup_vs_fixed_1p2ms": fixed["wall_seconds"] / shipped["wall_seconds"],
        "speedup_vs_newmark_adaptive": adaptive_newmark["wall_seconds"] / shipped["wall_seconds"],
        "goal_wall_seconds": GOAL_WALL_SECONDS,
        "goal_history_error": GOAL_HISTORY_ERROR,
        "goal_wall_met": shipped["wall_seconds"] < GOAL_WALL_SECONDS,
        "goal_history_met": shipped["tip_z_max_difference_relative_to_sag"] < GOAL_HISTORY_ERROR,
    }), flush=True)


if __name__ == "__main__":
    main()

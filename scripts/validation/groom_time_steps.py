"""Validation: how the groom benchmark's strands converge with the time step.

Runs the groom of scripts/bench/groom.py (curly keratin strands, 12 elements, on a head that
turns and stops, under gravity, generalized-alpha with rho_inf = 0.5, 24 frames per second) with
fixed steps from 1/60 s to 1/480 s and compares every node's position at every frame with a run
of steps of 1/960 s. Prints one JSON object per step size (largest and rms error, the tips'
travel, Newton iterations) and the observed order between successive step sizes, and writes
them to docs/validation/groom_time_steps.json.

    python scripts/validation/groom_time_steps.py [--strands 30] [--duration 1.0]

Generalized-alpha is second-order accurate (Chung & Hulbert 1993), so halving the step should
quarter the error once the steps resolve the motion.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts" / "bench"))

from groom import groom_scene  # noqa: E402

from ropekit.fem.fields import positions  # noqa: E402
from ropekit.solvers.dynamic import solve_dynamic  # noqa: E402

REFERENCE_STEPS_PER_SECOND = 960
STEPS_PER_SECOND = (60, 120, 240, 480)


def node_paths(strands: int, duration: float, steps_per_second: int,
               tolerance: float | None = None) -> tuple[np.ndarray, int, int]:
    """Node positions (frames, nodes, 3) [m] of a run with fixed steps (and Newton's relative
    residual `tolerance`, default the solver's), its Newton iterations and its failed steps."""
    scene = groom_scene(strands, duration, 1.0 / steps_per_second, tolerance)
    result = solve_dynamic(scene.model, scene.analysis.settings)
    if result.status != "completed":
        setting = "" if tolerance is None else f" and tolerance {tolerance}"
        raise RuntimeError(f"the run with steps of 1/{steps_per_second} s{setting} did not complete: {result.status}")
    nodes = scene.model.mesh.nodes
    paths = np.stack([positions(nodes, q) for q in result.q])
    return paths, int(sum(s["iterations"] for s in result.steps)), int(result.failed_steps)


def node_errors(paths: np.ndarray, against: np.ndarray) -> tuple[float, float]:
    """Largest and rms distance [m] between the nodes of two runs' frames."""
    error = np.linalg.norm(paths - against, axis=2)
    return float(error.max()), float(np.sqrt(np.mean(error**2)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--strands", type=int, default=30)
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "validation" / "groom_time_steps.json")
    args = parser.parse_args()
    reference, ref_iterations, _ = node_paths(args.strands, args.duration, REFERENCE_STEPS_PER_SECOND)
    travel = float(np.linalg.norm(reference - reference[0], axis=2).max())
    rows = []
    for rate in STEPS_PER_SECOND:
        paths, iterations, failed = node_paths(args.strands, args.duration, rate)
        largest, rms = node_errors(paths, reference)
        rows.append({"dt": f"1/{rate}", "steps_per_frame": rate / 24, "max_error_m": largest,
                     "rms_error_m": rms, "newton_iterations": iterations, "failed_steps": failed})
    for coarse, fine in zip(rows, rows[1:]):
        fine["order_from_previous"] = round(math.log2(coarse["rms_error_m"] / fine["rms_error_m"]), 2)
    summary = {"strands": args.strands, "simulated_seconds": args.duration,
               "reference_dt": f"1/{REFERENCE_STEPS_PER_SECOND}", "reference_newton_iterations": ref_iterations,
               "largest_node_travel_m": travel, "rows": rows}
    for row in rows:
        print(json.dumps(row))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps({"summary": True, "largest_node_travel_m": travel, "written": str(args.out)}))


if __name__ == "__main__":
    main()

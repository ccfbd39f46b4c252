"""Validation: what Newton's residual tolerance costs the groom benchmark's strands in accuracy.

Runs the groom of scripts/bench/groom.py (curly keratin strands, 12 elements, on a head that
turns and stops, under gravity, generalized-alpha with rho_inf = 0.5, fixed steps of 1/240 s)
with relative residual tolerances from the solver's default, 1e-7, to 1e-2, and compares every
node's position at every frame with two runs at the default tolerance: one with steps of
1/960 s (the time-step error, as in groom_time_steps.py) and one with the same steps of 1/240 s
(Newton's error alone). Prints one JSON object per tolerance (largest and rms errors, Newton
iterations, failed steps, wall time) and writes them to docs/validation/groom_tolerances.json.

    python scripts/validation/groom_tolerances.py [--strands 30] [--duration 2.0]

A tolerance pays where it saves iterations without moving the nodes by a noticeable share of
the time step's own error.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "scripts" / "validation"))

from groom_time_steps import REFERENCE_STEPS_PER_SECOND, node_errors, node_paths  # noqa: E402

from groom import DT  # noqa: E402  (on the path that groom_time_steps adds)

STEPS_PER_SECOND = round(1.0 / DT)  # the benchmark's step
TOLERANCES = (1e-7, 1e-5, 1e-4, 1e-3, 1e-2)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--strands", type=int, default=30)
    parser.add_argument("--duration", type=float, default=2.0, help="simulated seconds")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "validation" / "groom_tolerances.json")
    args = parser.parse_args()
    reference = node_paths(args.strands, args.duration, REFERENCE_STEPS_PER_SECOND)[0]
    rows = []
    for tolerance in TOLERANCES:
        start = time.perf_counter()
        paths, iterations, failed = node_paths(args.strands, args.duration, STEPS_PER_SECOND, tolerance)
        wall = time.perf_counter() - start
        if not rows:
            default = paths
        max_time, rms_time = node_errors(paths, reference)
        max_newton, rms_newton = node_errors(paths, default)
        rows.append({"tolerance": tolerance, "max_error_m": max_time, "rms_error_m": rms_time,
                     "max_change_from_default_m": max_newton, "rms_change_from_default_m": rms_newton,
                     "newton_iterations": iterations, "failed_steps": failed, "wall_seconds": round(wall, 2)})
        print(json.dumps(rows[-1]), flush=True)
    summary = {"strands": args.strands, "simulated_seconds": args.duration, "dt": f"1/{STEPS_PER_SECOND}",
               "reference_dt": f"1/{REFERENCE_STEPS_PER_SECOND}", "rows": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(summary, indent=2) + "\n")
    print(json.dumps({"summary": True, "written": str(args.out)}))


if __name__ == "__main__":
    main()

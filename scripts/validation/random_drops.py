"""The issue's fifty randomized drops: three ropes dropped into a walled box with a sphere, seeds
0 to 49, each checked at every accepted step for interpenetration (tests/verification/drops.py;
the test suite runs seeds 0 and 1). Writes docs/validation/random_drops.json and prints a
summary.

    python scripts/validation/random_drops.py [--seeds 50] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "docs" / "validation" / "random_drops.json"
sys.path.insert(0, str(ROOT / "tests" / "verification"))

import drops  # noqa: E402


def _one(seed: int) -> dict:
    result = drops.drop(seed)
    result["interpenetration_free"] = drops.interpenetration_free(result)
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    wall = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(_one, range(args.seeds)))
    summary = {
        "drops": len(rows),
        "completed": sum(r["status"] == "completed" for r in rows),
        "interpenetration_free": sum(r["interpenetration_free"] for r in rows),
        "steps": sum(r["steps"] for r in rows),
        "cut_steps": sum(r["cut_steps"] for r in rows),
        "closest_rope_pair_m": min(r["closest_rope_pair_m"] for r in rows),
        "floor_clearance_m": min(r["floor_clearance_m"] for r in rows),
        "sphere_clearance_m": min(r["sphere_clearance_m"] for r in rows),
        "contact_radius_m": drops.RADIUS,
        "wall_seconds": round(time.perf_counter() - wall, 1),
    }
    OUT.write_text(json.dumps({"summary": summary, "drops": rows}, indent=1) + "\n")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()

"""Batch benchmark: 32 jobs, each a 20-element rope swinging for 1 s of dynamics (the rope of
assets/scenes/pendulum_rope.toml with seeded random thickness, stiffness and density), run as a
user runs them, `ropekit batch BATCH.toml` in a fresh process each time: through the local process
pool with 1 and with 2 workers, through a Dask LocalCluster of 2 workers that the command starts
(`--dask-local 2`), and twice through a running LocalCluster of 2 workers that the benchmark
starts beforehand (`--scheduler ADDRESS`: the first batch pays its workers' imports, the second
is a batch on a warm cluster).

Prints one JSON object per executor (wall time of the whole command, including starting Python,
the workers and the cluster; jobs per second; speed-up over the 1-worker pool in the same run;
the sum of the jobs' own wall times from index.json) and a summary with the issue's goals: at
least 1.8x on 2 workers, and a Dask overhead (Dask's wall time minus the 2-worker pool's) under
1 s per batch, both for the cluster the command starts and for a batch on the running one. The three runs' result.npz files are compared byte for byte.

    python scripts/bench/batch.py [--jobs 32] [--duration 1.0]
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import platform
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from ropekit.batch.index import INDEX_JSON, JOBS_DIR

SCENE = Path(__file__).resolve().parents[2] / "assets" / "scenes" / "pendulum_rope.toml"
GOAL_SPEEDUP = 1.8
GOAL_DASK_OVERHEAD = 1.0


def batch_file(folder: Path, jobs: int, duration: float) -> Path:
    path = folder / "bench.toml"
    path.write_text(f"""
[batch]
name = "bench"
scene = "{SCENE.as_posix()}"

[set]
"rods.rope.elements" = 20
"analysis.duration" = {duration}
"output.usd" = false
"output.mcap" = false

[random]
count = {jobs}
seed = 1
"rods.rope.section.diameter" = {{ log_uniform = [0.006, 0.02] }}
"materials.rubber.youngs_modulus" = {{ log_uniform = [10e6, 40e6] }}
"materials.rubber.density" = {{ uniform = [900, 1500] }}
""")
    return path


@contextmanager
def running_cluster():
    """A LocalCluster of 2 single-threaded workers (profiler off, as `--dask-local` starts them);
    yields its scheduler's address."""
    from dask.distributed import LocalCluster

    os.environ["DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED"] = "False"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        yield cluster.scheduler_address


def results(folder: Path) -> dict[str, bytes]:
    return {p.parent.name: p.read_bytes() for p in sorted((folder / JOBS_DIR).glob("*/result.npz"))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=32)
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds per job")
    args = parser.parse_args()
    rows, outputs = {}, {}
    with tempfile.TemporaryDirectory(prefix="ropekit-bench-batch-") as tmp:
        path = batch_file(Path(tmp), args.jobs, args.duration)

        def run(name: str, options: list[str]) -> None:
            out = Path(tmp) / name
            start = time.perf_counter()
            proc = subprocess.run([sys.executable, "-m", "ropekit", "batch", str(path), "-o", str(out), "-q", *options],
                                  capture_output=True, text=True)
            wall = time.perf_counter() - start
            if proc.returncode != 0:
                raise SystemExit(f"{name}: ropekit batch failed: {proc.stderr.strip()}")
            index = json.loads((out / INDEX_JSON).read_text())
            outputs[name] = results(out)
            rows[name] = {
                "executor": name, "options": " ".join(options), "jobs": index["jobs"],
                "wall_seconds": round(wall, 3), "jobs_per_second": round(index["jobs"] / wall, 3),
                "job_seconds_sum": round(sum(r["wall_seconds"] for r in index["rows"]), 3),
                "speedup_vs_pool_1": round(rows["pool_1"]["wall_seconds"] / wall, 3) if rows else 1.0,
            }
            print(json.dumps(rows[name]), flush=True)

        for name, options in (("pool_1", ["-j", "1"]), ("pool_2", ["-j", "2"]), ("dask_2", ["--dask-local", "2"])):
            run(name, options)
        # a running cluster, as a user's would be (started after the others, so that its idle
        # workers take nothing from them); its first batch pays the workers' imports of ropekit
        with running_cluster() as address:
            run("dask_running_first", ["--scheduler", address])
            run("dask_running_again", ["--scheduler", address])
    speedup = rows["pool_2"]["speedup_vs_pool_1"]
    overhead = rows["dask_2"]["wall_seconds"] - rows["pool_2"]["wall_seconds"]
    running = rows["dask_running_again"]["wall_seconds"] - rows["pool_2"]["wall_seconds"]
    print(json.dumps({
        "summary": True, "machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
        "jobs": args.jobs, "simulated_seconds_per_job": args.duration,
        "speedup_pool_2": speedup, "goal_speedup": GOAL_SPEEDUP, "speedup_met": speedup >= GOAL_SPEEDUP,
        "dask_overhead_seconds": round(overhead, 3), "goal_dask_overhead_seconds": GOAL_DASK_OVERHEAD,
        "dask_overhead_met": overhead < GOAL_DASK_OVERHEAD,
        "dask_running_cluster_overhead_seconds": round(running, 3),
        "dask_running_cluster_overhead_met": running < GOAL_DASK_OVERHEAD,
        "identical_results": all(outputs[name] == outputs["pool_1"] for name in outputs),
    }), flush=True)


if __name__ == "__main__":
    main()

"""Batch benchmark: 32 jobs, each a 20-element rope swinging for 1 s of dynamics (the rope of
assets/scenes/pendulum_rope.toml with seeded random thickness, stiffness and density), run as a
user runs them, `ropekit batch BATCH.toml` in a fresh process each time: through the local process
pool with 1 and with 2 workers, through a Dask LocalCluster of 2 workers that the command starts
(`--dask-local 2`), and twice through a running LocalCluster of 2 workers that the benchmark
starts beforehand (`--scheduler ADDRESS`: the first batch pays its workers' imports, the second is
a batch on a warm cluster). Each run is repeated over `--rounds` rounds (this machine's speed
drifts by a fifth between runs) and reported by its median.

Prints one JSON object per executor (wall time of the whole command, including starting Python,
the workers and the cluster; jobs per second; speed-up over the 1-worker pool of the same rounds;
the sum of the jobs' own wall times from index.json, last round) and a summary with the issue's
goals: at least 1.8x on 2 workers, and a Dask overhead (Dask's wall time minus the 2-worker
pool's) under 1 s per batch, both for the cluster the command starts and for a batch on the
running one, with each round's figures beside the medians, and the speed-up of the fastest
rounds (the 1-worker pool's fastest wall over the 2-worker pool's), which a disturbance of the
machine inflates least. Every run's result.npz files are compared byte for byte with the
1-worker pool's.

The command runs with `--json`, and its job lines, timed as they arrive, split each wall in two:
the start (until the first job starts: Python, the imports and the fork server's warm-up, which
both pools pay alike) and the jobs' phase (from there to the last job's end). The summary gives
the jobs' phase's own speed-up, and what the goal's figure would be with the same start and
exactly twice as fast a jobs' phase.

Each round also runs the batch from a batch script's point of view: through the Python API
(`run_batch`) in the benchmark's own process, with 1 and with 2 workers, after a first batch that
started the workers' fork server (untimed: it pays the start once, as a script's first batch
does). Its figures are the local pool's own scaling, with no process start in them (its rows'
speed-up is over its own 1-worker run); the summary gives its speed-up and its first job's start.

Each round also measures this machine's own speed-up on two processes, as a baseline for the
goal's figure: about a second of pure-Python arithmetic in one process, against the same work
split in half over two processes at once (2.0 on two independent idle cores; virtual cores that
share a physical one, or a busy host, give less). The summary gives its median, and the goal's
figure that the batch would reach after the same start if its jobs scaled as that arithmetic does.

    python scripts/bench/batch.py [--jobs 32] [--duration 1.0] [--rounds 3]
"""

from __future__ import annotations

import argparse
import compileall
import json
import logging
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

import ropekit
from ropekit.batch import run_batch
from ropekit.batch.index import INDEX_JSON, JOBS_DIR

SCENE = Path(__file__).resolve().parents[2] / "assets" / "scenes" / "pendulum_rope.toml"
GOAL_SPEEDUP = 1.8
GOAL_DASK_OVERHEAD = 1.0
SPIN_ITERATIONS = 12_000_000
"""About a second of pure-Python arithmetic on one core: no imports, no files, nothing that two
processes share."""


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


def spin_speedup() -> float:
    """This machine's own speed-up on 2 processes for perfectly parallel work: the wall of one
    process doing all SPIN_ITERATIONS over the wall of two processes doing half each at once
    (2.0 on two independent idle cores)."""

    def spin(iterations: int) -> list[str]:
        return [sys.executable, "-S", "-c", f"s = 0\nfor i in range({iterations}):\n    s += i * i"]

    start = time.perf_counter()
    subprocess.run(spin(SPIN_ITERATIONS), check=True)
    alone = time.perf_counter() - start
    start = time.perf_counter()
    pair = [subprocess.Popen(spin(SPIN_ITERATIONS // 2)) for _ in range(2)]
    if any(proc.wait() != 0 for proc in pair):
        raise SystemExit("the arithmetic baseline failed")
    return alone / (time.perf_counter() - start)


def results(folder: Path) -> dict[str, bytes]:
    return {p.parent.name: p.read_bytes() for p in sorted((folder / JOBS_DIR).glob("*/result.npz"))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=32)
    parser.add_argument("--duration", type=float, default=1.0, help="simulated seconds per job")
    parser.add_argument("--rounds", type=int, default=3,
                        help="rounds of all the runs; the figures are each run's median over the rounds")
    args = parser.parse_args()
    # an installed package's modules are compiled at install; a source tree's may not be (with
    # PYTHONDONTWRITEBYTECODE set, every process would compile ropekit again, 0.2 s each)
    compileall.compile_dir(Path(ropekit.__file__).parent, quiet=1)
    walls: dict[str, list[float]] = {}
    firsts: dict[str, list[float]] = {}  # [s] from the command's start to its first job's
    phases: dict[str, list[float]] = {}  # [s] from the first job's start to the last job's end
    rows, outputs = {}, {}
    spins: list[float] = []  # the machine's own 2-process speed-up, once a round
    with tempfile.TemporaryDirectory(prefix="ropekit-bench-batch-") as tmp:
        path = batch_file(Path(tmp), args.jobs, args.duration)

        def run(name: str, options: list[str]) -> None:
            """The command `ropekit batch` with `options`, in a fresh process."""
            out = Path(tmp) / name
            shutil.rmtree(out, ignore_errors=True)
            start = time.perf_counter()
            with tempfile.TemporaryFile("w+") as errors:
                proc = subprocess.Popen([sys.executable, "-m", "ropekit", "batch", str(path), "-o", str(out),
                                         "--json", *options], stdout=subprocess.PIPE, stderr=errors, text=True)
                # (when a job ended: its line's arrival; its own wall time before that: when it started)
                ends = [(time.perf_counter() - start, event["wall_seconds"])
                        for event in map(json.loads, proc.stdout) if event["event"] == "job"]
                failed = proc.wait() != 0
                wall = time.perf_counter() - start
                if failed:
                    errors.seek(0)
                    raise SystemExit(f"{name}: ropekit batch failed: {errors.read().strip()}")
            record(name, " ".join(options), out, wall, ends)

        def run_api(name: str, workers: int) -> None:
            """run_batch in this process, whose fork server is already running."""
            out = Path(tmp) / name
            shutil.rmtree(out, ignore_errors=True)
            ends: list[tuple[float, float]] = []

            def progress(event: dict) -> None:
                if event["event"] == "job":
                    ends.append((time.perf_counter() - start, event["wall_seconds"]))

            start = time.perf_counter()
            result = run_batch(path, out, workers=workers, progress=progress)
            wall = time.perf_counter() - start
            if not result.ok:
                raise SystemExit(f"{name}: run_batch failed: {result.rows}")
            record(name, f"run_batch(workers={workers})", out, wall, ends)

        def record(name: str, options: str, out: Path, wall: float, ends: list[tuple[float, float]]) -> None:
            index = json.loads((out / INDEX_JSON).read_text())
            outputs[name] = results(out)
            walls.setdefault(name, []).append(round(wall, 3))
            firsts.setdefault(name, []).append(round(min(end - job for end, job in ends), 3))
            phases.setdefault(name, []).append(round(max(end for end, _ in ends) - firsts[name][-1], 3))
            median = statistics.median(walls[name])
            rows[name] = {
                "executor": name, "options": options, "jobs": index["jobs"],
                "wall_seconds": median, "wall_seconds_each_round": walls[name],
                "jobs_per_second": round(index["jobs"] / median, 3),
                "job_seconds_sum": round(sum(r["wall_seconds"] for r in index["rows"]), 3),
                "first_job_start_seconds": statistics.median(firsts[name]),
                "jobs_phase_seconds": statistics.median(phases[name]),
            }

        run_batch(path, Path(tmp) / "api_first", workers=2)  # starts this process's fork server, for good
        for _ in range(args.rounds):
            spins.append(round(spin_speedup(), 3))
            for name, options in (("pool_1", ["-j", "1"]), ("pool_2", ["-j", "2"]), ("dask_2", ["--dask-local", "2"])):
                run(name, options)
            run_api("api_pool_1", 1)
            run_api("api_pool_2", 2)
            # a running cluster, as a user's would be (started after the others, so that its idle
            # workers take nothing from them); its first batch pays the workers' imports of ropekit
            with running_cluster() as address:
                run("dask_running_first", ["--scheduler", address])
                run("dask_running_again", ["--scheduler", address])
    for name, row in rows.items():
        baseline = rows["api_pool_1" if name.startswith("api_") else "pool_1"]
        row["speedup_vs_pool_1"] = round(baseline["wall_seconds"] / row["wall_seconds"], 3)
        print(json.dumps(row), flush=True)
    one, two = rows["pool_1"], rows["pool_2"]
    machine = statistics.median(spins)
    speedup = two["speedup_vs_pool_1"]
    overhead = rows["dask_2"]["wall_seconds"] - rows["pool_2"]["wall_seconds"]
    running = rows["dask_running_again"]["wall_seconds"] - rows["pool_2"]["wall_seconds"]
    print(json.dumps({
        "summary": True, "machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
        "jobs": args.jobs, "simulated_seconds_per_job": args.duration, "rounds": args.rounds,
        "speedup_pool_2": speedup, "goal_speedup": GOAL_SPEEDUP, "speedup_met": speedup >= GOAL_SPEEDUP,
        "speedup_pool_2_each_round": [round(a / b, 3) for a, b in zip(walls["pool_1"], walls["pool_2"])],
        # the fastest round of each: what a disturbance of this machine slows least (not the goal's figure)
        "speedup_pool_2_best_rounds": round(min(walls["pool_1"]) / min(walls["pool_2"]), 3),
        # the command's wall split in two: the start that both pools pay (Python, imports, the fork
        # server's warm-up) and the jobs from the first one's start to the last one's end
        "first_job_start_seconds": {name: row["first_job_start_seconds"] for name, row in (("pool_1", one),
                                                                                         ("pool_2", two))},
        "jobs_phase_speedup_pool_2": round(one["jobs_phase_seconds"] / two["jobs_phase_seconds"], 3),
        # the goal's figure if two workers ran the jobs exactly twice as fast, after the same start
        "speedup_pool_2_with_perfect_jobs_phase": round(
            one["wall_seconds"] / (one["wall_seconds"] - one["jobs_phase_seconds"] / 2), 3),
        # the same, if the jobs' phase scaled as plain arithmetic does on this machine's two cores
        "machine_speedup_2_processes": machine, "machine_speedup_each_round": spins,
        "speedup_pool_2_with_machine_scaling": round(one["wall_seconds"] / (
            one["wall_seconds"] - one["jobs_phase_seconds"] + one["jobs_phase_seconds"] / machine), 3),
        # the local pool's own scaling: run_batch in a process whose fork server is running
        "speedup_api_pool_2_warm": rows["api_pool_2"]["speedup_vs_pool_1"],
        "speedup_api_pool_2_warm_each_round": [round(a / b, 3) for a, b in zip(walls["api_pool_1"],
                                                                                 walls["api_pool_2"])],
        "first_job_start_seconds_api_warm": {name: rows[name]["first_job_start_seconds"]
                                             for name in ("api_pool_1", "api_pool_2")},
        "dask_overhead_seconds": round(overhead, 3), "goal_dask_overhead_seconds": GOAL_DASK_OVERHEAD,
        "dask_overhead_met": overhead < GOAL_DASK_OVERHEAD,
        "dask_overhead_each_round": [round(a - b, 3) for a, b in zip(walls["dask_2"], walls["pool_2"])],
        "dask_running_cluster_overhead_seconds": round(running, 3),
        "dask_running_cluster_overhead_met": running < GOAL_DASK_OVERHEAD,
        "identical_results": all(outputs[name] == outputs["pool_1"] for name in outputs),
    }), flush=True)


if __name__ == "__main__":
    main()

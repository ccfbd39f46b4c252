"""Batches that really run: the local pool and a Dask LocalCluster give the same outputs, failures
stay in their job, --resume reruns only what is not done, and a batch killed mid-run and resumed
ends with the outputs of an uninterrupted one."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from cli_runner import ROOT, ropekit
from scene_texts import cantilever_toml, swing_toml

from ropekit.batch import DaskCluster, LocalPool, load_batch, run_batch, run_scenes
from ropekit.batch.index import INDEX_CSV, INDEX_JSON, JOB_FILE, JOBS_DIR
from ropekit.scene import load_scene, scene_from_dict
from ropekit.solvers.static import solve_static

GRID = """
[batch]
name = "beams"
scene = "beam.toml"

[set]
"output.mcap" = false

[grid]
"rods.beam.elements" = {elements}
"loads[0].force" = [[0, 0, -5], [0, 0, -10], [0, 0, -20], [0, 0, -40]]
"""


def beam_batch(folder: Path, elements: str = "[4, 8]") -> Path:
    (folder / "beam.toml").write_text(cantilever_toml("beam", 'probes = [{ rod = "beam", at = "end" }]'))
    path = folder / "beams.toml"
    path.write_text(GRID.format(elements=elements))
    return path


def rows_without_times(folder: Path) -> list[dict]:
    rows = json.loads((folder / INDEX_JSON).read_text())["rows"]
    return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in rows]


def job_files(folder: Path) -> dict[str, bytes]:
    """Every job's files, summary.json without its wall time (the one thing that differs run to run)."""
    files = {}
    for path in sorted((folder / JOBS_DIR).rglob("*")):
        if path.is_file() and path.name != JOB_FILE:
            data = path.read_bytes()
            if path.name == "summary.json":
                summary = json.loads(data)
                summary.pop("wall_seconds")
                data = json.dumps(summary, sort_keys=True).encode()
            files[path.relative_to(folder).as_posix()] = data
    return files


def test_local_pool_and_dask_give_identical_results(tmp_path):
    """The local pool, a LocalCluster started for the batch, and a running cluster reached by its
    scheduler's address (started here, as a user's cluster would be) give the same index and files."""
    import logging

    from dask.distributed import LocalCluster

    batch = load_batch(beam_batch(tmp_path))
    pool = run_batch(batch, tmp_path / "pool", executor=LocalPool(2))
    dask = run_batch(batch, tmp_path / "dask", executor=DaskCluster(local_workers=2))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster:
        remote = run_batch(batch, tmp_path / "remote", executor=DaskCluster(scheduler=cluster.scheduler_address))
    assert pool.ok and dask.ok and remote.ok and pool.ran == dask.ran == remote.ran == 8
    assert rows_without_times(tmp_path / "pool") == rows_without_times(tmp_path / "dask") == \
        rows_without_times(tmp_path / "remote")
    pool_files, dask_files = job_files(tmp_path / "pool"), job_files(tmp_path / "dask")
    assert len(pool_files) == 8 * 3 and pool_files == dask_files == job_files(tmp_path / "remote")
    # the index holds each job's parameters and its tip position, and they are the run's own
    for row in json.loads((tmp_path / "pool" / INDEX_JSON).read_text())["rows"]:
        summary = json.loads((tmp_path / "pool" / row["folder"] / "summary.json").read_text())
        assert row["results"]["probes[0].position"] == summary["probes"][0]["position"]
        assert summary["status"] == "completed" and row["params"]["rods.beam.elements"] in (4, 8)
    csv_lines = (tmp_path / "pool" / INDEX_CSV).read_text().splitlines()
    assert len(csv_lines) == 9 and "probes[0].position[2]" in csv_lines[0]


def test_a_failing_job_stays_local_and_resume_reruns_only_it(tmp_path):
    path = beam_batch(tmp_path, elements="[4, 0]")  # 0 elements: jobs 4..7 cannot be built
    first = ropekit("batch", path.name, "-j", "2", "-q", cwd=tmp_path)
    assert first.returncode == 1 and first.stderr == ""
    index = json.loads((tmp_path / "out" / "beams" / INDEX_JSON).read_text())
    assert (index["completed"], index["failed"], index["pending"]) == (4, 4, 0)
    for row in index["rows"][4:]:
        assert row["status"] == "failed"
        assert "job_0004" in index["rows"][4]["message"] and "rods.beam.elements" in row["message"]
    again = ropekit("batch", path.name, "--resume", "--json", cwd=tmp_path)
    events = [json.loads(line) for line in again.stdout.splitlines()]
    assert events[0]["skipped"] == 4 and sorted(e["id"] for e in events if e["event"] == "job") == [
        "job_0004", "job_0005", "job_0006", "job_0007"]
    # the variation fixed, a resume reruns the changed jobs only
    path.write_text(GRID.format(elements="[4, 8]"))
    fixed = ropekit("batch", path.name, "--resume", "--json", cwd=tmp_path)
    assert fixed.returncode == 0, fixed.stderr
    events = [json.loads(line) for line in fixed.stdout.splitlines()]
    assert events[-1] == {**events[-1], "completed": 8, "failed": 0, "ran": 4, "skipped": 4}


def test_a_solver_failure_is_recorded_with_its_summary(tmp_path):
    (tmp_path / "beam.toml").write_text(cantilever_toml("beam"))
    (tmp_path / "b.toml").write_text('[batch]\nscene = "beam.toml"\n[grid]\n"analysis.max_iterations" = [25, 1]\n'
                                     '"loads[0].force" = [[0, 0, -400]]\n')
    result = run_batch(tmp_path / "b.toml", tmp_path / "out", workers=1)
    ok, bad = result.rows
    assert ok["status"] == "completed" and bad["status"] == "failed" and "load" in bad["message"]
    summary = json.loads((tmp_path / "out" / bad["folder"] / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["message"]


def test_run_scenes_returns_each_result_in_order(tmp_path):
    (tmp_path / "a.toml").write_text(cantilever_toml("a"))
    scene = load_scene(tmp_path / "a.toml")
    doc = json.loads(json.dumps(scene.document))
    doc["rods"]["beam"]["elements"] = 6
    broken = {**doc, "rods": {"beam": {**doc["rods"]["beam"], "elements": 0}}}
    results = run_scenes([scene, doc, tmp_path / "a.toml", broken], workers=2)
    assert [r.status for r in results] == ["completed"] * 3 + ["failed"]
    assert results[3].trajectory is None and "elements" in results[3].message
    direct = solve_static(scene.model, scene.analysis.settings)
    np.testing.assert_array_equal(results[0].trajectory.q, direct.q)
    np.testing.assert_array_equal(results[2].trajectory.q, direct.q)
    six = scene_from_dict(doc)
    np.testing.assert_array_equal(results[1].trajectory.q, solve_static(six.model, six.analysis.settings).q)
    assert all(r.folder is None for r in results)


def test_a_scripts_later_batches_fork_their_workers_from_the_same_server(tmp_path):
    """A script pays the start once (docs/batch.md, Python): the fork server that its first batch
    started, with ropekit and the kernels loaded, serves its later batches too."""
    import multiprocessing.forkserver

    from ropekit.batch import executors

    if not executors._has_fork_server():
        pytest.skip("workers are spawned here")
    (tmp_path / "a.toml").write_text(cantilever_toml("a"))
    servers = []
    for _ in range(2):
        assert [r.status for r in run_scenes([tmp_path / "a.toml"] * 2, workers=2)] == ["completed"] * 2
        servers.append(multiprocessing.forkserver._forkserver._forkserver_pid)  # no public accessor
    assert servers[0] is not None and servers[1] == servers[0]


def test_where_workers_are_spawned_they_give_the_same_results(tmp_path, monkeypatch):
    """On macOS (and Windows) the pool spawns its workers instead of forking them from the fork
    server; the results are the same."""
    from ropekit.batch import executors

    (tmp_path / "a.toml").write_text(cantilever_toml("a"))
    scene = load_scene(tmp_path / "a.toml")
    forked = run_scenes([scene], workers=1)
    monkeypatch.setattr(executors, "_has_fork_server", lambda: False)
    assert executors.LocalPool(1).start() is False
    spawned = run_scenes([scene], workers=1)
    assert forked[0].status == spawned[0].status == "completed"
    np.testing.assert_array_equal(forked[0].trajectory.q, spawned[0].trajectory.q)


SIX_DIAMETERS = ('[batch]\nscene = "swing.toml"\n[grid]\n'
                 '"rods.rope.section.diameter" = [0.006, 0.008, 0.01, 0.012, 0.014, 0.016]\n')
"""A batch of six swinging ropes of swing.toml."""


def _in_background(folder: Path, *options: str, **popen) -> subprocess.Popen:
    """`ropekit batch b.toml -o cut OPTIONS -q` in `folder`, started and left running in a session
    of its own, its temporary files in folder/tmp (where a killed worker's job folder stays)."""
    (folder / "tmp").mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(folder / "tmp")}
    return subprocess.Popen([sys.executable, "-m", "ropekit", "batch", "b.toml", "-o", "cut", *options, "-q"],
                            cwd=folder, env=env, start_new_session=True, **popen)


def _wait_for_jobs(proc: subprocess.Popen, folder: Path, *ids: str) -> None:
    """Until the jobs `ids` of the batch in folder/cut have finished (the batch still running)."""
    jobs = folder / "cut" / JOBS_DIR
    deadline = time.monotonic() + 120
    while not all((jobs / job / JOB_FILE).exists() for job in ids):
        assert time.monotonic() < deadline and proc.poll() is None, "the batch ended before it could be stopped"
        time.sleep(0.02)


def _session(sid: int) -> list[int]:
    """The live processes (zombies left out) of session `sid`, from /proc."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue  # ended while listed
        if fields[0] != "Z" and int(fields[3]) == sid:
            pids.append(int(stat.parent.name))
    return pids


def _session_left(sid: int) -> list[int]:
    """The processes of session `sid` still alive after waiting up to 30 s for them to end."""
    deadline = time.monotonic() + 30
    while _session(sid) and time.monotonic() < deadline:
        time.sleep(0.05)
    return _session(sid)


def test_kill_and_resume_gives_the_uninterrupted_outputs(tmp_path):
    (tmp_path / "swing.toml").write_text(swing_toml("", duration=0.6, fps=20))
    (tmp_path / "b.toml").write_text(SIX_DIAMETERS)
    whole = ropekit("batch", "b.toml", "-o", "whole", "-j", "1", "-q", cwd=tmp_path, timeout=300)
    assert whole.returncode == 0, whole.stderr

    proc = _in_background(tmp_path, "-j", "1")
    _wait_for_jobs(proc, tmp_path, "job_0001")
    jobs = tmp_path / "cut" / JOBS_DIR
    os.killpg(proc.pid, signal.SIGKILL)  # the batch and its worker, mid-run
    proc.wait()
    finished = [p for p in jobs.iterdir() if not p.name.startswith(".tmp-")]
    assert 2 <= len(finished) < 6
    assert all((p / JOB_FILE).is_file() and (p / "result.npz").is_file() for p in finished)  # whole or absent

    resumed = ropekit("batch", "b.toml", "-o", "cut", "--resume", "-q", cwd=tmp_path, timeout=300)
    assert resumed.returncode == 0, resumed.stderr
    assert not list(jobs.glob(".tmp-*"))
    assert job_files(tmp_path / "cut") == job_files(tmp_path / "whole")
    assert rows_without_times(tmp_path / "cut") == rows_without_times(tmp_path / "whole")


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="lists processes through /proc")
@pytest.mark.parametrize("executor, removes_folders", [(["-j", "2"], True), (["--dask-local", "2"], False)],
                         ids=["local pool", "Dask LocalCluster"])
def test_a_command_killed_outright_leaves_no_process_or_job_folder_behind(tmp_path, executor, removes_folders):
    """Killed outright (kill -9, the out-of-memory killer), the command's workers notice and end,
    and with them the fork server; the local pool's workers remove their jobs' temporary folders
    first. Before, the local pool's workers waited for ever on its queues. (A LocalCluster's
    workers end by themselves, at once, and leave their running jobs' folders.)"""
    from ropekit.batch.job import FOLDER_PREFIX

    (tmp_path / "swing.toml").write_text(swing_toml("", duration=0.6, fps=20))
    (tmp_path / "b.toml").write_text(SIX_DIAMETERS)
    proc = _in_background(tmp_path, *executor, stderr=subprocess.DEVNULL)
    _wait_for_jobs(proc, tmp_path, "job_0001")
    assert len(_session(proc.pid)) >= 4  # the command, the fork server and two workers (and perhaps more)
    os.kill(proc.pid, signal.SIGKILL)  # the command only
    proc.wait()
    assert _session_left(proc.pid) == []
    if removes_folders:
        assert not list((tmp_path / "tmp").glob(f"{FOLDER_PREFIX}*"))


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="lists processes through /proc")
def test_a_terminated_command_stops_at_once_and_keeps_an_index_of_what_finished(tmp_path):
    """SIGTERM (`kill PID`, a timeout, a script's terminate()) stops a batch as Ctrl-C does, without
    waiting for the running jobs: exit status 143 with one line, the final index listing the jobs
    that finished, no worker and no job folder left. Two short jobs finish first; the two long ones
    would run for many seconds."""
    from ropekit.batch.job import FOLDER_PREFIX

    (tmp_path / "swing.toml").write_text(swing_toml("", duration=0.1, fps=10))
    (tmp_path / "b.toml").write_text('[batch]\nscene = "swing.toml"\n'
                                     '[grid]\n"analysis.duration" = [0.1, 0.1, 600, 600]\n')
    proc = _in_background(tmp_path, "-j", "2", stderr=subprocess.PIPE, text=True)
    _wait_for_jobs(proc, tmp_path, "job_0000", "job_0001")
    time.sleep(0.3)  # the long jobs are running
    os.kill(proc.pid, signal.SIGTERM)
    stopped = time.monotonic()
    _, err = proc.communicate(timeout=60)
    assert time.monotonic() - stopped < 10  # a long job alone needs minutes
    assert proc.returncode == 143 and err.splitlines() == ["ropekit: error: terminated"]
    index = json.loads((tmp_path / "cut" / INDEX_JSON).read_text())
    assert [row["status"] for row in index["rows"]] == ["completed", "completed", "pending", "pending"]
    assert sorted(p.name for p in (tmp_path / "cut" / JOBS_DIR).iterdir()) == ["job_0000", "job_0001"]
    assert _session_left(proc.pid) == []
    assert not list((tmp_path / "tmp").glob(f"{FOLDER_PREFIX}*"))


@pytest.mark.parametrize("args, fragment", [
    (("--workers", "0"), "--workers must be at least 1"),
    (("--dask-local", "2", "--workers", "2"), "--workers is for the local pool"),
])
def test_bad_arguments_exit_2(tmp_path, args, fragment):
    beam_batch(tmp_path)
    proc = ropekit("batch", "beams.toml", *args, cwd=tmp_path)
    assert proc.returncode == 2 and fragment in proc.stderr and not (tmp_path / "out").exists()


def test_an_unreachable_cluster_leaves_nothing_behind(tmp_path):
    """No scheduler at the address: one clear error, and no output folder (nothing ran)."""
    from ropekit.batch import ExecutorError

    batch = load_batch(beam_batch(tmp_path))
    with pytest.raises(ExecutorError, match="cannot connect to the Dask scheduler at tcp://127.0.0.1:9"):
        run_batch(batch, tmp_path / "out", executor=DaskCluster(scheduler="tcp://127.0.0.1:9", connect_timeout=1))
    assert not (tmp_path / "out").exists()


STARTUP = """
import json, sys
from ropekit.batch import executors
loaded = []
start = executors.LocalPool.start
def recording(self):
    loaded.append([m for m in ("numba", "scipy") if m in sys.modules])
    return start(self)
executors.LocalPool.start = recording
from ropekit.cli import main
code = main(["batch", "beams.toml", "-o", "out", "-q"])
print(json.dumps([code, loaded]))
"""


def test_the_command_starts_its_fork_server_before_it_loads_the_solvers(tmp_path):
    """The server's imports and kernels (0.6 s) are what the first job waits for; loading the
    batch imports the solvers in this process too, at the same time, on the other core."""
    beam_batch(tmp_path, "[4]")
    proc = subprocess.run([sys.executable, "-c", STARTUP], cwd=tmp_path, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert proc.returncode == 0, proc.stderr
    code, loaded = json.loads(proc.stdout.splitlines()[-1])
    assert code == 0 and loaded[0] == []  # the first start (later ones find the server running)


def test_the_command_leaves_without_teardown_but_with_its_output_and_clean_up(tmp_path):
    """console() skips the interpreter's teardown: its output still arrives whole through a pipe,
    its exit status is main's, and the exit handlers still run (multiprocessing removes its
    temporary folder)."""
    beam_batch(tmp_path)
    temporary = tmp_path / "tmp"
    temporary.mkdir()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "TMPDIR": str(temporary)}
    proc = subprocess.run([sys.executable, "-m", "ropekit", "batch", "beams.toml", "-o", "out", "--json"],
                          cwd=tmp_path, capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    events = [json.loads(line) for line in proc.stdout.splitlines()]
    assert [e["event"] for e in events] == ["start"] + ["job"] * 8 + ["end"] and events[-1]["completed"] == 8
    assert list(temporary.iterdir()) == []
    bad = subprocess.run([sys.executable, "-m", "ropekit", "batch", "missing.toml"], cwd=tmp_path,
                         capture_output=True, text=True, env=env, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("ropekit: error: ")

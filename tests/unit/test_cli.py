"""The command line (in subprocesses, as a user runs it) and run_scene's outputs."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from cli_runner import ROOT, assert_one_error_line, ropekit
from scene_texts import cantilever_toml, swing_toml

from ropekit.errors import ConvergenceError
from ropekit.run import run_scene
from ropekit.scene import scene_from_dict

SCENES = ROOT / "assets" / "scenes"

GOOD = cantilever_toml("tiny", 'probes = [{ rod = "beam", at = "end" }]')


DYNAMIC = swing_toml('probes = [{ rod = "rope", at = "end" }]')


@pytest.fixture
def good_scene(tmp_path: Path) -> Path:
    path = tmp_path / "tiny.toml"
    path.write_text(GOOD)
    return path


@pytest.mark.parametrize("text, fragments", [
    (GOOD.replace("youngs_modulus", "youngs_modulos"),
     ["bad.toml: materials.steel: unknown key 'youngs_modulos' (did you mean 'youngs_modulus'?)"]),
    (GOOD.replace("diameter = 0.01", "diameter = -1"),
     ["bad.toml: rods.beam.section.diameter: must be a positive number, got -1"]),
    (GOOD.replace('at = "end"\nforce', 'at = 2.5\nforce'), ["bad.toml: loads[0].at:", "lies outside rod 'beam'"]),
    (GOOD.replace("[analysis]", "[analysis\n"), ["bad.toml: invalid TOML:", "line"]),
    (DYNAMIC.replace("duration = 0.1", "duration = 0.1\nrho_inf = 0.5"),
     ['bad.toml: analysis.rho_inf: applies only to integrator = "generalized_alpha"']),
    (DYNAMIC.replace('kind = "pin"', 'kind = "fix"\nvalues = { u = 0 }\nmotion = { kind = "spin" }'),
     ["bad.toml: constraints[0].motion: only a pin or a clamp can move"]),
])
def test_bad_scene_is_one_line_and_writes_nothing(tmp_path, text, fragments):
    (tmp_path / "bad.toml").write_text(text)
    proc = ropekit("run", "bad.toml", "-o", "results", cwd=tmp_path)
    assert proc.returncode == 2
    assert_one_error_line(proc, *fragments)
    proc = ropekit("run", "bad.toml", cwd=tmp_path)  # the default output folder
    assert proc.returncode == 2
    assert not (tmp_path / "results").exists() and not (tmp_path / "out").exists()


def test_missing_file(tmp_path):
    proc = ropekit("check", "nope.toml", cwd=tmp_path)
    assert proc.returncode == 2
    assert_one_error_line(proc, "nope.toml: no such file")


def test_usage_errors_exit_2(tmp_path):
    assert ropekit(cwd=tmp_path).returncode == 2
    assert ropekit("run", cwd=tmp_path).returncode == 2
    assert ropekit("frobnicate", "x.toml", cwd=tmp_path).returncode == 2


def test_check_prints_one_ok_line(tmp_path, good_scene):
    proc = ropekit("check", good_scene.name, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [
        "OK tiny.toml: scene 'tiny': 1 rod, 4 elements, 35 DOFs, 1 constraint, 1 load, static analysis"]
    assert proc.stderr == ""
    assert not (tmp_path / "out").exists()


def test_run_writes_the_outputs(tmp_path, good_scene):
    proc = ropekit("run", good_scene.name, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out" / "tiny"  # the default output folder, from the working directory
    assert "load factor 1.0000" in proc.stdout and str(Path("out") / "tiny") in proc.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["scene"] == "tiny" and summary["message"] == ""
    assert [s["load_factor"] for s in summary["steps"]] == pytest.approx([0.0, 0.5, 1.0])
    (probe,) = summary["probes"]
    assert probe["rod"] == "beam" and probe["at"] == "end" and probe["s"] == 1.0
    assert np.shape(probe["frame"]) == (3, 3) and len(probe["strains"]) == 4
    with np.load(out / "result.npz") as result:
        assert result["time"][-1] == pytest.approx(1.0)
        assert result["beam/positions"].shape == (3, 5, 3)
        np.testing.assert_allclose(result["beam/positions"][-1, -1], probe["position"])
    # no temporary files
    assert sorted(p.name for p in out.iterdir()) == ["result.npz", "run.mcap", "scene.json", "summary.json"]


def test_run_quiet_and_output_option(tmp_path, good_scene):
    proc = ropekit("run", good_scene.name, "-o", "elsewhere", "--quiet", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == "" and proc.stderr == ""
    assert (tmp_path / "elsewhere" / "result.npz").exists()
    assert not (tmp_path / "out").exists()


def test_solver_failure_exits_1_with_partial_results(tmp_path, good_scene):
    text = GOOD.replace("load_steps = 2", "load_steps = 2\nmax_iterations = 1\ntolerance = 1e-14")
    good_scene.write_text(text)
    proc = ropekit("run", good_scene.name, "-o", "failed", cwd=tmp_path)
    assert proc.returncode == 1
    assert_one_error_line(proc, "static solve failed")
    summary = json.loads((tmp_path / "failed" / "summary.json").read_text())
    assert summary["status"] == "failed" and "did not converge" in summary["message"]
    assert summary["result"] == "result.npz" and summary["load_factor"] == 0.0
    with np.load(tmp_path / "failed" / "result.npz") as result:
        assert result["time"].tolist() == [0.0]


def test_dynamic_run_reports_progress_on_stderr(tmp_path):
    (tmp_path / "swing.toml").write_text(DYNAMIC)
    proc = ropekit("check", "swing.toml", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout.splitlines() == [
        "OK swing.toml: scene 'swing': 1 rod, 4 elements, 35 DOFs, 1 constraint, 0 loads, "
        "dynamic analysis of 0.1 s at 50 fps (newmark, start rest)"]
    proc = ropekit("run", "swing.toml", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout.splitlines()
    assert out[0].startswith("running swing.toml: scene 'swing'") and out[-1].startswith("completed in ")
    assert len(out) == 2
    progress = proc.stderr.splitlines()  # not a terminal: a line per tenth of the duration (one per frame here)
    assert len(progress) == 5 and progress[-1].startswith("  t = 0.1 / 0.1 s, frame 5/5, ")
    assert progress[-1].endswith(" iterations/s, 0.0 s left")
    summary = json.loads((tmp_path / "out" / "swing" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["frames"] == 6
    assert progress[-1].startswith(f"  t = 0.1 / 0.1 s, frame 5/5, {summary['steps']['count']} steps, ")
    proc = ropekit("run", "swing.toml", "-q", "-o", "quiet", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stdout == "" and proc.stderr == ""
    assert (tmp_path / "quiet" / "result.npz").exists()


def test_json_progress_is_one_object_per_frame(tmp_path):
    (tmp_path / "swing.toml").write_text(DYNAMIC)
    proc = ropekit("run", "swing.toml", "--json", cwd=tmp_path)
    assert proc.returncode == 0 and proc.stderr == ""
    events = [json.loads(line) for line in proc.stdout.splitlines()]
    summary = json.loads((tmp_path / "out" / "swing" / "summary.json").read_text())
    frames = [e for e in events if e["event"] == "frame"]
    assert [e["frame"] for e in frames] == [1, 2, 3, 4, 5] and frames[-1]["t"] == 0.1
    assert frames[-1]["steps"] == summary["steps"]["count"]
    assert frames[-1]["iterations"] == sum(summary["steps"]["iterations"])
    assert events[-1]["event"] == "end" and events[-1]["status"] == "completed" and len(events) == 6
    (tmp_path / "beam.toml").write_text(GOOD)
    static = [json.loads(line) for line in ropekit("run", "beam.toml", "--json", cwd=tmp_path).stdout.splitlines()]
    assert [e["event"] for e in static] == ["load_step", "load_step", "end"] and static[1]["load_factor"] == 1.0


def test_dynamic_failure_exits_1_with_partial_results(tmp_path):
    (tmp_path / "swing.toml").write_text(DYNAMIC.replace("fps = 50", "fps = 50\nmax_iterations = 1\n"
                                                                     "tolerance = 1e-14\ndt_min = 1e-3"))
    proc = ropekit("run", "swing.toml", "-o", "failed", "-q", cwd=tmp_path)
    assert proc.returncode == 1
    assert_one_error_line(proc, "dynamic run failed at t = 0 s", "did not converge")
    summary = json.loads((tmp_path / "failed" / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["frames"] == 1 and summary["result"] == "result.npz"


def test_console_script(tmp_path, good_scene):
    script = shutil.which("ropekit", path=os.path.dirname(sys.executable))
    if script is None:
        pytest.skip("the ropekit console script is not installed in this environment")
    proc = subprocess.run([script, "check", good_scene.name], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.startswith("OK tiny.toml")


# ----------------------------------------------------------------------------- run_scene in-process


def test_run_scene_in_process(tmp_path):
    scene = scene_from_dict(tomllib.loads(GOOD), source="tiny.toml")
    calls = []
    trajectory = run_scene(scene, tmp_path / "a", progress=lambda lam, info: calls.append(lam))
    assert calls == pytest.approx([0.5, 1.0])
    assert trajectory.status == "completed"
    assert (tmp_path / "a" / "result.npz").exists() and (tmp_path / "a" / "summary.json").exists()


def test_run_scene_failure_replaces_a_stale_summary(tmp_path):
    doc = tomllib.loads(GOOD)
    run_scene(scene_from_dict(doc), tmp_path)
    doc["analysis"].update(max_iterations=1, tolerance=1e-14)
    with pytest.raises(ConvergenceError) as info:
        run_scene(scene_from_dict(doc), tmp_path)
    assert info.value.result is not None
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["message"] == str(info.value)
    assert summary["probes"][0]["position"] == pytest.approx([1.0, 0.0, 0.0])  # the reference state


def test_an_interrupted_run_removes_only_the_empty_folders_it_made(tmp_path):
    """Ctrl-C (or SIGTERM in the command) during the solve: the output folder and the parents that
    the run made go, being empty; a folder that was there before stays."""
    scene = scene_from_dict(tomllib.loads(DYNAMIC), source="swing.toml")

    def interrupt(t, info):
        raise KeyboardInterrupt

    (tmp_path / "kept").mkdir()
    for out in (tmp_path / "new" / "deeper" / "run", tmp_path / "kept" / "run"):
        with pytest.raises(KeyboardInterrupt):
            run_scene(scene, out, progress=interrupt)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["kept"] and not any((tmp_path / "kept").iterdir())

"""`ropekit run` with [output] usd = true, `ropekit bake RESULT_DIR`, and reading run folders back."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from pxr import Usd, UsdGeom

import ropekit.result
import ropekit.run
from ropekit.cli import main
from ropekit.errors import ResultError
from ropekit.result import load_run, trajectory_from_arrays
from ropekit.trajectory import Trajectory

ROOT = Path(__file__).resolve().parents[2]

SWING = """\
[scene]
name = "swing"
gravity = [0, 0, -9.81]

[materials.rubber]
youngs_modulus = 20e6
poisson_ratio = 0.45
density = 1200

[rods.rope-a]
material = "rubber"
elements = 4
section = { shape = "rectangle", width = 0.01, height = 0.004 }
centerline = { kind = "line", start = [0, 0, 0], end = [0.5, 0, 0], up = [0, 1, 0] }

[[constraints]]
kind = "pin"
rod = "rope-a"
at = "start"

[analysis]
kind = "dynamic"
duration = 0.06
dt = 0.005
fps = 50

[output]
usd = true
mesh = true

[output.bake]
format = "usda"
samples = 2
sides = 6
"""


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    """A run of SWING (3 frames at 50 fps) with its stage, made once."""
    folder = tmp_path_factory.mktemp("swing")
    (folder / "swing.toml").write_text(SWING)
    assert main(["run", str(folder / "swing.toml"), "-o", str(folder / "out"), "--quiet"]) == 0
    return folder / "out"


def points(path, prim, code):
    stage = Usd.Stage.Open(str(path))
    return np.array(stage.GetPrimAtPath(prim).GetAttribute("points").Get(code))


def test_run_bakes_the_stage(run_dir):
    assert sorted(p.name for p in run_dir.iterdir()) == ["result.npz", "run.mcap", "scene.json", "summary.json", "swing.usda"]
    stage = Usd.Stage.Open(str(run_dir / "swing.usda"))
    assert stage.GetTimeCodesPerSecond() == 50.0 and stage.GetEndTimeCode() == 3.0
    for prim in ("/World/rope_a/curve", "/World/rope_a/skinned/tube", "/World/rope_a/tube"):
        assert stage.GetPrimAtPath(prim), prim
    assert UsdGeom.Mesh(stage.GetPrimAtPath("/World/rope_a/tube")).GetPointsAttr().GetTimeSamples() == [0, 1, 2, 3]


def test_bake_again_without_solving(run_dir, tmp_path, monkeypatch):
    """`ropekit bake` rebuilds the model from scene.json and the Trajectory from result.npz, never
    solving (the solvers are replaced by failures): the same options give the same bytes as the
    run's own bake, other options another stage."""

    def no_solve(*args, **kwargs):
        raise AssertionError("ropekit bake must not solve")

    monkeypatch.setattr(ropekit.run, "solve_static", no_solve)
    monkeypatch.setattr(ropekit.run, "solve_dynamic", no_solve)
    again = tmp_path / "swing.usda"
    assert main(["bake", str(run_dir), "-o", str(again), "-q"]) == 0
    assert again.read_bytes() == (run_dir / "swing.usda").read_bytes()

    assert main(["bake", str(run_dir), "--format", "usdc", "--up-axis", "Y", "--no-mesh", "--samples", "1", "-q"]) == 0
    baked = run_dir / "swing.usdc"
    stage = Usd.Stage.Open(str(baked))
    assert UsdGeom.GetStageUpAxis(stage) == "Y" and not stage.GetPrimAtPath("/World/rope_a/tube")
    z = points(run_dir / "swing.usda", "/World/rope_a/curve", 3)[::6]  # the nodes: 2 samples there, 1 here
    y = points(baked, "/World/rope_a/curve", 3)[::3]
    np.testing.assert_allclose(y, z @ np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]]).T, atol=1e-7)
    baked.unlink()

    frame = tmp_path / "frame.glb"
    assert main(["bake", str(run_dir), "--export", str(frame), "--frame", "1", "-q"]) == 0
    assert frame.stat().st_size > 0


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "ropekit", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120)


def test_bake_errors_are_one_line_and_leave_nothing(run_dir, tmp_path, capsys, monkeypatch):
    """Bad input: exit 2, one line naming the folder, file or option, no traceback, no file."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "empty").mkdir()
    broken = tmp_path / "broken"
    broken.mkdir()
    for name in ("scene.json", "summary.json"):
        (broken / name).write_bytes((run_dir / name).read_bytes())
    (broken / "result.npz").write_bytes(b"not a zip file")
    cases = [
        (["bake", "nowhere"], "nowhere: no such folder"),
        (["bake", "empty"], "empty: no result.npz"),
        (["bake", "broken"], "broken/result.npz: not a readable .npz file"),
        (["bake", str(run_dir), "--samples", "0"], "samples must be an integer >= 1, got 0"),
        (["bake", str(run_dir), "-o", "out.abc"], "out.abc: USD files must end in .usda, .usdc or .usdz"),
        (["bake", str(run_dir), "--export", "f.stl"], "f.stl: mesh files must end in .glb, .obj or .ply"),
        (["bake", str(run_dir), "--export", "f.glb", "--frame", "9"], "frame 9 is out of range: the result has 4"),
        (["bake", str(run_dir), "--export", "f.glb", "--format", "usda"], "--export writes a mesh file instead"),
        (["bake", str(run_dir), "--meters-per-unit", "-1", "-o", "x.usdc"], "meters_per_unit must be a positive"),
    ]
    before = sorted(p.name for p in run_dir.iterdir())
    for args, fragment in cases:
        assert main(args) == 2, args
        out, err = capsys.readouterr()
        lines = err.splitlines()
        assert len(lines) == 1 and lines[0].startswith("ropekit: error: ") and fragment in lines[0], (args, lines)
        assert out == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken", "empty"]
    assert sorted(p.name for p in run_dir.iterdir()) == before
    # as a user runs it: the same one line from the installed command, no traceback
    proc = run_cli("bake", "empty", cwd=tmp_path)
    assert proc.returncode == 2 and proc.stderr.startswith("ropekit: error: empty: no result.npz")
    assert len(proc.stderr.splitlines()) == 1 and "Traceback" not in proc.stderr


def test_a_result_that_does_not_match_its_scene(run_dir, tmp_path):
    folder = tmp_path / "other"
    folder.mkdir()
    (folder / "scene.json").write_bytes((run_dir / "scene.json").read_bytes())
    np.savez(folder / "result.npz", time=np.zeros(2), q=np.zeros((2, 7)))
    with pytest.raises(ResultError, match=r"q has shape \(2, 7\), but the scene's model has 35 unknowns"):
        load_run(folder)


def test_run_folder_reads_back(run_dir):
    """The Trajectory read back holds the states and everything result.npz keeps of them."""
    run = load_run(run_dir)
    assert run.scene.name == "swing" and run.summary["status"] == "completed"
    with np.load(run_dir / "result.npz") as saved:
        np.testing.assert_array_equal(run.trajectory.q, saved["q"])
        np.testing.assert_array_equal(run.trajectory.qdot, saved["qdot"])
        np.testing.assert_array_equal(run.trajectory.load_factor, saved["load_factor"])
        np.testing.assert_array_equal(run.trajectory.series["energy/kinetic"], saved["energy/kinetic"])
        fields = run.trajectory.sample("rope-a", frame=2)
        np.testing.assert_array_equal(fields.positions, saved["rope-a/positions"][2])
        np.testing.assert_array_equal(fields.frames, saved["rope-a/frames"][2])
    assert run.extra == {}


def test_result_arrays_reach_trajectory_fields_by_name(run_dir, monkeypatch):
    """Any array named after a Trajectory field is passed to it, whatever fields it has (here a
    `poles` field, as a frame chart stored in the state would add); others are handed back."""

    @dataclasses.dataclass
    class ChartedTrajectory(Trajectory):
        poles: np.ndarray | None = None

    monkeypatch.setattr(ropekit.result, "Trajectory", ChartedTrajectory)
    run = load_run(run_dir)
    with np.load(run_dir / "result.npz") as saved:
        arrays = {key: saved[key] for key in saved.files}
    poles = np.random.default_rng(0).normal(size=(len(arrays["time"]), 4, 3))
    trajectory, extra = trajectory_from_arrays(run.scene.model, {**arrays, "poles": poles, "notes": np.ones(3)},
                                               dynamic=True)
    assert isinstance(trajectory, ChartedTrajectory)
    np.testing.assert_array_equal(trajectory.poles, poles)
    assert list(extra) == ["notes"]


def test_scene_json_is_the_scene(run_dir):
    document = json.loads((run_dir / "scene.json").read_text())
    assert document["rods"]["rope-a"]["elements"] == 4 and document["output"]["bake"]["format"] == "usda"


def test_no_stage_without_usd(tmp_path):
    (tmp_path / "s.toml").write_text(SWING.replace("usd = true", "usd = false"))
    assert main(["run", str(tmp_path / "s.toml"), "-o", str(tmp_path / "out"), "-q"]) == 0
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["result.npz", "run.mcap", "scene.json", "summary.json"]

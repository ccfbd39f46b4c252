"""run_scene for dynamic analyses: summary.json's layout, progress reports, start states and
partial results."""

from __future__ import annotations

import io
import json
import os

import numpy as np
import pytest

from ropekit.errors import ConvergenceError
from ropekit.progress import BatchMeter, RunMeter, duration_text
from ropekit.run import dumps, run_scene
from ropekit.scene import scene_from_dict
from ropekit.solvers.static import solve_static


def swing() -> dict:
    """A short rope pinned at one end, released from rest under gravity: 0.1 s at 50 fps."""
    return {
        "scene": {"name": "swing", "gravity": [0, 0, -9.81]},
        "materials": {"rubber": {"youngs_modulus": 20e6, "poisson_ratio": 0.45, "density": 1200}},
        "rods": {"rope": {
            "material": "rubber", "elements": 4, "section": {"shape": "circle", "diameter": 0.01},
            "centerline": {"kind": "line", "start": [0, 0, 0], "end": [0.5, 0, 0], "up": [0, 1, 0]},
        }},
        "constraints": [{"kind": "pin", "rod": "rope", "at": "start"}],
        "analysis": {"kind": "dynamic", "duration": 0.1, "fps": 50},
        "output": {"probes": [{"rod": "rope", "at": "end"}]},
    }


def run(doc, folder, progress=None):
    trajectory = run_scene(scene_from_dict(doc, source="swing.toml"), folder, progress=progress)
    return trajectory, json.loads((folder / "summary.json").read_text())


def test_summary_of_a_dynamic_run(tmp_path):
    calls = []
    trajectory, summary = run(swing(), tmp_path, progress=lambda t, info: calls.append((t, info)))
    assert summary["analysis"] == "dynamic" and summary["status"] == "completed" and summary["message"] == ""
    assert (summary["time"], summary["duration"], summary["fps"], summary["frames"]) == (0.1, 0.1, 50.0, 6)
    assert summary["result"] == "result.npz" and "load_factor" not in summary
    steps = summary["steps"]
    assert steps["count"] == len(trajectory.steps) > 5  # every step is kept
    assert steps["time"] == [s["time"] for s in trajectory.steps]
    assert steps["dt"] == [s["dt"] for s in trajectory.steps]
    assert steps["iterations"] == [s["iterations"] for s in trajectory.steps]
    assert steps["residual"] == [s["residual"] for s in trajectory.steps]
    assert sorted(summary["energy"]) == ["driver_work", "gravity", "kinetic", "strain"]
    for key, values in summary["energy"].items():
        np.testing.assert_array_equal(values, trajectory.series[f"energy/{key}"])
    assert summary["energy"]["kinetic"][0] == 0.0 and summary["energy"]["kinetic"][-1] > 0
    (probe,) = summary["probes"]
    with np.load(tmp_path / "result.npz") as result:
        np.testing.assert_allclose(result["time"], [0, 0.02, 0.04, 0.06, 0.08, 0.1], atol=1e-15)
        np.testing.assert_allclose(result["rope/positions"][-1, -1], probe["position"])
        assert result["qdot"].shape == result["qddot"].shape == result["q"].shape == (6, 35)
        assert result["energy/strain"].shape == (6,)
    assert probe["position"][2] < -0.01  # it falls
    # one progress report per frame after t = 0, counting the steps
    assert [t for t, _ in calls] == pytest.approx([0.02, 0.04, 0.06, 0.08, 0.1])
    assert [info["frame"] for _, info in calls] == [1, 2, 3, 4, 5]
    assert all(info["frames"] == 5 and info["duration"] == 0.1 for _, info in calls)
    counts = [info["steps"] for _, info in calls]
    assert counts == sorted(counts) and counts[-1] == steps["count"]
    assert "iterations" in calls[-1][1]


def test_summary_json_is_compact(tmp_path):
    doc = swing()
    doc["analysis"]["duration"] = 0.2
    _, summary = run(doc, tmp_path)
    text = (tmp_path / "summary.json").read_text()
    lines = text.splitlines()
    assert len(lines) < 60  # columns, not one line per number
    (dt_line,) = [line for line in lines if line.strip().startswith('"dt": ')]
    assert json.loads(dt_line.split(": ", 1)[1].rstrip(",")) == summary["steps"]["dt"]
    assert os.stat(tmp_path / "result.npz").st_mode & 0o777 == os.stat(tmp_path / "summary.json").st_mode & 0o777


def test_dumps():
    data = {"a": [1, 2.5, None], "b": {"c": [[1, 0], [0, 1]], "d": []}, "e": [{"f": 1}, {"g": [True]}], "h": {}}
    text = dumps(data)
    assert json.loads(text) == data
    assert '"a": [1, 2.5, null]' in text and '"c": [[1, 0], [0, 1]]' in text and '"h": {}' in text
    assert text.startswith("{\n  \"a\"")


def test_start_velocity_translates_a_free_rope(tmp_path):
    doc = swing()
    doc["scene"]["gravity"] = [0, 0, 0]
    doc["constraints"] = []
    doc["analysis"].update(start="velocity", initial_velocity=[0.3, 0, -0.2])
    trajectory, summary = run(doc, tmp_path)
    with np.load(tmp_path / "result.npz") as result:
        positions = result["rope/positions"]
    np.testing.assert_allclose(positions[-1] - positions[0], np.broadcast_to([0.03, 0, -0.02], positions[0].shape),
                               atol=1e-9)
    mass = 1200 * np.pi * 0.005 ** 2 * 0.5
    np.testing.assert_allclose(summary["energy"]["kinetic"], 0.5 * mass * 0.13, rtol=1e-9)


def test_start_static_begins_at_equilibrium(tmp_path):
    doc = swing()
    doc["constraints"] = [{"kind": "clamp", "rod": "rope", "at": "start"}]
    doc["analysis"].update(start="static", load_steps=4)
    scene = scene_from_dict(doc)
    trajectory, summary = run(doc, tmp_path)
    static = solve_static(scene.model, scene.analysis.settings.static)
    np.testing.assert_allclose(trajectory.q[0], static.q[-1], atol=1e-9)
    # released at rest in equilibrium, it stays there
    np.testing.assert_allclose(trajectory.q[-1], static.q[-1], atol=1e-6)
    assert max(summary["energy"]["kinetic"]) < 1e-9


def test_damping_takes_energy_away(tmp_path):
    doc = swing()
    doc["analysis"]["duration"] = 0.3
    _, free = run(doc, tmp_path / "free")
    doc["damping"] = {"alpha": 5.0}
    _, damped = run(doc, tmp_path / "damped")
    assert damped["energy"]["kinetic"][-1] < 0.9 * free["energy"]["kinetic"][-1]


def test_spinning_clamp_and_keyframed_pin(tmp_path):
    doc = swing()
    doc["scene"]["gravity"] = [0, 0, 0]
    doc["constraints"] = [
        {"kind": "clamp", "rod": "rope", "at": "start",
         "motion": {"kind": "spin", "axis": [0, 0, 1], "times": [0, 0.05, 0.1], "omega": [0, 2, 2]}},
    ]
    doc["output"]["probes"].append({"rod": "rope", "at": "start"})
    trajectory, summary = run(doc, tmp_path / "spin")
    hub = summary["probes"][1]
    angle = np.arctan2(hub["frame"][0][1], hub["frame"][0][0])
    assert angle == pytest.approx(trajectory.model.constraints[0].motion.angle(0.1), abs=1e-9)
    assert 0.15 < angle < 0.2  # between the integrals of a linear ramp to 2 rad/s and of a step to it
    assert summary["energy"]["driver_work"][-1] > 0
    doc["constraints"] = [{"kind": "pin", "rod": "rope", "at": "start", "motion": {
        "kind": "keyframes", "times": [0, 0.1], "positions": [[0, 0, 0], [0, 0, 0.01]], "interpolation": "linear"}}]
    _, summary = run(doc, tmp_path / "keys")
    np.testing.assert_allclose(summary["probes"][1]["position"], [0, 0, 0.01], atol=1e-9)


def test_failure_writes_the_frames_so_far(tmp_path):
    doc = swing()
    doc["analysis"].update(max_iterations=1, tolerance=1e-14, dt_min=1e-3)
    with pytest.raises(ConvergenceError, match=r"dynamic run failed at t = 0 s") as info:
        run(doc, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["status"] == "failed" and summary["message"] == str(info.value)
    assert summary["frames"] == 1 and summary["time"] == 0.0 and summary["steps"]["count"] == 0
    assert summary["probes"][0]["position"] == pytest.approx([0.5, 0, 0])
    assert len(summary["energy"]["kinetic"]) == 1
    with np.load(tmp_path / "result.npz") as result:
        assert result["time"].tolist() == [0.0]


class _Stream(io.StringIO):
    def __init__(self, tty: bool) -> None:
        super().__init__()
        self.tty = tty

    def isatty(self) -> bool:
        return self.tty


def _report(meter, frames=20, duration=1.0):
    for k in range(1, frames + 1):
        meter(k * duration / frames, {"duration": duration, "frame": k, "frames": frames, "steps": 3 * k,
                                      "total_iterations": 6 * k})
    meter.close()


def test_progress_meter_lines():
    stream = _Stream(tty=False)
    _report(RunMeter(stream))
    lines = stream.getvalue().splitlines()
    assert len(lines) == 10  # one per tenth of the duration
    assert lines[0].startswith("  t = 0.1 / 1 s, frame 2/20, 6 steps, ") and lines[0].endswith(" left")
    assert lines[-1].startswith("  t = 1 / 1 s, frame 20/20, 60 steps, ")
    assert lines[-1].endswith(" iterations/s, 0.0 s left")


def test_progress_meter_on_a_terminal():
    stream = _Stream(tty=True)
    _report(RunMeter(stream))
    text = stream.getvalue()
    assert text.startswith("\r  [") and text.endswith("\n") and text.count("\n") == 1
    last = text.rsplit("\r", 1)[1]
    assert last.startswith("  [####################] t = 1 / 1 s, frame 20/20, 60 steps, ")


def test_batch_meter_counts_jobs_and_failures():
    stream = _Stream(tty=False)
    meter = BatchMeter(stream)
    meter({"event": "start"})
    for k in range(1, 5):
        meter({"event": "job", "done": k, "to_run": 4, "failed": k // 4, "elapsed": 2.0 * k, "eta": 2.0 * (4 - k)})
    meter.note("  job_0003 failed: why")
    assert stream.getvalue().splitlines() == [
        "  1/4 jobs, 2.0 s elapsed, 6.0 s left", "  2/4 jobs, 4.0 s elapsed, 4.0 s left",
        "  3/4 jobs, 6.0 s elapsed, 2.0 s left", "  4/4 jobs, 1 failed, 8.0 s elapsed, 0.0 s left",
        "  job_0003 failed: why"]


@pytest.mark.parametrize("seconds, text", [(None, "?"), (3.21, "3.2 s"), (42.4, "42 s"), (185, "3 min 05 s"),
                                           (7620, "2 h 07 min")])
def test_duration_text(seconds, text):
    assert duration_text(seconds) == text

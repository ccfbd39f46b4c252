"""Every shipped scene runs through the command line and gives sane, and where known correct,
results. Scenes too slow for the test suite run a shortened copy in-process (SHORTENED)."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ropekit.run import run_scene
from ropekit.scene import scene_from_dict

ROOT = Path(__file__).resolve().parents[2]
SCENES = sorted((ROOT / "assets" / "scenes").glob("*.toml"))

SHORTENED = {"rotor_spinup": 0.5, "demo": 0.5, "groom_head": 1 / 24, "overhand_knot": 0.4}
"""Duration [s] of the copy that the test runs, for scenes whose full run takes too long here
(the 4 s spin-up takes about 30 s of compute, the demo about a minute with its bake and preview;
the copy renders no preview: tests/examples/test_demo.py covers it; the groom's 200 strands take
minutes for the whole second: the copy runs the first frame of 50 of them; the knot takes over a
minute to pull tight, tests/verification/test_knot.py covers it, the copy runs its first 0.4 s)."""


def _tip(summary: dict, at="end") -> np.ndarray:
    return np.array(next(p["position"] for p in summary["probes"] if p["at"] == at))


def _cantilever(summary, result):
    # Bisshopp & Drucker (1945), P L^2 / EI = 3: tip at (0.7456 L, -0.6033 L); L = 1 m
    np.testing.assert_allclose(_tip(summary)[[0, 2]], [0.7456, -0.6033], atol=2e-3)


def _blade(summary, result):
    # Duan, Li & Pai (2013) report a computed tip sag of 12.6 cm
    sag = -_tip(summary)[2]
    assert 0.124 < sag < 0.128, sag


def _rollup(summary, result):
    # the end moment 2 pi EI / L rolls the rod into a circle of radius L / (2 pi): the tip
    # returns to the clamp and the middle lies a diameter away from it
    assert np.linalg.norm(_tip(summary)) < 1e-3
    np.testing.assert_allclose(_tip(summary, 0.5), [0, 1 / math.pi, 0], atol=1e-3)


def _ring(summary, result):
    bottom = _tip(summary, next(p["at"] for p in summary["probes"]))
    assert -0.7 < bottom[2] < -0.5 and abs(bottom[0]) < 1e-6  # sags, and stays symmetric
    positions = result["ring/positions"][-1]
    assert abs(positions[:, 1]).max() < 1e-9  # stays in its plane


def _spring(summary, result):
    drop = 0.04 - _tip(summary)[2]  # 5 turns of pitch 8 mm
    # a close-coiled spring loaded through its axis would drop F 8 D^3 n / (G d^4) = 2.0 mm;
    # loaded at the wire's end the coil also tilts, so allow a wide margin
    assert 0.001 < drop < 0.006, drop


def _cable(summary, result):
    positions = result["cable/positions"]
    assert np.all(positions[-1, :, 2] <= positions[0, :, 2].max() + 1e-9)
    assert positions[-1, :, 2].min() < positions[0, :, 2].min()  # it sags
    np.testing.assert_allclose(_tip(summary), [1.0, 0.0, 0.0], atol=1e-9)  # the pinned end stays


def _energy_balance(summary) -> np.ndarray:
    """kinetic + strain + gravity - driver_work per frame, less its value at t = 0 [J]."""
    e = {k: np.array(v) for k, v in summary["energy"].items()}
    total = e["kinetic"] + e["strain"] + e["gravity"] - e["driver_work"]
    return total - total[0]


def _rotor(summary, result):
    # Duan, Li & Pai (2013) 5.2: the blade of blade_gravity.toml on a hub spun up at 2 pi rad/s^2
    positions = result["blade/positions"]
    assert 0.124 < -positions[0, -1, 2] < 0.128  # the static start: the blade's sag of 12.6 cm
    t = summary["time"]
    angle = 0.5 * 2 * math.pi * t * t
    hub = next(p for p in summary["probes"] if p["at"] == "start")
    np.testing.assert_allclose(hub["position"], [0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(hub["frame"][0], [math.cos(angle), math.sin(angle), 0], atol=1e-6)
    tip = _tip(summary)
    # in-plane the blade is stiff: its tip follows the hub within a fraction of a degree
    assert abs(math.degrees(math.atan2(tip[1], tip[0]) - angle)) < 0.5
    work = summary["energy"]["driver_work"][-1]
    assert work > 0
    assert abs(_energy_balance(summary)).max() < 0.01 * work  # no damping: the hub's work is all kept


def _pendulum(summary, result):
    positions = result["rope/positions"]
    np.testing.assert_allclose(positions[:, 0], 0.0, atol=1e-9)  # the pin holds
    assert abs(positions[..., 1]).max() < 1e-9  # the swing stays in the x-z plane
    assert positions[:, -1, 2].min() < -0.9  # the tip falls by about the rope's length ...
    assert _tip(summary)[0] < -0.5  # ... and swings past the bottom
    segments = np.linalg.norm(np.diff(positions, axis=1), axis=2)
    assert abs(segments / (1.0 / 16) - 1).max() < 0.02  # chords of a nearly inextensible rope
    kinetic = np.array(summary["energy"]["kinetic"])
    assert kinetic.max() > 0.3  # most of the 0.46 J of gravitational energy becomes motion
    assert abs(_energy_balance(summary)).max() < 0.01 * kinetic.max()
    assert abs(np.array(summary["energy"]["driver_work"])).max() < 1e-6  # a pin at rest does no work


def _handle(summary, result):
    handle = next(p for p in summary["probes"] if p["at"] == "start")
    # after the last key (0.4 s) the handle holds its final pose: lifted, end pitched up 30 degrees
    np.testing.assert_allclose(handle["position"], [0.1, 0, 0.15], atol=1e-9)
    np.testing.assert_allclose(handle["frame"][0], [math.cos(math.pi / 6), 0, math.sin(math.pi / 6)], atol=1e-6)
    np.testing.assert_allclose(result["cable/positions"][0, 0], [0, 0, 0], atol=1e-9)
    energy = summary["energy"]
    assert energy["driver_work"][-1] > 0.05  # the handle lifts the cable
    assert energy["gravity"][-1] > energy["gravity"][0]
    assert _energy_balance(summary)[-1] < 1e-6  # damping only takes energy away
    assert abs(result["cable/positions"][..., 1]).max() < 1e-9


def _ring_twist(summary, result):
    # Duan, Li & Pai (2013) 5.1: twisted by 180 degrees the ring folds into three loops of radius
    # R / 3 (R = 0.8 / pi m); the point at theta = pi slides along the diameter to x = R / 3
    radius = 0.8 / math.pi
    np.testing.assert_allclose(_tip(summary), [radius / 3, 0, 0], atol=5e-4 * radius)
    path = summary["path"]
    assert path["load_factor"][-1] == 1.0 and np.all(np.array(path["negative_eigenvalues"]) == 0)
    assert path["critical_points"] == []
    np.testing.assert_allclose(result["time"], path["load_factor"])
    end = path["probes"][0]
    assert len(end["positions"]) == len(path["load_factor"]) == len(result["time"])


def _demo(summary, result):
    # the first half second: the handle follows its keys and sets the hanging rope swinging
    handle = next(p for p in summary["probes"] if p["at"] == "start")
    x, _, z = handle["position"]
    assert -0.75 < x < -0.6 and abs(z - 1.15) < 0.02  # between its keys of 0.4 and 0.8 s
    positions = result["rope/positions"]
    assert positions[..., 2].min() > 0  # nothing reaches the ground yet
    assert np.ptp(positions[:, -1, 0]) > 0.02  # the free end starts to swing
    assert max(summary["contact"]["pairs"]) == 0  # no contact yet


def _groom(summary, result):
    # every strand's root stays on the head (an icosphere within 0.5% of the 0.1 m sphere, centre
    # at z = 1.6 m) while the head starts to turn: 50 strands, none left behind
    roots = np.array([result[f"hair_{i:04d}/positions"][:, 0] for i in range(50)])  # (strands, frames, 3)
    distance = np.linalg.norm(roots - [0.0, 0.0, 1.6], axis=2)
    assert np.all((distance > 0.995 * 0.1) & (distance < 0.1 + 1e-9))
    assert np.ptp(roots[..., 0], axis=1).max() > 1e-5  # the head did turn


def _knot(summary, result):
    # the ends are pulled apart along y and the rope, still loose, stays a trefoil
    spec = importlib.util.spec_from_file_location("knots", ROOT / "tests" / "verification" / "knots.py")
    knots = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(knots)
    positions = result["rope/positions"]
    start, end = positions[:, 0], positions[:, -1]
    assert start[-1, 1] > start[0, 1] + 0.01 and end[-1, 1] < end[0, 1] - 0.01
    assert np.abs(start[:, [0, 2]] - start[0, [0, 2]]).max() < 1e-9  # the pins move along y only
    assert np.abs(end[:, [0, 2]] - end[0, [0, 2]]).max() < 1e-9
    assert knots.knot_determinant(positions[0]) == knots.knot_determinant(positions[-1]) == 3


CHECKS = {
    "overhand_knot": _knot,
    "groom_head": _groom,
    "cantilever_tip_load": _cantilever,
    "blade_gravity": _blade,
    "rollup": _rollup,
    "ring_hanging": _ring,
    "helix_spring": _spring,
    "cable_drape": _cable,
    "rotor_spinup": _rotor,
    "pendulum_rope": _pendulum,
    "handle_keyframes": _handle,
    "ring_twist": _ring_twist,
    "demo": _demo,
}


def test_every_scene_has_a_check():
    assert sorted(CHECKS) == sorted(p.stem for p in SCENES)


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "ropekit", *args], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=300)


@pytest.mark.parametrize("scene", SCENES, ids=[p.stem for p in SCENES])
def test_scene_runs(scene, tmp_path):
    out = tmp_path / "out"
    doc = tomllib.loads(scene.read_text(encoding="utf-8"))
    if scene.stem in SHORTENED:
        proc = _cli("check", str(scene), cwd=tmp_path)  # the full scene through the command line
        assert proc.returncode == 0, proc.stderr
        doc["analysis"]["duration"] = SHORTENED[scene.stem]
        if scene.stem == "groom_head":  # and a quarter of the strands
            doc["grooms"]["hair"]["generate"]["count"] = 50
        doc.setdefault("output", {})["preview"] = False
        run_scene(scene_from_dict(doc, source=str(scene)), out)
    else:
        proc = _cli("run", str(scene), "-o", str(out), "--quiet", cwd=tmp_path)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout == "" and proc.stderr == ""
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed", summary["message"]
    assert summary["scene"] == scene.stem
    assert math.isfinite(summary["wall_seconds"]) and summary["wall_seconds"] > 0  # (speed: scripts/bench/)
    with np.load(out / "result.npz") as npz:
        result = dict(npz)
    for key, value in result.items():
        if key == "contact/min_gap":
            value = value[value != np.inf]  # inf: no pair near contact in that frame
        assert np.all(np.isfinite(value)), key
    analysis = doc.get("analysis", {})
    if analysis.get("kind", "static") == "static":
        assert summary["load_factor"] == pytest.approx(1.0)
        assert all(step["iterations"] <= 25 for step in summary["steps"])
    elif analysis["kind"] == "arclength":
        assert summary["load_factor"] == pytest.approx(analysis.get("target", 1.0))
        assert all(step["iterations"] <= analysis.get("max_iterations", 20) for step in summary["steps"])
    else:
        duration, fps = analysis["duration"], analysis.get("fps", 30)
        frames = math.floor(duration * fps + 1e-9) + 1
        assert summary["frames"] == frames and summary["time"] == pytest.approx((frames - 1) / fps)
        np.testing.assert_allclose(result["time"], np.arange(frames) / fps, rtol=0, atol=1e-12)
        steps = summary["steps"]
        assert steps["count"] == len(steps["time"]) == len(steps["dt"]) == len(steps["iterations"]) > 0
        assert np.all(np.diff(steps["time"]) > 0) and steps["time"][-1] == pytest.approx(summary["time"])
        assert max(steps["iterations"]) <= analysis.get("max_iterations", 12)
        assert all(len(v) == frames for v in summary["energy"].values())
        np.testing.assert_allclose(result["energy/kinetic"], summary["energy"]["kinetic"])
    for probe in summary["probes"]:
        frame = np.array(probe["frame"])
        np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-9)
    CHECKS[scene.stem](summary, result)

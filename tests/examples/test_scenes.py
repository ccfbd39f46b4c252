"""Every shipped scene runs through the command line and gives sane, and where known correct,
results."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = sorted((ROOT / "assets" / "scenes").glob("*.toml"))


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


CHECKS = {
    "cantilever_tip_load": _cantilever,
    "blade_gravity": _blade,
    "rollup": _rollup,
    "ring_hanging": _ring,
    "helix_spring": _spring,
    "cable_drape": _cable,
}


def test_every_scene_has_a_check():
    assert sorted(CHECKS) == sorted(p.stem for p in SCENES)


@pytest.mark.parametrize("scene", SCENES, ids=[p.stem for p in SCENES])
def test_scene_runs(scene, tmp_path):
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-m", "ropekit", "run", str(scene), "-o", str(out), "--quiet"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed", summary["message"]
    assert summary["scene"] == scene.stem
    assert summary["load_factor"] == pytest.approx(1.0)
    assert summary["wall_seconds"] < 30
    assert all(step["iterations"] <= 25 for step in summary["steps"])
    with np.load(out / "result.npz") as npz:
        result = dict(npz)
    for key, value in result.items():
        assert np.all(np.isfinite(value)), key
    for probe in summary["probes"]:
        frame = np.array(probe["frame"])
        np.testing.assert_allclose(frame @ frame.T, np.eye(3), atol=1e-9)
    CHECKS[scene.stem](summary, result)

"""Small solved models for the bake and USD tests, each solved once per test session.

- bent_twisted(): a clamped steel rod under follower end moments that bend it into an arc of
  curvature 2.5 / m and twist it by half a turn (static, 3 load steps);
- pendulum(): the shipped pendulum_rope.toml scene, shortened to 0.1 s (dynamic, 7 frames);
- ring(): a closed nylon ring (curved reference) clamped at its top, sagging under gravity.
"""

from __future__ import annotations

import functools
import math
import tomllib
from pathlib import Path

import ropekit as rk
from ropekit.scene import scene_from_dict

ROOT = Path(__file__).resolve().parents[2]
PENDULUM = ROOT / "assets" / "scenes" / "pendulum_rope.toml"

CURVATURE = 2.5  # [1/m] of bent_twisted()
TWIST = math.pi  # [rad] end-to-end twist of bent_twisted()


@functools.cache
def bent_twisted(elements: int = 8) -> rk.Trajectory:
    steel = rk.Material.from_moduli(200e9, poisson_ratio=0.3, density=7850.0)
    section = rk.circle(0.02)
    rod = rk.Rod("strip", rk.Line([0, 0, 0], [1.0, 0, 0], up=[0, 0, 1]), section, steel, elements)
    ei = steel.youngs_modulus * section.i2
    gj = steel.shear_modulus * section.torsion_constant
    loads = [rk.PointMoment("strip", "end", [gj * TWIST, 0, 0], follower=True),
             rk.PointMoment("strip", "end", [0, 0, ei * CURVATURE], follower=True)]
    model = rk.Model([rod], constraints=[rk.Clamp("strip", "start")], loads=loads)
    return rk.solve_static(model, rk.StaticSettings(load_steps=3))


@functools.cache
def pendulum_scene(duration: float = 0.1):
    doc = tomllib.loads(PENDULUM.read_text(encoding="utf-8"))
    doc["analysis"]["duration"] = duration
    return scene_from_dict(doc, source=str(PENDULUM))


@functools.cache
def pendulum(duration: float = 0.1) -> rk.Trajectory:
    scene = pendulum_scene(duration)
    return rk.solve_dynamic(scene.model, scene.analysis.settings)


@functools.cache
def ring(elements: int = 24) -> rk.Trajectory:
    nylon = rk.Material.from_moduli(3e9, poisson_ratio=0.4, density=1150.0)
    centerline = rk.Circle([0, 0, 0], 0.5, normal=[0, 1, 0], start_direction=[0, 0, 1])
    rod = rk.Rod("ring", centerline, rk.circle(0.01), nylon, elements)
    model = rk.Model([rod], constraints=[rk.Clamp("ring", "start")], gravity=[0, 0, -9.81])
    return rk.solve_static(model, rk.StaticSettings(load_steps=2))

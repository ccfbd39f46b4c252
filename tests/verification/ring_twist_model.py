"""The twisted ring of Duan, Li & Pai (2013), Section 5.1, as the shipped scene defines it, and
the closed form of its tri-fold state (alpha3 = 180 degrees)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import ropekit as rk
from ropekit.scene import load_scene

SCENE = Path(__file__).resolve().parents[2] / "assets" / "scenes" / "ring_twist.toml"
RADIUS = 0.8 / math.pi  # pi R = 800 mm: the half circumference
E, WIDTH, THICKNESS = 127e9, 0.01, 0.01 / 3
EI_WEAK = E * WIDTH * THICKNESS**3 / 12  # bending in the ring's plane, about iy


def scene_model(elements: int | None = None, chart: str = "adaptive", target: float = 1.0):
    """The shipped scene's model (with another element count) and its arc-length settings."""
    scene = load_scene(SCENE)
    model = scene.model
    if elements is not None:
        rod = dataclasses.replace(model.rods[0], elements=elements)
        model = rk.Model([rod], model.constraints, model.loads, model.gravity, model.name)
    settings = dataclasses.replace(scene.analysis.settings, chart=chart, target=target)
    return model, settings


def trifold() -> dict:
    """The state at alpha3 = 180 degrees, derived here: the half ring (length pi R) lies on
    1.5 turns of a circle of radius R / 3 (three coincident loops make the whole ring) through
    the fixed point (R, 0, 0), in the ring's plane, bent about the same (weak) axis at the
    curvature 3 / R. A planar circle of constant curvature carries a constant moment and no
    force: F = 0 and M = EI (3/R - 1/R) about the weak axis, M1 = M3 = 0 (the paper's F1 = F2
    = F3 = M1 = M3 = 0, M2 != 0; iy is the paper's y here). The clamp turned by 180 degrees about
    x reverses the tangent at (R, 0, 0) to -y with the section's iy to -z, so the loop's centre
    is at (2R/3, 0, 0) and the point 1.5 loops on, theta = pi, sits diametrically opposite at
    (R/3, 0, 0): it slid by 4R/3 along the diameter."""
    return {"moment": 2.0 * EI_WEAK / RADIUS, "slide_end": RADIUS / 3.0, "slide": 4.0 * RADIUS / 3.0,
            "loop_radius": RADIUS / 3.0}

"""Random drops of ropes into a walled box with a sphere on its floor (the issue's randomized
drops), checked at every accepted step with geometry computed here, not by the contact code.
Used by test_contact.py (two seeds) and scripts/validation/random_drops.py (fifty)."""

from __future__ import annotations

import time

import numpy as np
from segment_distance import polyline_min_distance

import ropekit as rk
from ropekit.fem.fields import positions
from ropekit.model.colliders import Box, ContactSettings, Plane, Sphere

RUBBER = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
RADIUS = 0.005
SPHERE = Sphere(center=[0.05, 0.0, 0.04], radius=0.04)
PER_ELEMENT = 4
"""Centerline segments per element for the checks: the chords the contact keeps apart (its
default 4 per element). The smooth curve between them may dip by a chord's sagitta, which
is the contact model's approximation, not an interpenetration (at 8 per element the floor
clearance came out 2.4% of the radius below it during an impact)."""


def drop_model(seed: int, ropes: int = 3) -> rk.Model:
    """`ropes` ropes (0.5 m, 10 elements) at random heights, offsets and headings (seeded) above
    a box of four walls with a sphere on its floor, rope-rope contact on."""
    rng = np.random.default_rng(seed)
    rods = []
    for i in range(ropes):
        c = np.array([0.0, 0.0, 0.12 + 0.05 * i]) + np.append(rng.uniform(-0.05, 0.05, 2), 0.0)
        a = rng.uniform(0.0, np.pi)
        d = 0.25 * np.array([np.cos(a), np.sin(a), 0.0])
        rods.append(rk.Rod(f"r{i}", rk.Line(c - d, c + d), rk.circle(2 * RADIUS), RUBBER, 10))
    walls = [Box(center=[x, y, 0.1], size=[0.02, 0.7, 0.2] if x else [0.7, 0.02, 0.2])
             for x, y in ((0.33, 0), (-0.33, 0), (0, 0.33), (0, -0.33))]
    return rk.Model(rods, gravity=[0, 0, -9.81], colliders=[Plane(point=[0, 0, 0]), SPHERE, *walls],
                    contact=ContactSettings(), damping=rk.Damping(alpha=2.0))


def drop(seed: int, ropes: int = 3, duration: float = 0.5) -> dict:
    """Run one drop; at every accepted step the smallest exact distance between the ropes'
    centerlines (segment_distance.py), and their clearances to the sphere and the floor."""
    model = drop_model(seed, ropes)
    points = [model.mesh.rod_points(i, np.linspace(0.0, rod.length, PER_ELEMENT * rod.elements + 1))
              for i, rod in enumerate(model.rods)]
    worst = {"pair": np.inf, "sphere": np.inf, "floor": np.inf}

    def check(state, info):
        lines = [positions(p, state.q) for p in points]
        for i in range(len(lines)):
            for j in range(i + 1, len(lines)):
                worst["pair"] = min(worst["pair"], polyline_min_distance(lines[i], lines[j]))
            worst["sphere"] = min(worst["sphere"], float(np.linalg.norm(lines[i] - SPHERE.center, axis=1).min()
                                                         - SPHERE.radius))
            worst["floor"] = min(worst["floor"], float(lines[i][:, 2].min()))

    wall = time.perf_counter()
    settings = rk.DynamicSettings(duration=duration, fps=20, integrator="generalized_alpha", rho_inf=0.0)
    try:
        traj = rk.solve_dynamic(model, settings, on_step=check)
        status, steps, cut = traj.status, len(traj.steps), traj.failed_steps
    except rk.ConvergenceError as exc:
        status, steps, cut = f"failed: {exc}", len(exc.result.steps), exc.result.failed_steps
    return {"seed": seed, "ropes": ropes, "status": status, "steps": steps, "cut_steps": cut,
            "wall_seconds": round(time.perf_counter() - wall, 2),
            "closest_rope_pair_m": worst["pair"], "sphere_clearance_m": worst["sphere"],
            "floor_clearance_m": worst["floor"]}


def facet_depth(sphere: Sphere) -> float:
    """How far [m] the sphere collider's triangles reach inside the sphere (its vertices lie on
    it): the radius less the nearest face plane's distance from the centre."""
    vertices, faces = sphere.surface(1.0)
    tri = vertices[faces] - sphere.center
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return float(sphere.radius - np.abs(np.einsum("ij,ij->i", normals, tri[:, 0])).min())


def interpenetration_free(result: dict) -> bool:
    """Whether a drop kept the ropes' chords two radii apart and a radius above the floor at
    every step (to 1e-9 m: the barrier is infinite there), and a radius from the sphere less
    the depth of its facets."""
    return (result["closest_rope_pair_m"] >= 2 * RADIUS - 1e-9 and result["floor_clearance_m"] >= RADIUS - 1e-9
            and result["sphere_clearance_m"] >= RADIUS - facet_depth(SPHERE) - 1e-9)

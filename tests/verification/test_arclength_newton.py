"""The arc-length corrector converges quadratically, prescribed rotations and slides included."""

from __future__ import annotations

import math

import numpy as np

import ropekit as rk


def test_corrector_increments_fall_quadratically():
    """A rod clamped at one end and, at the other, clamped to a frame turned by 180 degrees
    about (0, 1, 1) (bending and torsion) while sliding along the rod's axis: the augmented
    Newton iteration of every arc-length step (equilibrium, the moving constraints' lam
    derivatives and the Riks plane) against Newton's theorem.

    SOURCE: Newton's theorem: with an exact Jacobian the update norms satisfy
    |dx_{k+1}| <= C |dx_k|^2.
    TOLERANCE: C <= 500 over every pair of successive updates of every step (measured: below
    200; a Jacobian missing the constraints' lam derivatives converges linearly, the ratio
    growing as 1 / |dx_k| past 1e4); the path reaches the full rotation.
    """
    material = rk.Material.from_moduli(1e7, poisson_ratio=0.3)
    rod = rk.Rod("r", rk.Line([0, 0, 0], [1, 0, 0], up=[0, 0, 1]), rk.circle(0.05), material, 16)
    model = rk.Model([rod], [rk.Clamp("r", "start"),
                             rk.Clamp("r", "end", rotate=rk.Rotate([0, 1, 1], math.pi), slide=[1, 0, 0])])
    path = rk.solve_arclength(model, rk.ArcLengthSettings(initial_step=0.1, max_step=0.2, target_iterations=5))
    worst = 0.0
    for step in path.steps[1:]:
        inc = np.array(step["increments"])
        ratios = inc[1:] / inc[:-1] ** 2
        print(f"lam {step['load_factor']:.3f}: updates " + " ".join(f"{x:.1e}" for x in inc)
              + "  ratios " + " ".join(f"{x:.1e}" for x in ratios))
        worst = max(worst, ratios.max(initial=0.0))
    assert path.status == "completed" and path.time[-1] == 1.0
    assert worst <= 500.0

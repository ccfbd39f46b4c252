"""Arc-length continuation through Euler buckling: the post-buckling path of a pinned column
against the elastica."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

import ropekit as rk

E, L = 1e7, 1.0
SECTION = rk.circle(0.002)  # slender: P / EA at twice the Euler load is 2e-6
EULER = math.pi**2 * E * SECTION.i2 / L**2
PERTURBATION = 1e-5  # lateral mid-span force, in Euler loads


def _column(elements=40):
    """Pinned at the start, the end on rollers along the axis, the roll held; compressed by
    1.6 Euler loads at full load, with a tiny lateral force at mid-span to pick the branch."""
    rod = rk.Rod("c", rk.Line([0, 0, 0], [L, 0, 0], up=[0, 0, 1]), SECTION, rk.Material.from_moduli(E, poisson_ratio=0.3),
                 elements)
    constraints = [rk.Pin("c", "start"), rk.Fix("c", "end", {"v": 0.0, "w": 0.0}), rk.Fix("c", "start", {"phi": 0.0})]
    loads = [rk.PointForce("c", "end", [-1.6 * EULER, 0.0, 0.0]),
             rk.PointForce("c", L / 2, [0.0, PERTURBATION * EULER, 0.0])]
    return rk.Model([rod], constraints, loads)


def _load_from_deflection(delta):
    """P / P_E of the pinned elastica with mid-span deflection delta / L = k / K(k) (rising
    branch, k up to 0.77) under P / P_E = (2 K(k) / pi)^2 (Timoshenko & Gere, Theory of Elastic
    Stability, 2.7; k = sin(theta0 / 2) with theta0 the end slope; scipy's parameter m = k^2)."""
    m = brentq(lambda m: math.sqrt(m) / ellipk(m) - delta, 1e-12, 0.6)
    return (2.0 * ellipk(m) / math.pi) ** 2


def _load_from_shortening(shortening):
    """P / P_E of the pinned elastica whose ends have come 2 (1 - E(k) / K(k)) L closer."""
    m = brentq(lambda m: 2.0 * (1.0 - ellipe(m) / ellipk(m)) - shortening, 1e-12, 0.99)
    return (2.0 * ellipk(m) / math.pi) ** 2


def test_post_buckling_path_follows_the_elastica():
    """Load against mid-span deflection and against end shortening along the arc-length path,
    from the straight column through the (perturbed) bifurcation to 1.6 Euler loads (end slope
    about 75 degrees).

    SOURCE: the elliptic-integral solution of Euler's elastica (pinned-pinned, inextensible).
    TOLERANCE: 0.2% in load at the path's shortening and at its deflection, at every point with
    a deflection beyond 0.05 L (nearer the bifurcation the perturbation's own effect dominates;
    the deflection is used up to 0.35 L, beyond which it hardly grows with the load). The path
    reaches 1.6 Euler loads and stays stable, its lowest tangent eigenvalue dipping below 5% of
    its initial value within 1% of the Euler load (the perfect column's bifurcation).
    """
    model = _column()
    path = rk.solve_arclength(model, rk.ArcLengthSettings(initial_step=0.1, max_step=0.1))
    mid = np.array([path.sample("c", [L / 2], frame=i).positions[0] for i in range(len(path))])
    end = np.array([path.sample("c", [L], frame=i).positions[0] for i in range(len(path))])
    load = 1.6 * path.time
    deflection, shortening = mid[:, 1] / L, 1.0 - end[:, 0] / L
    by_deflection, by_shortening = [], []
    for p, d, u in zip(load, deflection, shortening):
        if d > 0.05:
            by_shortening.append(p / _load_from_shortening(u) - 1.0)
            if d < 0.35:  # beyond, the deflection hardly grows with the load (its maximum is 0.40 L)
                by_deflection.append(p / _load_from_deflection(d) - 1.0)
    print(f"\n{len(path)} points up to delta = {deflection.max():.3f} L; load errors at the deflection "
          + " ".join(f"{x:.1e}" for x in by_deflection) + "; at the shortening "
          + " ".join(f"{x:.1e}" for x in by_shortening))
    assert path.status == "completed" and path.time[-1] == 1.0
    assert len(by_deflection) >= 5 and len(by_shortening) >= 8 and deflection.max() > 0.35
    assert np.abs(by_deflection).max() < 2e-3 and np.abs(by_shortening).max() < 2e-3
    # the imperfect column has no critical point: its lowest tangent eigenvalue dips close to
    # zero at the perfect column's bifurcation and recovers on the stable buckled branch
    lowest = path.series["stability/eigenvalues"][:, 0]
    assert np.all(path.series["stability/negative"] == 0)
    dip = int(np.argmin(lowest))
    print(f"lowest eigenvalue {lowest[0]:.3g} at P = 0, {lowest[dip]:.3g} at P = {load[dip]:.4f} P_E")
    assert lowest[dip] < 0.05 * lowest[0] and abs(load[dip] - 1.0) < 0.01

"""Euler buckling of a pinned column from the lowest tangent eigenvalue along the load path."""

from __future__ import annotations

import math

import pytest
from scipy.optimize import brentq

import ropekit as rk
from ropekit.solvers.modal import tangent_eigenvalues

E = 1e7
L = 1.0


def _lowest_eigenvalue(section, load, elements=20):
    """Lowest eigenvalue of the reduced tangent at the equilibrium under the axial load."""
    model = rk.Model(
        [rk.Rod("c", rk.Line([0, 0, 0], [L, 0, 0], up=[0, 0, 1]), section,
                rk.Material.from_moduli(E, poisson_ratio=0.3), elements)],
        # pinned at the start, the end free to slide axially only, no rigid spin about the axis
        [rk.Pin("c", "start"), rk.Fix("c", "end", {"v": 0.0, "w": 0.0}), rk.Fix("c", "start", {"phi": 0.0})],
        [rk.PointForce("c", "end", [-load, 0.0, 0.0])],
    )
    result = rk.solve_static(model, rk.StaticSettings(load_steps=1))
    return tangent_eigenvalues(model, result.q[-1], 1.0, 3)[0]


@pytest.mark.parametrize("section", [rk.circle(0.01), rk.rectangle(0.02, 0.01)], ids=["circle", "rectangle 2:1"])
def test_lowest_tangent_eigenvalue_crosses_zero_at_the_euler_load(section):
    """Pinned-pinned column under an axial compressive end load: the lowest eigenvalue of the
    tangent at the (straight) equilibrium of each load crosses zero at P = pi^2 EI_min / L^2.

    SOURCE: Euler's closed form for the pinned-pinned column (EI_min: the rectangle buckles
    about its weak axis). The crossing is found with scipy.optimize.brentq.
    TOLERANCE: 0.1% with 20 elements. Stricter, against the closed form of this extensible
    model (the column first shortens by P/EA, so P (1 - P/EA) = pi^2 EI / L^2; the shift is
    6e-5 for the circle, 8e-5 for the rectangle): 1e-5, ten times the discretization error of
    cubic Hermite elements for the first mode, about (pi h / L)^4 / 720 = 8.5e-7.
    """
    ei = E * min(section.i2, section.i3)
    euler = math.pi**2 * ei / L**2
    below, above = _lowest_eigenvalue(section, 0.9 * euler), _lowest_eigenvalue(section, 1.1 * euler)
    assert below > 0 > above
    critical = brentq(lambda p: _lowest_eigenvalue(section, p), 0.9 * euler, 1.1 * euler, xtol=1e-9 * euler)
    print(f"\ncritical load {critical:.6e} N, Euler {euler:.6e} N, ratio {critical / euler:.7f}")
    ea = E * section.area
    extensible = 0.5 * ea * (1.0 - math.sqrt(1.0 - 4.0 * euler / ea))
    print(f"extensible closed form {extensible:.6e} N, ratio {critical / extensible:.8f}")
    assert abs(critical / euler - 1.0) < 1e-3
    assert abs(critical / extensible - 1.0) < 1e-5

"""The tip-loaded cantilever (elastica): elliptic-integral solution, convergence, locking."""

from __future__ import annotations

import numpy as np
import pytest
from convergence import fitted_rate, local_rates, print_table
from references import elastica_tip_load, planar_cantilever
from rigid_states import sample_positions

import ropekit as rk

E = 1e7
L = 1.0


def _tip(section, elements, alpha, load_steps=5, stretch_scale=1.0):
    """Cantilever along x (up z), clamped at s = 0, dead tip load -P z with P = alpha EI2/L^2;
    returns the tip position."""
    ei = E * section.i2
    model = rk.Model(
        [rk.Rod("r", rk.Line([0, 0, 0], [L, 0, 0], up=[0, 0, 1]), section,
                rk.Material.from_moduli(E, poisson_ratio=0.3), elements, stretch_scale=stretch_scale)],
        [rk.Clamp("r", "start")],
        [rk.PointForce("r", "end", [0.0, 0.0, -alpha * ei / L**2])],
    )
    result = rk.solve_static(model, rk.StaticSettings(load_steps=load_steps))
    return sample_positions(model, result.q[-1], [L])[0]


@pytest.mark.parametrize("alpha, v, u", [(1.0, 0.30172, 0.05643), (10.0, 0.81061, 0.55500)])
def test_elliptic_reference_reproduces_published_values(alpha, v, u):
    """The reference itself: elastica_tip_load against the published table and against an
    independent shooting solution of the same (inextensible) problem.

    SOURCE: Mattiasson (1981), Int. J. Numer. Meth. Eng. 17, table of the tip-loaded
    cantilever (v/L, u/L to five digits), and scipy's solve_ivp shooting (references.py).
    TOLERANCE: 6e-6, the table's rounding (5e-6) plus margin; shooting vs elliptic 1e-9.
    """
    ref = elastica_tip_load(alpha)
    assert abs(ref["v"] - v) < 6e-6
    assert abs(ref["u"] - u) < 6e-6
    shot = planar_cantilever(L, 1.0, 1e15, tip_force=(0.0, -alpha))
    assert abs(-shot["z"] - ref["v"]) < 1e-9
    assert abs(shot["x"] - ref["x"]) < 1e-9


@pytest.mark.parametrize("alpha", [1.0, 2.0, 5.0, 10.0])
def test_tip_loaded_cantilever_matches_elliptic_solution(alpha):
    """Tip displacements of the cantilever under a dead tip load, PL^2/EI = 1, 2, 5, 10, with
    20 elements, against the elliptic-integral solution.

    SOURCE: Bisshopp & Drucker (1945) / Mattiasson (1981) closed form in elliptic integrals,
    computed in references.elastica_tip_load from scipy.special (independent of ropekit).
    TOLERANCE: 0.1% of each of the end shortening u and the deflection v (each relative to its
    own value, the stricter reading). The section (solid circle d = L/100) makes extensibility
    negligible: the axial strain is at most P/EA = alpha d^2 / (16 L^2) = 6e-5 at alpha = 10,
    a 0.006% effect, well inside the tolerance.
    """
    tip = _tip(rk.circle(0.01), 20, alpha)
    ref = elastica_tip_load(alpha)
    u, v = L - tip[0], -tip[2]
    err_u, err_v = abs(u - ref["u"] * L) / (ref["u"] * L), abs(v - ref["v"] * L) / (ref["v"] * L)
    print(f"\nalpha = {alpha:g}: u/L = {u:.6f} (ref {ref['u']:.6f}, rel err {err_u:.1e}), "
          f"v/L = {v:.6f} (ref {ref['v']:.6f}, rel err {err_v:.1e}), tip angle {np.degrees(ref['theta0']):.2f} deg")
    assert abs(tip[1]) < 1e-12
    assert err_u < 1e-3
    assert err_v < 1e-3


ELEMENTS = [5, 10, 20, 40, 80]


@pytest.mark.parametrize("alpha", [2.0, 10.0])
def test_elastica_tip_error_converges_at_fourth_order(alpha):
    """Tip-displacement error against elements 5..80 for the elastica.

    SOURCE: the extensible planar elastica of the same section, by shooting with DOP853 at
    rtol 1e-12 (references.planar_cantilever): the exact solution of the continuum model the
    element discretizes, so the error is pure discretization error; with EA -> infinity it
    is the elliptic solution (checked above).
    TOLERANCE: the least-squares log-log rate over all five meshes at least 4 - 0.3 (cubic
    Hermite displacements; the design notes' prototype measured h^4), and the error falling
    at every refinement.
    """
    section = rk.circle(0.01)
    ei, ea = E * section.i2, E * section.area
    ref = planar_cantilever(L, ei, ea, tip_force=(0.0, -alpha * ei / L**2))
    errors = []
    for n in ELEMENTS:
        tip = _tip(section, n, alpha)
        errors.append(np.hypot(tip[0] - ref["x"], tip[2] - ref["z"]) / L)
    print_table(f"elastica alpha = {alpha:g} (L/d = 100): tip error / L", ELEMENTS, {"tip": errors})
    assert fitted_rate(ELEMENTS, errors) >= 4.0 - 0.3
    assert np.all(np.diff(errors) < 0)


def _slender_errors(slenderness, elements, alpha=2.0, stretch_scale=1.0):
    """Tip errors / L of a rectangular cantilever of thickness L/slenderness (width 0.01)."""
    section = rk.rectangle(0.01, L / slenderness)
    ei, ea = E * section.i2, E * section.area * stretch_scale
    ref = planar_cantilever(L, ei, ea, tip_force=(0.0, -alpha * ei / L**2))
    out = []
    for n in elements:
        tip = _tip(section, n, alpha, stretch_scale=stretch_scale)
        out.append(np.hypot(tip[0] - ref["x"], tip[2] - ref["z"]) / L)
    return np.array(out)


def test_slender_elastica_converges_at_fourth_order():
    """At slenderness L/h = 1000 the elastica (alpha = 2) still converges at the element's
    rate, and 20 elements meet the 0.1% accuracy of the elliptic comparison.

    SOURCE: extensible elastica by shooting (references.planar_cantilever), as above.
    TOLERANCE: fitted rate over 5..80 elements at least 4 - 0.3; tip error at 20 elements
    below 1e-3 of the tip displacement (about 0.55 L at alpha = 2).
    """
    errors = _slender_errors(1000.0, ELEMENTS)
    print_table("elastica alpha = 2 at L/h = 1000: tip error / L", ELEMENTS, {"tip": errors})
    assert fitted_rate(ELEMENTS, errors) >= 4.0 - 0.3
    assert errors[2] < 1e-3 * 0.55


@pytest.mark.xfail(strict=True, reason=(
    "membrane locking: at 10 elements the elastica (alpha = 2) tip error grows from 1.1e-6 L "
    "at L/h = 10 to 8.4e-4 L at L/h = 1000 (x740), and the local rate from 5 to 10 elements "
    "drops from 5.3 to 2.3. ropekit/fem/element.py integrates the axial energy EA e^2 of the "
    "cubic-Hermite element with 5 Gauss points (mesh.QUADRATURE_ORDER): the cubic components "
    "cannot bend inextensibly, so the spurious axial strain stiffens slender rods "
    "(DESIGN.md section 2 notes it; an assumed-strain or stabilized axial term is needed; "
    "Rod.stretch_scale relieves it, see test_stretch_scale_relieves_membrane_locking)."))
def test_no_membrane_locking_at_slenderness_1000():
    """Membrane locking: the discretization error of a slender rod must not depend on its
    slenderness. Tip-loaded cantilever (alpha = 2, moderate deflection: tip angle 45 deg) at
    L/h = 10 and 1000, errors against the shooting solution of each (so extensibility is in the
    reference, not in the error).

    SOURCE: extensible elastica by shooting (references.planar_cantilever).
    TOLERANCE (the stated bound): at 10 elements the L/h = 1000 error at most 10 times the
    L/h = 10 error (a locking-free element's bending error is independent of the thickness;
    the factor 10 allows for the different axial stiffness), and the local rate between 5 and
    10 elements at L/h = 1000 within 0.5 of that at L/h = 10 (no deterioration of rate).
    """
    elements = [5, 10, 20]
    stocky, slender = _slender_errors(10.0, elements), _slender_errors(1000.0, elements)
    print_table("locking check, alpha = 2: tip error / L", elements, {"L/h=10": stocky, "L/h=1000": slender})
    print(f"ratio of the 10-element errors (L/h 1000 : 10): {slender[1] / stocky[1]:.0f}")
    assert slender[1] <= 10.0 * stocky[1]
    assert local_rates(elements, slender)[0] >= local_rates(elements, stocky)[0] - 0.5


def test_stretch_scale_relieves_membrane_locking():
    """Rod.stretch_scale s scales EA alone, so the discrete rod's ratio EA / EI, which sets the
    locking, becomes that of a rod sqrt(s) times as slender: at s = 0.01 (the grooms' default) a
    rod of L/h = 1000 has the discretization errors of an unscaled rod of L/h = 100 (to 10%,
    at 5, 10 and 20 elements), more than 10 times smaller at 10 elements than unscaled. It stays
    a thin rod: its exact tip (the extensible elastica with EA / 100) is within 1e-5 L of the
    unscaled one's.

    SOURCE: extensible elastica by shooting (references.planar_cantilever) with each EA.
    TOLERANCE: 10% between the two error series (they differ only through the load's scale);
    1e-5 L between the two exact tips.
    """
    elements = [5, 10, 20]
    unscaled = _slender_errors(1000.0, elements)
    scaled = _slender_errors(1000.0, elements, stretch_scale=0.01)
    like = _slender_errors(100.0, elements)
    print_table("alpha = 2: tip error / L", elements,
                {"L/h=1000": unscaled, "L/h=1000, EA/100": scaled, "L/h=100": like})
    np.testing.assert_allclose(scaled, like, rtol=0.1)
    assert scaled[1] < unscaled[1] / 10.0
    section = rk.rectangle(0.01, L / 1000.0)
    ei, ea = E * section.i2, E * section.area
    exact = planar_cantilever(L, ei, ea, tip_force=(0.0, -2.0 * ei / L**2))
    thinner = planar_cantilever(L, ei, 0.01 * ea, tip_force=(0.0, -2.0 * ei / L**2))
    assert np.hypot(exact["x"] - thinner["x"], exact["z"] - thinner["z"]) < 1e-5 * L

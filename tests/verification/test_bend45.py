"""The 45-degree bend of Bathe & Bolourchi (1979): a curved cantilever loaded out of plane."""

from __future__ import annotations

import math

import numpy as np
import pytest
from convergence import fitted_rate, local_rates, print_table
from references import kirchhoff_rod_tip_force
from rigid_states import sample_positions

import ropekit as rk
from ropekit.model.section import Section

RADIUS = 100.0
ANGLE = math.pi / 4
LOAD = 600.0
MATERIAL = rk.Material.from_moduli(1e7, poisson_ratio=0.0)  # G = 5e6
SQUARE = rk.rectangle(1.0, 1.0)  # Saint-Venant J = 0.1406
# the references' section: A = 1, I = 1/12, J = 1/6 (GJ = EI = 8.333e5, as in Simo & Vu-Quoc
# 1986 and the BeamDyn input of the same problem)
LITERATURE_SQUARE = Section("rectangle", 1.0, 1.0 / 12.0, 1.0 / 12.0, 1.0 / 6.0, 1.0, 1.0)
ELEMENTS = [4, 8, 16, 32]

# published tip positions (x, y, z) for the load 600 (start at the origin, tangent x, arc
# curving towards +y, load along +z); displacements converted to positions with the reference
# tip (100 sin 45, 100 (1 - cos 45), 0) = (70.71, 29.29, 0)
PUBLISHED = {
    "Bathe & Bolourchi 1979": (47.2, 15.9, 53.4),
    "Simo & Vu-Quoc 1986": (47.23, 15.79, 53.37),
    "Wang et al. 2015 (BeamDyn)": (47.0, 15.8, 53.4),
}


def _tip(section, elements):
    arc = rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], RADIUS, ANGLE)
    model = rk.Model([rk.Rod("bend", arc, section, MATERIAL, elements)], [rk.Clamp("bend", "start")],
                     [rk.PointForce("bend", "end", [0.0, 0.0, LOAD])])
    result = rk.solve_static(model, rk.StaticSettings(load_steps=6))
    return sample_positions(model, result.q[-1], [arc.length])[0]


def _reference(section):
    """Independent solution: the 3D extensible Kirchhoff rod of the same section and
    curvature, by shooting on the clamp moment (references.kirchhoff_rod_tip_force)."""
    e, g = MATERIAL.youngs_modulus, MATERIAL.shear_modulus
    stiffness = (e * section.area, g * section.torsion_constant, e * section.i2, e * section.i3)
    return kirchhoff_rod_tip_force(np.eye(3), [0.0, 0.0, 1.0 / RADIUS], RADIUS * ANGLE, stiffness,
                                   [0.0, 0.0, LOAD])["tip"]


@pytest.fixture(scope="module")
def saint_venant_tips():
    return np.array([_tip(SQUARE, n) for n in ELEMENTS])


def test_bend45_converges_at_second_order(saint_venant_tips):
    """The tip position converges as the elements are refined (4, 8, 16, 32).

    SOURCE: (1) successive differences |tip(2n) - tip(n)| (no reference needed); (2) the
    independent shooting solution of the same Euler-Bernoulli rod (Saint-Venant J = 0.1406 of
    the square), DOP853 at rtol 1e-12.
    TOLERANCE: observed rate from the last two successive differences and the fitted rate of
    the error over 8..32 elements at least 2 - 0.3: the element cannot represent rigid
    motions of a curved rod (bending strain error h^2, see test_rigid_motions), and the design
    notes' prototype measured h^2; error at 32 elements below 1e-3 of the tip displacement
    (about 60).
    """
    tips = saint_venant_tips
    ref = _reference(SQUARE)
    diffs = np.linalg.norm(np.diff(tips, axis=0), axis=1)
    errors = np.linalg.norm(tips - ref, axis=1)
    print(f"\n45-degree bend, J = {SQUARE.torsion_constant:.4f}: independent tip {ref}")
    for n, tip in zip(ELEMENTS, tips):
        print(f"{n:>4d} elements: tip {tip}")
    print_table("45-degree bend: tip error against the shooting solution", ELEMENTS, {"|error|": errors})
    rates = local_rates(ELEMENTS[:-1], diffs)
    print("successive differences:", " ".join(f"{d:.3e}" for d in diffs),
          " rates:", " ".join(f"{r:.2f}" for r in rates))
    assert rates[-1] >= 2.0 - 0.3
    assert fitted_rate(ELEMENTS[1:], errors[1:]) >= 2.0 - 0.3
    displacement = np.linalg.norm(ref - [RADIUS * math.sin(ANGLE), RADIUS * (1 - math.cos(ANGLE)), 0.0])
    assert errors[-1] <= 1e-3 * displacement


def test_bend45_against_published_tip_positions():
    """The converged tip position, with the section the published solutions used (J = 1/6),
    against Bathe & Bolourchi (1979), Simo & Vu-Quoc (1986) and BeamDyn (Wang et al. 2015).

    SOURCE: the published tip positions above; the independent shooting solution of the same
    rod (J = 1/6) as a check that 32 elements are converged for this comparison.
    TOLERANCE: 0.3 per component. The published values spread by up to 0.23 (x: 47.0 to
    47.23) and were computed with 5 to 8 elements of other formulations (with shear
    deformation, which here is tiny: EI / (kGA L^2) = 3e-5); our element is Euler-Bernoulli.
    The Saint-Venant J = 0.1406 of the square instead moves the tip by about 0.3 (tip printed
    for information; it is the subject of the test above).
    """
    tip = _tip(LITERATURE_SQUARE, 32)
    ref = _reference(LITERATURE_SQUARE)
    print(f"\n45-degree bend, J = 1/6, 32 elements: tip {tip}; independent shooting {ref}")
    assert np.linalg.norm(tip - ref) < 0.02
    for name, value in PUBLISHED.items():
        diff = tip - np.array(value)
        print(f"  {name:28s} {value}  difference {np.round(diff, 3)}")
        assert np.abs(diff).max() <= 0.3, name

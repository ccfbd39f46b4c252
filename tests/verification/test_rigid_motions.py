"""Rigid motions: no strain, no internal force, and an energy that a superposed rotation keeps.

The states are built directly from their nodal configuration (rigid_states.py): a rigid motion
r = c + Q (R - c) + t of the reference has, at every node, d = T0 ((Q - I)(R - c) + t), the
tangent a = T0 Q ix in reference components (so d' = a - e1 - k x d) and the roll phi that turns
the chart's î2 onto T0 Q iy. None of this uses ropekit's solvers.
"""

from __future__ import annotations

import numpy as np
import pytest
from convergence import fitted_rate, print_table
from rigid_states import (
    nodal_configuration,
    rigid_state,
    rotated_state,
    rotation,
    sample_frames,
    sample_strains,
    state_from_configuration,
)

import ropekit as rk
from ropekit.fem.assembly import Assembler

MATERIAL = rk.Material.from_moduli(1e7, poisson_ratio=0.3, density=0.0)
SECTION = rk.rectangle(0.02, 0.01)
SKEW = rotation(70.0, [1.0, 2.0, 3.0])
TRANSLATION = np.array([0.5, -0.3, 0.8])
CENTER = np.array([0.3, 0.1, -0.2])


def _model(centerline, elements):
    return rk.Model([rk.Rod("r", centerline, SECTION, MATERIAL, elements)])


def _dense(rod, per_element=20):
    """Sample points strictly inside the elements (and the nodes)."""
    return np.linspace(0.0, rod.length, per_element * rod.elements + 1)


@pytest.mark.parametrize(
    "label, Q, t",
    [
        ("translation", np.eye(3), TRANSLATION),
        ("70 deg about (1,2,3) + translation", SKEW, TRANSLATION),
        ("135 deg about (-1,0.5,2)", rotation(135.0, [-1.0, 0.5, 2.0]), np.zeros(3)),
    ],
)
def test_straight_rod_rigid_motion_is_strain_and_force_free(label, Q, t):
    """A finite rigid motion of a straight rod has zero strain and zero internal force.

    SOURCE: closed form; a rigid motion leaves every strain of Eq. 5-6 at its reference value
    (e = 0, rho = k = 0), and for a straight reference the element represents the motion
    exactly (linear components, constant tangent, constant chart offset of phi).
    TOLERANCE: strains (curvatures times L) below 1e-9, and the nodal internal force below
    1e-9 EA (EA times a strain is the scale of the internal force; EA is the largest of the
    four stiffnesses): round-off of O(1) numbers is 1e-16, so 1e-9 leaves room for the
    sqrt and arctan2 of the construction but would catch any genuine O(h) or O(angle) defect.
    """
    line = rk.Line([0.2, -0.1, 0.3], [1.2, 0.5, 0.1], up=[0.0, 0.0, 1.0])
    model = _model(line, 8)
    rod = model.rods[0]
    q = rigid_state(model, Q, t, center=CENTER)
    s = _dense(rod)
    # the chart is regular: the moved tangent stays away from the pole
    frames = sample_frames(model, q, s)
    assert np.max(np.abs(frames[:, 0] @ line.evaluate([0.0]).frames[0, 2])) < 0.99
    np.testing.assert_allclose(frames, line.evaluate(s).frames @ Q.T, atol=1e-12)  # rows Q ix, Q iy, Q iz
    strains = sample_strains(model, q, s)
    strains[:, 1:] *= rod.length
    ea = MATERIAL.youngs_modulus * SECTION.area
    force = Assembler(model.mesh).force(q)
    print(f"\n{label}: max |strain| = {np.abs(strains).max():.2e}, max |f| / EA = {np.abs(force).max() / ea:.2e}")
    assert np.abs(strains).max() < 1e-9
    assert np.abs(force).max() < 1e-9 * ea


def _deformed_state(model):
    """A smooth, large, fully 3D deformed configuration (bent, twisted, stretched by 2%)."""
    rod = model.rods[0]
    s = rod.node_s / rod.length
    th = 1.5 * s
    r = 1.02 * np.stack([np.sin(th) / 1.5, 0.3 * (1.0 - np.cos(th)), 0.2 * s**2], axis=1)
    rp = 1.02 * np.stack([np.cos(th), 0.45 * np.sin(th), 0.4 * s], axis=1)
    i2 = np.stack([-np.sin(th), np.cos(th), np.sin(2.0 * s)], axis=1)
    return state_from_configuration(model, r, rp, i2)


def test_energy_unchanged_by_rotation_about_the_pole_axis():
    """The strain energy of a deformed state is unchanged by a superposed rigid rotation about
    the chart's pole axis (here global z = the reference iz), plus a translation.

    SOURCE: objectivity of the strain energy (Eq. 13) under rigid motions. Rotating about the
    pole leaves the chart offset of phi constant along the rod, so the rotated configuration is
    represented exactly by the element and the discrete energy must be invariant.
    TOLERANCE: 1e-12 relative; the energy is a sum of O(1e2) positive terms, round-off 1e-15.
    """
    model = _model(rk.Line([0, 0, 0], [1, 0, 0], up=[0, 0, 1]), 8)
    assembler = Assembler(model.mesh)
    q = _deformed_state(model)
    e0 = assembler.energy(q)
    for angle in (70.0, -150.0):
        q_rot = rotated_state(model, q, rotation(angle, [0, 0, 1]), CENTER)
        r, rp, i2 = nodal_configuration(model, q_rot)
        q_rot = state_from_configuration(model, r + TRANSLATION, rp, i2)
        change = abs(assembler.energy(q_rot) - e0) / e0
        print(f"\nrotation {angle} deg about z: energy {e0:.6e} J, relative change {change:.1e}")
        assert change < 1e-12


def test_energy_change_under_skew_rotation_vanishes_as_h_squared():
    """Superposing a 70-degree rotation about a skew axis on a deformed state changes the
    discrete strain energy only by a discretization error that vanishes as h^2.

    SOURCE: objectivity of Eq. 13 (exact in the continuum). Discretely, the nodal frames are
    rotated exactly, but the chart offset of phi between the two states varies along the rod
    and phi is interpolated linearly, so inside elements the frame differs by O(h^2) and the
    twist rate by a zero-mean O(h) term; the energy change is O(h^2).
    TOLERANCE: the fitted log-log rate over 4..64 elements must be at least 2 - 0.3, and the
    change at 64 elements below 1e-6 relative (a tenth of the h^2 trend's value at 8 elements).
    """
    elements = [4, 8, 16, 32, 64]
    changes = []
    for n in elements:
        model = _model(rk.Line([0, 0, 0], [1, 0, 0], up=[0, 0, 1]), n)
        assembler = Assembler(model.mesh)
        q = _deformed_state(model)
        e0 = assembler.energy(q)
        changes.append(abs(assembler.energy(rotated_state(model, q, SKEW, CENTER)) - e0) / e0)
    print_table("energy change under a 70-degree skew rotation (relative)", elements, {"|dE|/E": changes})
    assert fitted_rate(elements, changes) >= 2.0 - 0.3
    assert changes[-1] < 1e-6


CURVED = {
    "arc": (rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 1.0, np.pi / 2), 1.0),
    "ring": (rk.Circle([0, 0, 0], 1.0, [0, 0, 1], [1, 0, 0]), 1.0),
    "helix": (rk.Helix([0, 0, 0], [0, 0, 1], 0.5, 0.4, 1.0), 0.5),
}


@pytest.mark.parametrize("name", list(CURVED))
def test_curved_rod_spurious_strain_under_rigid_motion_vanishes_at_expected_rates(name):
    """For curved references the element (cubic components, linear phi) cannot represent a
    rigid motion exactly; the spurious strain of a 70-degree skew rotation plus translation
    must vanish with the element size at the rates of the interpolation.

    SOURCE: closed form (a rigid motion has zero strain) and interpolation theory: the cubic
    Hermite interpolation of the (non-polynomial) components of a rigid motion of a curved rod
    is O(h^4) in d, O(h^3) in d' and O(h^2) in d'', so e = |a| - 1 (a = e1 + d' + k x d) is
    O(h^3), the bending strains rho2, rho3 (from a') O(h^2), and the twist rho1 O(h) (phi is
    linear while the chart offset of the rotated frame varies along the rod).
    TOLERANCE: fitted log-log rates over 8..64 elements at least expected - 0.3.
    """
    centerline, radius = CURVED[name]
    elements = [8, 16, 32, 64]
    columns = {"e": [], "rho1*R": [], "rho2,3*R": []}
    for n in elements:
        model = _model(centerline, n)
        rod = model.rods[0]
        q = rigid_state(model, SKEW, TRANSLATION, center=CENTER)
        strain = np.abs(sample_strains(model, q, _dense(rod)[:-1] + 0.5 * rod.length / (20 * n)))
        columns["e"].append(strain[:, 0].max())
        columns["rho1*R"].append(radius * strain[:, 1].max())
        columns["rho2,3*R"].append(radius * strain[:, 2:4].max())
    print_table(f"spurious strain of a rigid motion, {name}", elements, columns)
    for key, expected in (("e", 3.0), ("rho2,3*R", 2.0), ("rho1*R", 1.0)):
        rate = fitted_rate(elements, columns[key])
        assert rate >= expected - 0.3, f"{key}: observed rate {rate:.2f}, expected {expected}"

"""Rods whose rest shape is straight (Rod.rest_shape = "straight"): laid along a curve, they
start bent against their stiffness and, left alone, straighten."""

from __future__ import annotations

import numpy as np
import pytest

import ropekit as rk
from ropekit.fem.assembly import Assembler
from ropekit.fem.fields import FieldSampler

RUBBER = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
SECTION = rk.circle(0.01)
EI = RUBBER.youngs_modulus * SECTION.i3
R = 0.2


def _quarter(elements: int) -> rk.Model:
    arc = rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], R, np.pi / 2)
    rod = rk.Rod("rope", arc, SECTION, RUBBER, elements, rest_shape="straight")
    return rk.Model([rod], [rk.Clamp("rope", "start")])


def test_a_straight_rope_laid_on_an_arc_starts_with_its_bending_energy_and_moment():
    """SOURCE: closed form. A straight rod bent to the radius R stores EI L / (2 R^2) and
    carries the bending moment EI / R about the arc's normal, everywhere along it.
    TOLERANCE: 1e-12 relative (at the laid shape the strains are the arc's curvature exactly,
    and the integrand is constant, which Gauss quadrature integrates exactly)."""
    model = _quarter(8)
    q = model.mesh.rest_state
    length = np.pi / 2 * R
    energy = Assembler(model.mesh).energy(q)
    fields = FieldSampler(model).fields(0, np.linspace(0.0, length, 9), q)
    assert energy == pytest.approx(EI * length / (2 * R**2), rel=1e-12)
    np.testing.assert_allclose(fields.moments[:, 2], EI / R, rtol=1e-12)
    np.testing.assert_allclose(fields.moments[:, :2], 0.0, atol=1e-12 * EI / R)


def test_a_rope_laid_on_an_arc_straightens_along_its_clamp_at_fourth_order():
    """A quarter circle of rope (R = 0.2 m), stress-free straight, clamped at its start and
    otherwise free, solved statically.

    SOURCE: closed form. Without loads the equilibrium is the stress-free shape: the straight
    line of the rod's length along the clamp's tangent, so the tip goes to (L, 0, 0).
    TOLERANCE: the tip's distance from there falls at least as h^3.5 from 2 to 16 elements
    (cubic Hermite positions: h^4 expected; measured rates 3.8, 4.6, 4.7) and is below 1e-5 L
    at 16 elements; the solve converges in one load step."""
    length = np.pi / 2 * R
    errors = []
    for elements in (2, 4, 8, 16):
        result = rk.solve_static(_quarter(elements), rk.StaticSettings(load_steps=1, max_iterations=50))
        assert result.status == "completed"
        tip = result.sample("rope", [length], frame=-1).positions[0]
        errors.append(float(np.linalg.norm(tip - [length, 0.0, 0.0])))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"\ntip errors {errors} m, rates {rates}")
    assert np.all(rates >= 3.5)
    assert errors[-1] < 1e-5 * length


def test_a_ring_of_straight_rope_stays_a_circle_under_its_uniform_moment():
    """A closed ring of rope (radius R) that is stress-free straight: a hoop under prestress.

    SOURCE: the circle is the shape of least bending energy of a closed curve of given length
    (Fenchel), so the ring is in equilibrium as laid, with the uniform moment EI / R.
    TOLERANCE: the static solve moves no node by more than 1e-9 R, and the moment is EI / R to
    1e-9 relative."""
    ring = rk.Rod("ring", rk.Circle([0, 0, 0], R, [0, 0, 1], [1, 0, 0]), SECTION, RUBBER, 12, rest_shape="straight")
    hold = rk.Fix("ring", 0.0, {"u": 0.0, "v": 0.0, "w": 0.0, "dv": 0.0, "dw": 0.0, "phi": 0.0})
    model = rk.Model([ring], [hold])
    result = rk.solve_static(model, rk.StaticSettings(load_steps=1))
    s = np.linspace(0.0, ring.length, 25)[:-1]
    before = result.sample("ring", s, frame=0).positions
    after = result.sample("ring", s, frame=-1).positions
    moments = FieldSampler(model).fields(0, s, result.q[-1]).moments
    assert result.status == "completed"
    assert np.abs(after - before).max() < 1e-9 * R
    np.testing.assert_allclose(np.linalg.norm(moments, axis=1), EI / R, rtol=1e-9)


def test_the_rest_shape_is_checked():
    with pytest.raises(rk.ModelError, match="rest_shape must be one of"):
        rk.Rod("rope", rk.Line([0, 0, 0], [1, 0, 0]), SECTION, RUBBER, 4, rest_shape="bent")
    # the solvers that start from a stress-free reference refuse a rod laid bent
    with pytest.raises(rk.ModelError, match="arc-length continuation starts from the unloaded reference"):
        rk.solve_arclength(_quarter(4))
    with pytest.raises(rk.ModelError, match="shooting integrates from the rod's reference curvatures"):
        rk.solve_shooting(_quarter(4))

"""Section properties against closed forms and published tables."""

from __future__ import annotations

import math

import pytest

import ropekit as rk
from ropekit.errors import ModelError


def test_circle_closed_forms():
    """SOURCE: A = pi d^2/4, I = pi d^4/64 about both axes, J = pi d^4/32 (Saint-Venant: the
    polar moment for a circle). TOLERANCE: 1e-14 relative (same formulas, round-off only)."""
    d = 0.013
    sec = rk.circle(d)
    assert sec.area == pytest.approx(math.pi * d**2 / 4, rel=1e-14)
    assert sec.i2 == pytest.approx(math.pi * d**4 / 64, rel=1e-14)
    assert sec.i3 == pytest.approx(math.pi * d**4 / 64, rel=1e-14)
    assert sec.torsion_constant == pytest.approx(math.pi * d**4 / 32, rel=1e-14)
    assert sec.radius == pytest.approx(d / 2)


def test_tube_closed_forms():
    """SOURCE: hollow circle, A = pi (D^2 - d^2)/4, I = pi (D^4 - d^4)/64,
    J = pi (D^4 - d^4)/32 (thick-walled tube, Saint-Venant). TOLERANCE: 1e-14 relative."""
    outer, inner = 0.02, 0.015
    sec = rk.tube(outer, inner)
    assert sec.area == pytest.approx(math.pi * (outer**2 - inner**2) / 4, rel=1e-14)
    assert sec.i2 == pytest.approx(math.pi * (outer**4 - inner**4) / 64, rel=1e-14)
    assert sec.i3 == pytest.approx(sec.i2, rel=1e-14)
    assert sec.torsion_constant == pytest.approx(math.pi * (outer**4 - inner**4) / 32, rel=1e-14)
    # inner diameter zero is the solid circle
    solid, circle = rk.tube(outer, 0.0), rk.circle(outer)
    for key in ("area", "i2", "i3", "torsion_constant"):
        assert getattr(solid, key) == pytest.approx(getattr(circle, key), rel=1e-14)


def test_ellipse_closed_forms():
    """SOURCE: ellipse with semi-axes a (along iy) and b (along iz): A = pi a b,
    I2 = int z^2 dA = pi a b^3/4, I3 = int y^2 dA = pi a^3 b/4, J = pi a^3 b^3/(a^2 + b^2)
    (Timoshenko & Goodier, Theory of Elasticity, torsion of an elliptic bar).
    TOLERANCE: 1e-14 relative."""
    width, height = 0.03, 0.01
    a, b = width / 2, height / 2
    sec = rk.ellipse(width, height)
    assert sec.area == pytest.approx(math.pi * a * b, rel=1e-14)
    assert sec.i2 == pytest.approx(math.pi * a * b**3 / 4, rel=1e-14)
    assert sec.i3 == pytest.approx(math.pi * a**3 * b / 4, rel=1e-14)
    assert sec.torsion_constant == pytest.approx(math.pi * a**3 * b**3 / (a * a + b * b), rel=1e-14)
    # a circle is the equal-axes ellipse
    assert rk.ellipse(0.02, 0.02).torsion_constant == pytest.approx(rk.circle(0.02).torsion_constant, rel=1e-14)


def test_rectangle_area_and_bending_moments():
    """SOURCE: A = b h, I2 = int z^2 dA = b h^3/12 (height h along iz), I3 = h b^3/12.
    TOLERANCE: 1e-14 relative."""
    width, height = 0.0508, 0.00045
    sec = rk.rectangle(width, height)
    assert sec.area == pytest.approx(width * height, rel=1e-14)
    assert sec.i2 == pytest.approx(width * height**3 / 12, rel=1e-14)
    assert sec.i3 == pytest.approx(height * width**3 / 12, rel=1e-14)


# Timoshenko & Goodier, Theory of Elasticity (3rd ed., Sec. 109, table): J = k1 a b^3 for a
# rectangle of sides a >= b, tabulated to three digits.
TIMOSHENKO_GOODIER_K1 = {1.0: 0.141, 1.5: 0.196, 2.0: 0.229, 2.5: 0.249, 3.0: 0.263, 4.0: 0.281,
                         5.0: 0.291, 10.0: 0.312}


@pytest.mark.parametrize("ratio", list(TIMOSHENKO_GOODIER_K1))
def test_rectangle_torsion_constant_against_timoshenko_goodier_table(ratio):
    """SOURCE: Timoshenko & Goodier's table of k1 (J = k1 a b^3).
    TOLERANCE: half a unit of the table's last digit (5e-4 absolute in k1), plus 1e-4 for
    the rounding of the table's own entries (e.g. 0.1406 is printed 0.141)."""
    b = 0.01
    sec = rk.rectangle(ratio * b, b)
    k1 = sec.torsion_constant / (ratio * b * b**3)
    assert abs(k1 - TIMOSHENKO_GOODIER_K1[ratio]) <= 6e-4
    # the section's orientation does not matter
    assert rk.rectangle(b, ratio * b).torsion_constant == pytest.approx(sec.torsion_constant, rel=1e-14)


def test_square_torsion_constant():
    """SOURCE: J = 0.1406 a^4 for a square (Roark's Formulas for Stress and Strain, Table 10.1;
    Timoshenko & Goodier print 0.141). TOLERANCE: 5e-5 a^4 (the four-digit rounding)."""
    a = 0.02
    assert abs(rk.rectangle(a, a).torsion_constant / a**4 - 0.1406) <= 5e-5


@pytest.mark.parametrize("ratio", [10.0, 30.0, 100.0])
def test_thin_strip_limit_of_the_rectangle(ratio):
    """SOURCE: the thin-strip asymptote J = (b h^3 / 3)(1 - 0.630 h / b) (Timoshenko &
    Goodier), whose coefficient is 192 / pi^5 * sum_{n odd} n^-5 = 0.63025; the neglected
    terms are O(exp(-pi b / h)) and 0.052 (h/b)^5.
    TOLERANCE: 1e-5 relative plus the coefficient's rounding (0.00025 h/b): below 5e-5 for
    b/h >= 10, while dropping the 0.630 term would be an error of 6.3e-2 h/b."""
    h = 0.001
    b = ratio * h
    j = rk.rectangle(b, h).torsion_constant
    asymptote = b * h**3 / 3 * (1 - 0.630 * h / b)
    assert abs(j - asymptote) / asymptote <= 1e-5 + 2.5e-4 * h / b


@pytest.mark.parametrize("factory, args", [(rk.circle, (0.0,)), (rk.circle, (-1.0,)),
                                           (rk.rectangle, (0.01, 0.0)), (rk.ellipse, (float("nan"), 0.01)),
                                           (rk.tube, (0.01, 0.01)), (rk.tube, (0.01, -0.001))])
def test_invalid_dimensions_are_rejected(factory, args):
    with pytest.raises(ModelError):
        factory(*args)

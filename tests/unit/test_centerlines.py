"""Reference centerlines: frames, tangents, curvatures (Eq. 1-2), closure and section roll.

Derivatives are checked by central differences of `evaluate` itself (independent of the
curvatures it reports), and curvature/torsion against the closed forms of each curve.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import ropekit as rk
from ropekit.errors import ModelError

CENTERLINES = {
    "line": rk.Line([0.2, -0.1, 0.3], [1.2, 0.5, 0.1], up=[0.0, 0.3, 1.0]),
    "arc": rk.Arc([0.1, 0.2, 0.3], [1.0, 1.0, 0.0], [1.0, -1.0, 0.5], 0.7, 2.0),
    "circle": rk.Circle([0.0, 0.5, 0.0], 0.8, [0.0, 1.0, 1.0], [1.0, 0.0, 0.0]),
    "helix": rk.Helix([0.0, 0.0, 0.0], [0.2, 0.1, 1.0], 0.5, 0.4, 1.5),
    "left helix": rk.Helix([0.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.3, -0.2, 1.0),
    "curve": rk.Curve([[0, 0, 0], [0.3, 0.1, 0.05], [0.6, 0.3, 0.0], [0.9, 0.2, -0.1], [1.2, 0.0, 0.0]]),
    "closed curve": rk.Curve([[1, 0, 0], [0, 1, 0.1], [-1, 0, 0], [0, -1, -0.1]], is_closed=True),
    "rolled arc": rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 1.0, 1.5, section_roll=0.6),
    "rolled helix": rk.Helix([0, 0, 0], [0, 0, 1], 0.5, 0.4, 1.0, section_roll=-1.1),
}

# finite-difference steps and tolerances: analytic curves are smooth to round-off (central
# differences with step 1e-5 L are accurate to ~1e-10); the spline curve's frame and its own
# finite-difference curvature are accurate to ~1e-6 of 1/L
TOL = {"curve": 1e-5, "closed curve": 1e-5}


def _interior(c):
    """Generic interior arc lengths (away from the knots of the spline curves, where the
    curvature rate of a cubic spline jumps and a central difference straddling one is only
    first-order accurate)."""
    return np.array([0.07, 0.19, 0.33, 0.41, 0.57, 0.63, 0.78, 0.86, 0.93]) * c.length


@pytest.mark.parametrize("name", list(CENTERLINES))
def test_frames_are_orthonormal_and_right_handed(name):
    """SOURCE: definition of the frame (ix, iy, iz), T0 orthogonal with det +1.
    TOLERANCE: 1e-12 (round-off)."""
    c = CENTERLINES[name]
    t0 = c.evaluate(np.linspace(0.0, c.length, 41)).frames
    np.testing.assert_allclose(t0 @ t0.transpose(0, 2, 1), np.broadcast_to(np.eye(3), t0.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(t0), 1.0, atol=1e-12)


@pytest.mark.parametrize("name", list(CENTERLINES))
def test_tangent_is_the_arc_length_derivative(name):
    """dR/ds = ix: the parameter is arc length. SOURCE: central differences of positions.
    TOLERANCE: 1e-8 for analytic curves (FD truncation ~(h kappa)^2 ~ 1e-10); 1e-5 for the
    spline curves, whose arc-length table is integrated to ~1e-12, so only the inversion
    s -> t limits the accuracy."""
    c = CENTERLINES[name]
    h = 1e-5 * c.length
    s = _interior(c)
    d = (c.evaluate(s + h).positions - c.evaluate(s - h).positions) / (2 * h)
    np.testing.assert_allclose(d, c.evaluate(s).frames[:, 0], atol=TOL.get(name, 1e-8))


@pytest.mark.parametrize("name", list(CENTERLINES))
def test_frame_derivative_is_k0_times_frame(name):
    """d/ds {ix, iy, iz} = K0 {ix, iy, iz} with K0 = [[0, k3, -k2], [-k3, 0, k1], [k2, -k1, 0]]
    (Eq. 2a) for the reported k, and dk/ds is the derivative of the reported k.
    SOURCE: central differences of the frames and of k. TOLERANCE: 1e-8 / L (analytic), TOL
    for the spline curves (their k is itself a finite difference)."""
    c = CENTERLINES[name]
    h = 1e-5 * c.length
    s = _interior(c)
    pts = c.evaluate(s)
    d = (c.evaluate(s + h).frames - c.evaluate(s - h).frames) / (2 * h)
    k1, k2, k3 = pts.curvatures.T
    zero = np.zeros_like(k1)
    k0 = np.stack([np.stack([zero, k3, -k2], -1), np.stack([-k3, zero, k1], -1), np.stack([k2, -k1, zero], -1)], -2)
    tol = TOL.get(name, 1e-8) / c.length
    np.testing.assert_allclose(d, k0 @ pts.frames, atol=tol * max(1.0, np.abs(pts.curvatures).max() * c.length))
    if name not in TOL:
        hk = 1e-4 * c.length
        dk = (c.evaluate(s + hk).curvatures - c.evaluate(s - hk).curvatures) / (2 * hk)
        np.testing.assert_allclose(pts.curvature_rates, dk, atol=1e-8 / c.length**2)


def test_line_geometry():
    """SOURCE: closed form; ix = (end - start)/L, iz = up made normal to ix, k = 0."""
    c = CENTERLINES["line"]
    start, end, up = np.array([0.2, -0.1, 0.3]), np.array([1.2, 0.5, 0.1]), np.array([0.0, 0.3, 1.0])
    ix = (end - start) / np.linalg.norm(end - start)
    iz = up - (up @ ix) * ix
    iz /= np.linalg.norm(iz)
    pts = c.evaluate([0.0, c.length])
    assert c.length == pytest.approx(np.linalg.norm(end - start), rel=1e-14)
    np.testing.assert_allclose(pts.positions, [start, end], atol=1e-14)
    np.testing.assert_allclose(pts.frames[0], [ix, np.cross(iz, ix), iz], atol=1e-14)
    np.testing.assert_allclose(pts.curvatures, 0.0, atol=0)


def test_arc_geometry():
    """SOURCE: closed form; an arc of radius r through angle theta has length r theta,
    bending curvature k3 = 1/r about its normal (iz), no twist, and its end at
    start + r (sin(theta) t + (1 - cos(theta)) (n x t)). TOLERANCE: 1e-13 (round-off)."""
    c = CENTERLINES["arc"]
    t = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    n = np.array([1.0, -1.0, 0.5]) / np.linalg.norm([1.0, -1.0, 0.5])
    r, theta = 0.7, 2.0
    assert c.length == pytest.approx(r * theta, rel=1e-14)
    pts = c.evaluate(np.linspace(0.0, c.length, 7))
    np.testing.assert_allclose(pts.curvatures, np.tile([0.0, 0.0, 1 / r], (7, 1)), atol=1e-13)
    np.testing.assert_allclose(pts.frames[:, 2], np.tile(n, (7, 1)), atol=1e-13)
    end = np.array([0.1, 0.2, 0.3]) + r * (math.sin(theta) * t + (1 - math.cos(theta)) * np.cross(n, t))
    np.testing.assert_allclose(pts.positions[-1], end, atol=1e-13)
    # all points at distance r from the center
    center = np.array([0.1, 0.2, 0.3]) + r * np.cross(n, t)
    np.testing.assert_allclose(np.linalg.norm(pts.positions - center, axis=1), r, atol=1e-13)


def test_closed_circle_is_periodic():
    """SOURCE: closed form; a closed circle of radius r has length 2 pi r, k3 = 1/r, and its
    positions, frames and curvatures at s and s + L coincide. TOLERANCE: 1e-12."""
    c = CENTERLINES["circle"]
    r = 0.8
    assert c.closed
    assert c.length == pytest.approx(2 * math.pi * r, rel=1e-14)
    s = np.linspace(0.0, c.length, 5)
    a, b = c.evaluate(s), c.evaluate(s + c.length)
    for x, y in zip(a, b):
        np.testing.assert_allclose(x, y, atol=1e-12)
    np.testing.assert_allclose(a.positions[0], a.positions[-1], atol=1e-12)
    np.testing.assert_allclose(a.frames[0], a.frames[-1], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(a.positions - [0.0, 0.5, 0.0], axis=1), r, atol=1e-13)
    np.testing.assert_allclose(a.curvatures, np.tile([0.0, 0.0, 1 / r], (5, 1)), atol=1e-13)
    rod = rk.Rod("ring", c, rk.circle(0.01), rk.Material.from_moduli(1e9, poisson_ratio=0.3), 6)
    assert rod.node_count == 6


@pytest.mark.parametrize("name, radius, pitch", [("helix", 0.5, 0.4), ("left helix", 0.3, -0.2)])
def test_helix_curvature_and_torsion(name, radius, pitch):
    """SOURCE: closed form; a helix of radius r and pitch 2 pi c has curvature r/(r^2 + c^2)
    and torsion c/(r^2 + c^2) (negative for a left-handed helix); its Frenet frame has the
    principal normal iy pointing to the axis, so k = (torsion, 0, curvature). The torsion is
    also measured independently as -(d iz/ds) . iy (Frenet-Serret) by central differences.
    TOLERANCE: 1e-12 for the reported values, 1e-8 for the finite-difference check."""
    c = CENTERLINES[name]
    cc = pitch / (2 * math.pi)
    curvature, torsion = radius / (radius**2 + cc**2), cc / (radius**2 + cc**2)
    s = _interior(c)
    pts = c.evaluate(s)
    np.testing.assert_allclose(pts.curvatures, np.tile([torsion, 0.0, curvature], (len(s), 1)), atol=1e-12)
    h = 1e-5 * c.length
    diz = (c.evaluate(s + h).frames[:, 2] - c.evaluate(s - h).frames[:, 2]) / (2 * h)
    np.testing.assert_allclose(-np.einsum("ij,ij->i", diz, pts.frames[:, 1]), torsion, atol=1e-8)
    dix = (c.evaluate(s + h).frames[:, 0] - c.evaluate(s - h).frames[:, 0]) / (2 * h)
    np.testing.assert_allclose(np.linalg.norm(dix, axis=1), curvature, atol=1e-8)
    turns = 1.5 if name == "helix" else 1.0
    assert c.length == pytest.approx(2 * math.pi * turns * math.hypot(radius, cc), rel=1e-14)


def test_closed_curve_is_periodic():
    """SOURCE: a closed (periodic-spline) curve returns to its start with the same tangent.
    TOLERANCE: 1e-9 (spline evaluation)."""
    c = CENTERLINES["closed curve"]
    assert c.closed
    a, b = c.evaluate([0.0]), c.evaluate([c.length])
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-9)
    np.testing.assert_allclose(a.frames, b.frames, atol=1e-9)


def test_curve_through_points_of_a_known_arc_converges():
    """A spline Curve through n points of a quarter circle of radius 1 (in the xy plane, up z)
    converges to it: its curvature is k3 -> 1 (k1, k2 -> 0) at the rate of cubic-spline second
    derivatives, h^2, and its length to pi/2 at h^4.
    SOURCE: closed form of the circle; spline interpolation theory for the rates.
    TOLERANCE: fitted rates over 17..129 points at least 2 - 0.3 (curvature) and the length
    within 1e-7 at 33 points (h^4 / 384 ~ 1e-8, with the not-a-knot ends)."""
    counts, errors = [17, 33, 65, 129], []
    for n in counts:
        th = np.linspace(0.0, np.pi / 2, n)
        c = rk.Curve(np.stack([np.sin(th), 1 - np.cos(th), 0 * th], 1))
        k = c.evaluate(np.linspace(0.1, 1.45, 37)).curvatures
        errors.append(np.abs(k - [0.0, 0.0, 1.0]).max())
        if n == 33:
            assert abs(c.length - np.pi / 2) < 1e-7
    rate = -np.polyfit(np.log(counts), np.log(errors), 1)[0]
    print("\nspline through a quarter circle: points, max |k - (0, 0, 1)|")
    for n, e in zip(counts, errors):
        print(f"{n:6d} {e:.3e}")
    print(f"fitted rate {rate:.2f}")
    assert rate >= 2.0 - 0.3


@pytest.mark.parametrize("base_name, roll", [("arc", 0.6), ("helix", -1.1)])
def test_section_roll_turns_iy_iz_and_keeps_the_frame_consistent(base_name, roll):
    """SOURCE: a roll psi about ix turns (iy, iz) into (cos psi iy + sin psi iz,
    -sin psi iy + cos psi iz) and leaves R and ix unchanged; the Darboux vector is the same
    vector, so its components along the rolled iy, iz turn by the same angle and k1 stays.
    (Consistency of d/ds frame = K0 frame for rolled curves is checked above.)
    TOLERANCE: 1e-13 (round-off)."""
    base = {"arc": rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 1.0, 1.5),
            "helix": rk.Helix([0, 0, 0], [0, 0, 1], 0.5, 0.4, 1.0)}[base_name]
    rolled = CENTERLINES[f"rolled {base_name}"]
    s = _interior(base)
    a, b = base.evaluate(s), rolled.evaluate(s)
    c, sn = math.cos(roll), math.sin(roll)
    np.testing.assert_allclose(b.positions, a.positions, atol=1e-13)
    np.testing.assert_allclose(b.frames[:, 0], a.frames[:, 0], atol=1e-13)
    np.testing.assert_allclose(b.frames[:, 1], c * a.frames[:, 1] + sn * a.frames[:, 2], atol=1e-13)
    np.testing.assert_allclose(b.frames[:, 2], -sn * a.frames[:, 1] + c * a.frames[:, 2], atol=1e-13)
    darboux_a = np.einsum("ni,nij->nj", a.curvatures, a.frames)
    darboux_b = np.einsum("ni,nij->nj", b.curvatures, b.frames)
    np.testing.assert_allclose(darboux_b, darboux_a, atol=1e-13)
    np.testing.assert_allclose(b.curvatures[:, 0], a.curvatures[:, 0], atol=1e-13)


@pytest.mark.parametrize("factory", [
    lambda: rk.Line([0, 0, 0], [0, 0, 0]),
    lambda: rk.Line([0, 0, 0], [0, 0, 1], up=[0, 0, 1]),
    lambda: rk.Arc([0, 0, 0], [1, 0, 0], [1, 0, 0], 1.0, 1.0),
    lambda: rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], -1.0, 1.0),
    lambda: rk.Helix([0, 0, 0], [0, 0, 1], 0.0, 0.1, 1.0),
    lambda: rk.Curve([[0, 0, 0], [0, 0, 0], [1, 0, 0]]),
])
def test_degenerate_centerlines_are_rejected(factory):
    with pytest.raises(ModelError):
        factory()


def _strands(count: int, seed: int) -> list[np.ndarray]:
    """Curled strands of different lengths and point counts, as a groom's."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(count):
        u = np.linspace(0.0, 1.0, 8 + i % 5)
        turns, phase = rng.uniform(0.5, 2.0), rng.uniform(0.0, 2.0 * np.pi)
        angle = 2.0 * np.pi * turns * u + phase
        out.append(np.column_stack([0.004 * np.cos(angle), 0.004 * np.sin(angle), rng.uniform(0.05, 0.15) * u]))
    return out


def test_curves_built_together_are_the_curves_built_one_by_one():
    """Curve.through (a groom's strands: their splines evaluated in one pass) gives each curve
    exactly as Curve(points, up) does: the same arc-length map and length, the same points,
    frames and curvatures anywhere, to the bit; and the same error for degenerate points."""
    strands = _strands(40, seed=1)
    ups = [np.array([1.0, 0.0, 0.0])] * len(strands)
    together = rk.Curve.through(strands, ups)
    for points, up, curve in zip(strands, ups, together):
        alone = rk.Curve(points, up)
        assert curve.length == alone.length and curve.closed is alone.closed is False
        assert np.array_equal(curve._t_of_s.c, alone._t_of_s.c)
        assert np.array_equal(curve._t_of_s.x, alone._t_of_s.x)
        s = np.linspace(-0.01, 1.01, 23) * alone.length
        assert all(np.array_equal(a, b) for a, b in zip(curve.evaluate(s), alone.evaluate(s)))
        assert repr(curve) == repr(alone)
    assert rk.Curve.through([], []) == []
    with pytest.raises(ModelError, match="repeated consecutive points"):
        rk.Curve.through([strands[0], np.repeat(strands[1], 2, axis=0)], ups[:2])
    with pytest.raises(ModelError, match="parallel to `up`"):
        along_up = np.array([[0, 0, 0], [0, 0, 0.05], [1e-6, 0, 0.1]])
        rk.Curve.through([strands[0], along_up], [ups[0], np.array([0, 0, 1.0])])


def test_centerlines_evaluated_together_are_each_evaluated_alone():
    """model.curves.evaluate_centerlines (a mesh's points of many strands in one pass) returns
    each centerline's own evaluate, to the bit, for Curves open and closed, rolled or not, among
    analytic centerlines, at arc lengths in any order and beyond the ends."""
    from ropekit.model.curves import evaluate_centerlines

    strands = [rk.Curve(p, [1.0, 0.0, 0.0]) for p in _strands(12, seed=2)]
    rolled = rk.Curve(_strands(1, seed=3)[0], [1.0, 0.0, 0.0], section_roll=0.4)
    mixed = strands[:6] + [CENTERLINES[n] for n in ("closed curve", "helix", "curve")] + [rolled] + strands[6:]
    rng = np.random.default_rng(4)
    arcs = [rng.uniform(-0.05, 1.05, 17) * c.length for c in mixed]
    for c, s, got in zip(mixed, arcs, evaluate_centerlines(mixed, arcs)):
        assert all(np.array_equal(a, b) for a, b in zip(got, c.evaluate(s)))

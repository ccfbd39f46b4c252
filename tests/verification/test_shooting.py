"""Multiple shooting (ropekit.solve_shooting) against closed forms and independent references."""

from __future__ import annotations

import math

import numpy as np
from references import elastica_tip_load, kirchhoff_rod_tip_force
from ring_twist_model import RADIUS, scene_model, trifold

import ropekit as rk

E = 1e7
MATERIAL = rk.Material.from_moduli(E, poisson_ratio=0.3)


def test_ring_trifold_state_is_the_closed_form():
    """The ring twisted by 180 degrees (Section 5.1) by shooting from 0 in 10-degree steps (the
    paper's were 2.5 degrees; the validation script runs those): three loops of radius R/3,
    F = 0, M1 = M3 = 0, M2 = 2 EI / R, the sliding point at R/3 on the diameter.

    SOURCE: the closed form of ring_twist_model.trifold.
    TOLERANCE: 1e-6 relative (moments of M2, forces of M2 / R, positions of R): the integration
    runs at rtol 1e-10 and Newton to 1e-10, so the solution is exact to far better than that;
    the frame stays orthonormal to 1e-8 along the way (the flow of [T]' = K T - T k keeps it).
    """
    model, _ = scene_model()
    path = rk.solve_shooting(model, np.linspace(0.0, 1.0, 19))
    ref = trifold()
    e = path.end(-1)
    print(f"\nshooting at 180 degrees: M {e['moments'][0]}, F {e['forces'][0]}, end {e['positions'][0]}; "
          f"Newton iterations per step {path.iterations}")
    np.testing.assert_allclose(e["moments"][0], [0.0, ref["moment"], 0.0], rtol=0, atol=1e-6 * ref["moment"])
    np.testing.assert_allclose(e["forces"][0], 0.0, atol=1e-6 * ref["moment"] / RADIUS)
    np.testing.assert_allclose(e["positions"][0], [ref["slide_end"], 0.0, 0.0], rtol=0, atol=1e-6 * RADIUS)
    s = np.linspace(0.0, math.pi * RADIUS, 13)
    f = path.sample(len(path.load_factors) - 1, s)
    np.testing.assert_allclose(np.linalg.norm(f["positions"] - [2 * RADIUS / 3, 0, 0], axis=1), RADIUS / 3,
                               rtol=1e-6)
    frames = path.states[:, :, 6:15].reshape(len(path.load_factors), -1, 3, 3)
    assert np.abs(frames @ np.swapaxes(frames, -1, -2) - np.eye(3)).max() < 1e-8
    # the paper: "because the right end is free to move along the a axis, F3 = 0 at any angle"
    ends = path.states[:, -1]
    assert np.abs(ends[:, 2]).max() < 1e-6 * ref["moment"] / RADIUS


def test_planar_elastica_tip_load():
    """Cantilever with a dead tip load normal to it, P L^2 / EI = 3 (the large-deflection
    elastica), by shooting with 8 points.

    SOURCE: Bisshopp & Drucker's elliptic-integral solution (references.elastica_tip_load;
    inextensible) for x_tip / L and the deflection.
    TOLERANCE: 2e-5 L, the extensibility of the rod (P / EA = 3 EI / (EA L^2) = 4e-6 here) with
    margin; the shooting itself is exact to 1e-9.
    """
    section = rk.circle(0.01)
    ei = E * section.i2
    load = 3.0 * ei
    rod = rk.Rod("r", rk.Line([0, 0, 0], [1, 0, 0], up=[0, 0, 1]), section, MATERIAL, 4)
    model = rk.Model([rod], [rk.Clamp("r", "start")], [rk.PointForce("r", "end", [0, 0, -load])])
    path = rk.solve_shooting(model, np.linspace(0, 1, 5), rk.ShootingSettings(points=8))
    tip = path.end(-1)["positions"][0]
    ref = elastica_tip_load(3.0)
    print(f"\ntip {tip}, elastica x {ref['x']:.7f}, deflection {ref['v']:.7f}")
    assert abs(tip[0] - ref["x"]) < 2e-5 and abs(-tip[2] - ref["v"]) < 2e-5


def test_curved_rod_out_of_plane_against_an_independent_shooting():
    """The 45-degree bend of Bathe & Bolourchi (radius 100, tip load 600 out of plane), a curved
    3D rod: ropekit's multiple shooting in reference components (Eq. 26a) against the
    independent single shooting in global components of the test references.

    SOURCE: references.kirchhoff_rod_tip_force (scipy root on the clamp moment, DOP853).
    TOLERANCE: 1e-6 of the tip displacement (about 60): both integrate the same continuum at
    rtol 1e-10 to 1e-12.
    """
    section = rk.rectangle(1.0, 1.0)
    arc = rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 100.0, math.pi / 4)
    model = rk.Model([rk.Rod("bend", arc, section, MATERIAL, 4)], [rk.Clamp("bend", "start")],
                     [rk.PointForce("bend", "end", [0.0, 0.0, 600.0])])
    path = rk.solve_shooting(model, np.linspace(0, 1, 7), rk.ShootingSettings(points=10))
    tip = path.end(-1)["positions"][0]
    stiffness = (E * section.area, MATERIAL.shear_modulus * section.torsion_constant, E * section.i2, E * section.i3)
    ref = kirchhoff_rod_tip_force(np.eye(3), [0.0, 0.0, 0.01], 100.0 * math.pi / 4, stiffness, [0.0, 0.0, 600.0])["tip"]
    print(f"\nshooting tip {tip}, reference {ref}")
    np.testing.assert_allclose(tip, ref, rtol=0, atol=1e-6 * 60)


def test_shooting_points_do_not_change_the_solution():
    """Multiple shooting is exact whatever the number of shooting points: 15 and 30 points on the
    ring at 90 degrees agree.

    SOURCE: the solution itself (only the conditioning depends on the points).
    TOLERANCE: 1e-8 relative to M2 at 180 degrees and to R.
    """
    model, _ = scene_model()
    a = rk.solve_shooting(model, [0.25, 0.5], rk.ShootingSettings(points=15)).end(-1)
    b = rk.solve_shooting(model, [0.25, 0.5], rk.ShootingSettings(points=30)).end(-1)
    scale = trifold()["moment"]
    np.testing.assert_allclose(a["moments"], b["moments"], rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(a["forces"], b["forces"], rtol=0, atol=1e-8 * scale / RADIUS)
    np.testing.assert_allclose(a["positions"], b["positions"], rtol=0, atol=1e-8 * RADIUS)

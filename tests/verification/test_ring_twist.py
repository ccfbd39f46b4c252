"""The ring twisted into three rings (Duan, Li & Pai 2013, Section 5.1, Figs. 4-6): the shipped
scene's finite elements against multiple shooting along the whole path and against the closed
form of the tri-fold state."""

from __future__ import annotations

import math

import numpy as np
import pytest
from convergence import fitted_rate, print_table
from ring_twist_model import RADIUS, scene_model, trifold

import ropekit as rk

END = RADIUS * math.pi


@pytest.fixture(scope="module")
def shipped():
    """The shipped scene's arc-length path and the shooting solution at its load factors."""
    model, settings = scene_model()
    fe = rk.solve_arclength(model, settings)
    shooting = rk.solve_shooting(model, fe.time)
    return model, fe, shooting


def _end_errors(fe, shooting):
    """Largest differences over the path at theta = pi: forces [N], moments [N m], sliding point [m]."""
    df, dm, dx = [], [], []
    for i in range(len(fe)):
        f, e = fe.sample("ring", [END], frame=i), shooting.end(i)
        df.append(np.abs(f.forces[0] - e["forces"][0]).max())
        dm.append(np.abs(f.moments[0] - e["moments"][0]).max())
        dx.append(np.linalg.norm(f.positions[0] - e["positions"][0]))
    return np.array(df), np.array(dm), np.array(dx)


def test_finite_elements_follow_shooting_along_the_whole_path(shipped):
    """F1..F3, M1..M3 at theta = pi and the sliding point, at every converged point of the
    arc-length path from 0 to 180 degrees, against multiple shooting at the same twist.

    SOURCE: ropekit's multiple shooting of Eq. 26a (30 points, DOP853 at rtol 1e-10), checked
    itself against the closed form in test_shooting.py.
    TOLERANCE (the issue's): forces within 1 N, moments within 0.3 N m, the sliding point
    within 1 mm, with the shipped 240 elements (the twist converges only as h; see the study
    below). The path must reach 180 degrees exactly and stay stable (no negative tangent
    eigenvalue), as the paper's quasi-static twist does.
    """
    model, fe, shooting = shipped
    df, dm, dx = _end_errors(fe, shooting)
    print(f"\n{len(fe)} path points; max |dF| {df.max():.3f} N, |dM| {dm.max():.3f} N m, "
          f"|dx| {1e3 * dx.max():.3f} mm")
    assert fe.time[-1] == 1.0 and fe.status == "completed"
    assert df.max() < 1.0 and dm.max() < 0.3 and dx.max() < 1e-3
    assert np.all(fe.series["stability/negative"] == 0)


def test_trifold_state_against_the_closed_form(shipped):
    """alpha3 = 180 degrees: three coincident loops of radius R/3, F = 0, M1 = M3 = 0,
    M2 = 2 EI / R, the sliding point at (R/3, 0, 0) after sliding 4R/3.

    SOURCE: the closed form derived in ring_twist_model.trifold (a planar circle of constant
    curvature 3/R); the paper's statement F1 = F2 = F3 = M1 = M3 = 0, M2 != 0.
    TOLERANCE: shooting to 1e-6 relative (forces to 1e-6 of the moment over R); finite elements
    to 0.5%: M2 at theta = pi and at every element's midpoint (forces and the off-axis moments
    to 0.5% of M2 / R and M2), the sliding point to 0.5% of the slide, every node on the loop of
    radius R/3. (At the nodes the bending moment of the cubic elements jumps, by up to 7% of M2
    here where the sections have turned furthest from the reference frame: the curved
    element's rigid-rotation error, h^2, DESIGN.md; the midpoints are the accurate points.)
    """
    model, fe, shooting = shipped
    ref = trifold()
    m2, scale_f = ref["moment"], ref["moment"] / RADIUS
    e = shooting.end(-1)
    print(f"\nclosed form M2 {m2:.6f} N m, end x {ref['slide_end']:.9f} m; shooting M {e['moments'][0]}, "
          f"F {e['forces'][0]}, x {e['positions'][0]}")
    np.testing.assert_allclose(e["moments"][0], [0.0, m2, 0.0], rtol=0, atol=1e-6 * m2)
    np.testing.assert_allclose(e["forces"][0], 0.0, atol=1e-6 * scale_f)
    np.testing.assert_allclose(e["positions"][0], [ref["slide_end"], 0, 0], rtol=0, atol=1e-6 * ref["slide"])
    elements = model.rods[0].elements
    mids = (np.arange(elements) + 0.5) * END / elements
    f = fe.sample("ring", np.concatenate([mids, [END]]))
    print(f"finite elements: M2 at theta = pi {f.moments[-1, 1]:.6f}, at the midpoints "
          f"{f.moments[:-1, 1].min():.4f} .. {f.moments[:-1, 1].max():.4f}; end {f.positions[-1]}")
    np.testing.assert_allclose(f.moments[:, 1], m2, rtol=5e-3)
    assert np.abs(f.moments[:, [0, 2]]).max() < 5e-3 * m2 and np.abs(f.forces).max() < 5e-3 * scale_f
    assert abs(f.positions[-1, 0] - ref["slide_end"]) < 5e-3 * ref["slide"]
    nodes = fe.sample("ring").positions
    centre = np.array([2.0 * RADIUS / 3.0, 0.0, 0.0])
    np.testing.assert_allclose(np.linalg.norm(nodes - centre, axis=1), ref["loop_radius"], rtol=5e-3)
    assert np.abs(nodes[:, 2]).max() < 5e-3 * ref["loop_radius"]


def test_error_against_shooting_falls_with_the_element_count():
    """Convergence study at 20, 40, 80 elements: the errors at theta = pi against the closed form
    at 180 degrees (M2, the sliding point) and against shooting at 90 degrees (all forces and
    moments) fall, at observed rates printed.

    SOURCE: the closed form (ring_twist_model.trifold) and ropekit's shooting.
    TOLERANCE: every error falls from mesh to mesh; the least-squares rates over the three meshes
    of M2 and of the sliding point at 180 degrees and of the forces at 90 degrees at least
    2 - 0.3 (bending h^2, DESIGN.md); of the moments at 90 degrees at least 1 - 0.3 (the twist
    interpolation converges as h; measured: 1.9, then 0.7 between 40 and 80).
    """
    elements = [20, 40, 80]
    ref = trifold()
    half = None
    m_end, x_end, f90, m90 = [], [], [], []
    for n in elements:
        model, settings = scene_model(n)
        fe = rk.solve_arclength(model, settings)
        end = fe.sample("ring", [END])
        m_end.append(abs(end.moments[0, 1] - ref["moment"]))
        x_end.append(abs(end.positions[0, 0] - ref["slide_end"]))
        mid = rk.solve_arclength(model, settings.__class__(**{**settings.__dict__, "target": 0.5}))
        if half is None:
            half = rk.solve_shooting(model, [0.25, 0.5]).end(-1)
        f = mid.sample("ring", [END])
        f90.append(np.abs(f.forces[0] - half["forces"][0]).max())
        m90.append(np.abs(f.moments[0] - half["moments"][0]).max())
    errors = {"M2 180": np.array(m_end), "x 180": np.array(x_end), "F 90": np.array(f90), "M 90": np.array(m90)}
    print_table("ring twist: errors at theta = pi", elements, errors)
    for name, err in errors.items():
        assert np.all(np.diff(err) < 0), name
    assert fitted_rate(elements, errors["M2 180"]) >= 1.7
    assert fitted_rate(elements, errors["x 180"]) >= 1.7
    assert fitted_rate(elements, errors["F 90"]) >= 1.7
    assert fitted_rate(elements, errors["M 90"]) >= 0.7


def test_paper_chart_reaches_175_degrees_and_loses_accuracy_near_the_pole():
    """The paper's 3-2-1 chart (pole = the radial reference axis iz) runs to 175 degrees, but as
    the tangent nears its pole at the eight points of the tri-fold state its twist
    interpolation breaks down; the adaptive chart (the shipped scene) stays accurate and reaches
    180 degrees (test above).

    SOURCE: ropekit's shooting (no chart: it carries the full rotation matrix).
    TOLERANCE: the paper's chart completes the path to 175 degrees; there its error against
    shooting exceeds the issue's tolerances (1 N or 0.3 N m) that the adaptive chart meets on
    the same mesh at the same twist.
    """
    target = 175.0 / 180.0
    errors = {}
    for chart in ("euler321", "adaptive"):
        model, settings = scene_model(120, chart=chart, target=target)
        fe = rk.solve_arclength(model, settings)
        assert fe.status == "completed" and fe.time[-1] == pytest.approx(target)
        e = rk.solve_shooting(model, [0.5, target]).end(-1)
        f = fe.sample("ring", [END])
        errors[chart] = (np.abs(f.forces[0] - e["forces"][0]).max(), np.abs(f.moments[0] - e["moments"][0]).max())
    print(f"\nat 175 degrees, 120 elements: |dF|, |dM| paper chart {errors['euler321']}, adaptive {errors['adaptive']}")
    assert errors["euler321"][0] > 1.0 or errors["euler321"][1] > 0.3
    assert errors["adaptive"][0] < 1.0 and errors["adaptive"][1] < 0.3

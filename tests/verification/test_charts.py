"""Ropes may point anywhere: the adaptive frame charts (ropekit/fem/chart.py) against closed
forms, conservation laws and the paper's fixed chart where that one is regular."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from dynamics_models import G, ROPE_LENGTH, ROPE_MATERIAL, ROPE_SECTION
from rigid_states import sample_frames, sample_strains

import ropekit as rk
from ropekit.fem.chart import Anchoring
from ropekit.solvers.static import StaticProblem, newton

ROD_LENGTH = 1.0
STEEL = rk.Material.from_moduli(200e9, poisson_ratio=0.3, density=7850.0)


@pytest.mark.parametrize("axis, nears_pole", [([0, 0, 1], False), ([0, 1, 0], True), ([1, 0, 0], False),
                                              ([1, 1, 1], True), ([1, -2, 0.3], True)])
def test_rigid_rotation_through_every_orientation(axis, nears_pole):
    """A straight rod clamped at one end, free elsewhere, whose clamp turns a full revolution
    about `axis` (through the clamp) in 5-degree static steps: the rod follows rigidly. About
    y and (1, -2, 0.3) the tangent passes through (or within 13 degrees of) the paper's pole,
    the reference z, and about (1, 1, 1) within 35 degrees; about z it turns normal to the pole
    and about x it only rolls.

    SOURCE: a rigid motion has zero strain, and the deformed frames are the rotated reference
    frames R(theta) T0 (closed form).
    TOLERANCE: strains 1e-9 and frames 1e-9 at 3 points per element of every step: the rigid
    state is exact in the element's interpolation and Newton runs to the round-off floor of the
    axial stiffness. The chart re-anchors exactly where the tangent comes within 45
    degrees of a pole, and no step fails.
    """
    rod = rk.Rod("r", rk.Line([0, 0, 0], [ROD_LENGTH, 0, 0], up=[0, 0, 1]), rk.circle(0.01), STEEL, 8)
    spin = rk.Spin(axis, omega0=1.0)  # angle = t [rad]
    model = rk.Model([rod], [rk.Clamp("r", "start", motion=spin)])
    problem, anchoring = StaticProblem(model), Anchoring(model)
    settings = rk.StaticSettings(residual_tolerance=1e-14, max_iterations=40)  # to round-off
    q, chart = np.zeros(model.mesh.dof_count), model.mesh.reference_chart
    s = np.linspace(0.0, ROD_LENGTH, 3 * rod.elements + 1)
    reference = rod.centerline.evaluate(s).frames
    reanchors, worst_strain, worst_frame = 0, 0.0, 0.0
    for t in np.radians(np.arange(5.0, 360.0 + 1e-9, 5.0)):
        q, _ = newton(problem, q, 1.0, settings, time=t, chart=chart)
        moved = anchoring.reanchor(chart, q)
        chart, q, reanchors = moved.chart, moved.q, reanchors + len(moved.elements)
        worst_strain = max(worst_strain, np.abs(sample_strains(model, q, s, chart=chart)).max())
        expected = reference @ spin.matrix(t).T
        worst_frame = max(worst_frame, np.abs(sample_frames(model, q, s, chart=chart) - expected).max())
    print(f"\naxis {axis}: {reanchors} re-anchorings, max |strain| {worst_strain:.1e}, "
          f"max frame error {worst_frame:.1e}")
    assert worst_strain < 1e-9
    assert worst_frame < 1e-9
    assert (reanchors > 0) == nears_pole


def _swing(direction, gravity, up, chart="adaptive"):
    """The soft rope of test_dynamics_energy (1 m, 10 mm, 10 elements) pinned at the origin along
    `direction`, released at rest under gravity G * `gravity`, 3 s with the default adaptive steps.
    Returns the energy drift relative to m g L / 2 and the trajectory."""
    line = rk.Line([0, 0, 0], ROPE_LENGTH * np.asarray(direction, dtype=float), up=up)
    model = rk.Model([rk.Rod("rope", line, ROPE_SECTION, ROPE_MATERIAL, 10)], [rk.Pin("rope", "start")],
                     gravity=G * np.asarray(gravity, dtype=float))
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=3.0, fps=30, chart=chart))
    total = sum(traj.series[f"energy/{k}"] for k in ("kinetic", "strain", "gravity"))
    released = ROPE_MATERIAL.density * ROPE_SECTION.area * ROPE_LENGTH * G * ROPE_LENGTH / 2.0
    return float(np.abs(total - total[0]).max() / released), traj


@pytest.fixture(scope="module")
def unswitched_drift():
    """The swing in the x-z plane with the section's z axis (the paper's pole) along y, normal
    to the plane: the tangent never nears the pole and no chart switches."""
    drift, traj = _swing([1, 0, 0], [0, 0, -1], up=[0, 1, 0])
    assert traj.reanchors == 0
    return drift


AXES = [np.eye(3)[i] * sign for i in range(3) for sign in (1.0, -1.0)]
SWINGS = [(d, g) for d, g in itertools.product(AXES, AXES) if abs(d @ g) < 0.5]


@pytest.mark.parametrize("direction, gravity", SWINGS,
                         ids=[f"rope{d.astype(int).tolist()}-g{g.astype(int).tolist()}" for d, g in SWINGS])
def test_rope_swings_through_the_vertical_in_every_orientation(direction, gravity, unswitched_drift):
    """A horizontal rope pinned at one end, released under gravity, swings through the vertical
    and back for 3 s, for the rope along each of +-x, +-y, +-z and gravity along each axis
    normal to it. The section's z axis (`up`) is the side opposite to gravity, so the swing lies
    in the plane of the paper's pole and the tangent points along it as the rope passes the
    vertical: every run re-anchors.

    SOURCE: conservation of energy (no damping; the pin does no work).
    TOLERANCE: the run completes; the largest energy drift stays within 1.25 times that of the
    same swing run where the chart never switches (the unswitched_drift fixture; measured 1.27e-3
    of m g L / 2, and 1.16e-3 with the switches). The margin allows for the different step
    sequences that adaptive stepping picks in the two runs; a re-anchoring that changed the
    energy by more than discretization error would show up as a jump far above it.
    """
    drift, traj = _swing(direction, gravity, up=-gravity)
    print(f"\nrope {direction}, gravity {gravity}: {traj.reanchors} re-anchorings, {len(traj.steps)} steps, "
          f"{traj.failed_steps} failed, energy drift {drift:.2e} (unswitched {unswitched_drift:.2e})")
    assert traj.status == "completed"
    assert traj.reanchors > 0
    assert drift <= 1.25 * unswitched_drift


def test_rope_hanging_along_the_pole_reaches_equilibrium():
    """A rope pinned at one end, released horizontally with its section's z axis vertical, with
    mass damping, settles hanging straight down: its tangent ends exactly on the paper's pole,
    where the fixed chart is undefined.

    SOURCE: statics of a hanging rope: at rest it hangs vertically below the pin, stretched by
    its own weight, tip at -(L + rho g L^2 / (2 E)) (closed form for a uniform bar).
    TOLERANCE: the tip within 1 mm of the vertical below the pin after 6 s (alpha = 4 1/s damps
    the swing by exp(-12), leaving about 1e-5 of its 1 m amplitude); the run completes.
    """
    line = rk.Line([0, 0, 0], [ROPE_LENGTH, 0, 0], up=[0, 0, 1])
    model = rk.Model([rk.Rod("rope", line, ROPE_SECTION, ROPE_MATERIAL, 10)], [rk.Pin("rope", "start")],
                     gravity=[0.0, 0.0, -G], damping=rk.Damping(alpha=4.0))
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=6.0, fps=10))
    tip = traj.sample("rope", [ROPE_LENGTH]).positions[0]
    stretch = ROPE_MATERIAL.density * G * ROPE_LENGTH**2 / (2.0 * ROPE_MATERIAL.youngs_modulus)
    print(f"\nhanging rope: tip {tip}, expected [0, 0, {-(ROPE_LENGTH + stretch):.6f}], "
          f"{traj.reanchors} re-anchorings")
    assert traj.status == "completed"
    np.testing.assert_allclose(tip, [0.0, 0.0, -(ROPE_LENGTH + stretch)], atol=1e-3)
    with pytest.raises(rk.ConvergenceError):
        rk.solve_dynamic(model, rk.DynamicSettings(duration=6.0, fps=10, chart="euler321"))

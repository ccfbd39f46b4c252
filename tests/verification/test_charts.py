"""Ropes may point anywhere: the adaptive frame charts (ropekit/fem/chart.py) against closed
forms, conservation laws and the paper's fixed chart where that one is regular."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from convergence import fitted_rate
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


SWING_SETTINGS = dict(duration=3.0, fps=30, dt=1.0 / 120.0, adaptive=False)
"""Fixed steps, so that runs that differ only in the chart take the same steps (with adaptive
steps, round-off differences pick different step sequences in this whipping motion and the
energy drift then scatters by tens of percent between physically identical runs)."""


def _swing(direction, gravity, up, chart="adaptive"):
    """The soft rope of test_dynamics_energy (1 m, 10 mm, 10 elements) pinned at the origin along
    `direction`, released at rest under gravity G * `gravity`, 3 s of Newmark at 1/120 s.
    Returns the energy drift relative to m g L / 2 and the trajectory."""
    line = rk.Line([0, 0, 0], ROPE_LENGTH * np.asarray(direction, dtype=float), up=up)
    model = rk.Model([rk.Rod("rope", line, ROPE_SECTION, ROPE_MATERIAL, 10)], [rk.Pin("rope", "start")],
                     gravity=G * np.asarray(gravity, dtype=float))
    traj = rk.solve_dynamic(model, rk.DynamicSettings(**SWING_SETTINGS, chart=chart))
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

    SOURCE: conservation of energy (no damping; the pin does no work), and symmetry: a circular
    rope swinging in a plane is the same whichever way its section axes point, so its energy
    history must be that of the swing whose chart never switches (unswitched_drift).
    TOLERANCE: the run completes, and the largest energy drift (measured 9.5e-4 of m g L / 2)
    equals the unswitched run's to 1e-9 relative: in a planar swing every pole the chart picks
    gives the same section axes, so any difference would be an error of the re-anchoring.
    """
    drift, traj = _swing(direction, gravity, up=-gravity)
    print(f"\nrope {direction}, gravity {gravity}: {traj.reanchors} re-anchorings, {len(traj.steps)} steps, "
          f"{traj.failed_steps} failed, energy drift {drift:.3e} (unswitched {unswitched_drift:.3e})")
    assert traj.status == "completed"
    assert traj.reanchors > 0
    assert abs(drift - unswitched_drift) <= 1e-9 * unswitched_drift


def test_rope_swinging_in_3d_past_the_pole_keeps_its_energy():
    """The same rope released under gravity tilted out of the pole's plane, g ~ (0.15, 0.3, -1),
    with up = z: the swing is three-dimensional, the tangent passes near the pole, and the
    re-anchored elements convert their end phi (their poles differ from their neighbours').

    SOURCE: conservation of energy, against the same swing in the paper's chart (regular here,
    as the tangent passes near but not through the pole: the same physics, another
    discretization of the roll).
    TOLERANCE: the energy drift within 1.05 times the paper chart's (measured 0.99 times).
    """
    gravity = np.array([0.15, 0.3, -1.0]) / np.linalg.norm([0.15, 0.3, -1.0])
    drift, traj = _swing([1, 0, 0], gravity, up=[0, 0, 1])
    paper, _ = _swing([1, 0, 0], gravity, up=[0, 0, 1], chart="euler321")
    print(f"\n3D swing: {traj.reanchors} re-anchorings, energy drift {drift:.3e}, paper's chart {paper:.3e}")
    assert traj.status == "completed" and traj.reanchors > 0
    assert drift <= 1.05 * paper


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


SQUARE = rk.rectangle(0.01, 0.01)
ROLLUP_MATERIAL = rk.Material.from_moduli(1e7, poisson_ratio=0.3)


def _rollup_expected(axis: str, s: np.ndarray):
    """Closed forms of a cantilever along x (section axes x, y, z) under an end moment about
    one section axis giving a full turn: about i1 it twists, phi = 2 pi s / L; about i2 or i3 it
    rolls up into a circle of curvature 2 pi / L (pure bending: no axial force, no stretch)."""
    th = 2.0 * np.pi * s / ROD_LENGTH
    c, sn, o, z = np.cos(th), np.sin(th), np.ones_like(s), np.zeros_like(s)
    k = 2.0 * np.pi / ROD_LENGTH
    if axis == "i1":
        return np.stack([s, z, z], 1), np.stack([np.stack([o, z, z], 1), np.stack([z, c, sn], 1),
                                                 np.stack([z, -sn, c], 1)], 1)
    if axis == "i2":  # about +y: x turns towards -z
        return np.stack([sn / k, z, -(1 - c) / k], 1), np.stack([np.stack([c, z, -sn], 1), np.stack([z, o, z], 1),
                                                                 np.stack([sn, z, c], 1)], 1)
    return np.stack([sn / k, (1 - c) / k, z], 1), np.stack([np.stack([c, sn, z], 1), np.stack([-sn, c, z], 1),
                                                            np.stack([z, z, o], 1)], 1)


@pytest.mark.parametrize("axis", ["i1", "i2", "i3"])
def test_rollup_to_a_full_circle_about_each_section_axis(axis):
    """A cantilever (1 m, square 10 mm, E = 1e7 Pa, 20 elements) under a follower end moment
    about one section axis that gives a full turn: M = 2 pi GJ / L about i1 twists it once;
    M = 2 pi EI / L about i2 or i3 rolls it into a full circle. About i2 the tangent points along
    the paper's pole (the reference z) twice, at s = L/4 and 3L/4 (nodes 5 and 15), where the
    fixed chart has no frame: it fails there, the adaptive chart does not.

    SOURCE: closed forms (_rollup_expected: constant twist rate, or constant curvature).
    TOLERANCE: as for the roll-up about i3 in test_rollup.py: positions 1e-4 L and frames 1e-3
    along the rod (4 points per element); the twist is exact in the linear phi (1e-9).
    """
    stiffness = {"i1": ROLLUP_MATERIAL.shear_modulus * SQUARE.torsion_constant,
                 "i2": ROLLUP_MATERIAL.youngs_modulus * SQUARE.i2, "i3": ROLLUP_MATERIAL.youngs_modulus * SQUARE.i3}
    moment = np.zeros(3)
    moment["i1 i2 i3".split().index(axis)] = 2.0 * np.pi * stiffness[axis] / ROD_LENGTH

    def solve(chart):
        line = rk.Line([0, 0, 0], [ROD_LENGTH, 0, 0], up=[0, 0, 1])
        model = rk.Model([rk.Rod("r", line, SQUARE, ROLLUP_MATERIAL, 20)],
                         [rk.Clamp("r", "start")], [rk.PointMoment("r", "end", moment, follower=True)])
        return rk.solve_static(model, rk.StaticSettings(load_steps=8, chart=chart))

    result = solve("adaptive")
    s = np.linspace(0.0, ROD_LENGTH, 81)
    fields = result.sample("r", s)
    r_exact, f_exact = _rollup_expected(axis, s)
    err = np.abs(fields.positions - r_exact).max() / ROD_LENGTH
    frame_err = np.abs(fields.frames - f_exact).max()
    print(f"\nfull turn about {axis}: {result.reanchors} re-anchorings, position error {err:.2e} L, "
          f"frame error {frame_err:.2e}")
    bound = (1e-9, 1e-9) if axis == "i1" else (1e-4, 1e-3)
    assert err < bound[0]
    assert frame_err < bound[1]
    if axis == "i2":
        assert result.reanchors > 0
        with pytest.raises(rk.ConvergenceError, match="degenerate frame|did not converge"):
            solve("euler321")
    else:
        assert result.reanchors == 0


def _blade(elements):
    """The paper's titanium blade under gravity (test_blade_gravity.py)."""
    section = rk.rectangle(0.0508, 0.00045)
    titanium = rk.Material.from_moduli(127e9, poisson_ratio=0.36, density=4430.0)
    rod = rk.Rod("r", rk.Line([0, 0, 0], [0.479, 0, 0], up=[0, 0, 1]), section, titanium, elements)
    return rk.Model([rod], [rk.Clamp("r", "start")], gravity=[0.0, 0.0, -9.81]), 5


def _elastica(elements):
    """The tip-loaded cantilever of test_elastica.py at P L^2 / EI = 10 (tip turned by 77 degrees)."""
    section = rk.rectangle(0.02, 0.01)
    material = rk.Material.from_moduli(1e7, poisson_ratio=0.3)
    rod = rk.Rod("r", rk.Line([0, 0, 0], [1.0, 0, 0], up=[0, 0, 1]), section, material, elements)
    load = rk.PointForce("r", "end", [0.0, 0.0, -10.0 * material.youngs_modulus * section.i2])
    return rk.Model([rod], [rk.Clamp("r", "start")], [load]), 5


def _bend45(elements):
    """Bathe & Bolourchi's 45-degree bend under an out-of-plane tip load (test_bend45.py)."""
    arc = rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 100.0, math.pi / 4)
    rod = rk.Rod("r", arc, rk.rectangle(1.0, 1.0), rk.Material.from_moduli(1e7, poisson_ratio=0.0), elements)
    return rk.Model([rod], [rk.Clamp("r", "start")], [rk.PointForce("r", "end", [0.0, 0.0, 600.0])]), 6


@pytest.mark.parametrize("case", [_blade, _elastica, _bend45], ids=["blade", "elastica", "bend45"])
def test_static_results_do_not_depend_on_the_chart(case):
    """The blade, the elastica and the 45-degree bend with the paper's chart (regular for all
    three) and with the adaptive chart, at 8, 16 and 32 elements.

    SOURCE: the continuum solution does not depend on how frames are parametrized; where the
    adaptive chart never re-anchors it is the paper's chart, so the discrete solutions are the
    same numbers; where it re-anchors, the two are different discretizations of the same
    problem and their difference must vanish with refinement.
    TOLERANCE: identical tips (difference 0) without re-anchoring. With re-anchoring, either
    the same to round-off (1e-12 L: the planar elastica, where every pole the chart picks gives
    the same section axes, so the discretizations coincide), or a fitted rate of the tip
    difference of at least 1.5 over 8..32 elements (measured 2.0 on the bend: the chart changes
    only phi's interpolation inside re-anchored elements).
    """
    elements = [8, 16, 32]
    differences, counts = [], []
    for n in elements:
        model, steps = case(n)
        tips = {}
        for chart in ("euler321", "adaptive"):
            result = rk.solve_static(model, rk.StaticSettings(load_steps=steps, chart=chart))
            tips[chart] = result.sample("r", [model.rods[0].length]).positions[0]
            if chart == "adaptive":
                counts.append(result.reanchors)
        differences.append(float(np.linalg.norm(tips["adaptive"] - tips["euler321"]) / model.rods[0].length))
    print(f"\n{case.__name__[1:]}: re-anchorings {counts}, |tip difference| / L {['%.2e' % d for d in differences]}")
    if max(counts) == 0:
        assert max(differences) == 0.0
    elif max(differences) > 1e-12:
        assert min(counts) > 0
        rate = fitted_rate(elements, differences)
        print(f"fitted rate of the difference {rate:.2f}")
        assert rate >= 1.5


def test_forced_reanchoring_keeps_node_frames_and_energy():
    """The converged 45-degree bend (16, 32 and 64 elements, paper's chart) re-expressed in a
    chart with a different pole in every element (all but the last then convert their end phi).

    SOURCE: the node frames are the physical state, so they must not change. The strain energy
    changes only because phi is interpolated linearly in a different chart inside each element:
    the two interpolants differ by the linear interpolation error of the smooth angle between
    the charts, O(h^2), so the energy change must vanish at second order with refinement.
    TOLERANCE: node frames 1e-12 (round-off); the relative energy change falling at a fitted
    order of at least 1.8 and within twice the energy's own discretization error, estimated by
    |E_n - E_2n| / E (measured: 1.3 times at 16 and 32 elements).
    """
    from ropekit.fem.assembly import Assembler
    from ropekit.fem.chart import Chart

    elements = [16, 32, 64]
    energies, changes = [], []
    for n in elements:
        model, steps = _bend45(n)
        q = rk.solve_static(model, rk.StaticSettings(load_steps=steps, chart="euler321")).q[-1]
        anchoring = Anchoring(model)
        t = anchoring.tangents(q)[:, 1]
        angle = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        raw = np.stack([np.cos(angle), np.sin(angle), np.ones(n)], axis=1)
        poles = raw - 0.5 * t * np.sum(t * raw, axis=1)[:, None]  # tilted away from the tangents
        old, new = model.mesh.reference_chart, Chart(model.mesh, poles)
        q_new = anchoring.reexpress(old, new, q)[0]
        s = model.rods[0].node_s
        frames = [rk.Trajectory(model, [1.0], x[None], poles=c.poles[None]).sample("r", s).frames
                  for x, c in ((q, old), (q_new, new))]
        frame_change = np.abs(frames[1] - frames[0]).max()
        assembler = Assembler(model.mesh)
        energies.append(assembler.energy(q, old))
        changes.append(abs(assembler.energy(q_new, new) - energies[-1]) / energies[-1])
        print(f"\n{n} elements: {int(new.converts.sum())} converting elements, node frame change "
              f"{frame_change:.1e}, energy {energies[-1]:.6f} J, relative change {changes[-1]:.2e}")
        assert frame_change < 1e-12
    rate = fitted_rate(elements, changes)
    estimates = [abs(a - b) / b for a, b in zip(energies, energies[1:])]
    print(f"energy change order {rate:.2f}; the energy's discretization error |E_n - E_2n| / E: "
          f"{['%.2e' % e for e in estimates]}")
    assert rate >= 1.8
    assert all(c < 2.0 * e for c, e in zip(changes, estimates))


@pytest.mark.parametrize("turns, alpha, duration", [(1, 20.0, 2.0), (2, 150.0, 1.5)])
def test_twisted_ring_writhes_and_keeps_its_linking_number(turns, alpha, duration):
    """A stress-free ring (radius 0.2 m, 10 mm rubber, E = 1e7 Pa, 32 elements) given whole
    turns of twist (twist_turns; the rest state spreads them evenly) is not in equilibrium: the
    twist rotates the section's natural curvature, and the ring buckles out of its plane into a
    writhed shape. Free, no gravity, mass damping `alpha` [1/s], generalized-alpha
    (rho_inf = 0.8) with adaptive steps. With two turns the relaxation heads for self-contact,
    which nothing prevents yet (contact is a later feature): the heavy damping keeps the ring
    short of it for this run, so the linking number is still an invariant.

    SOURCE: Calugareanu-White-Fuller: for a closed ribbon Lk = Tw + Wr, and Lk is a topological
    invariant while the rod does not pass through itself; writhe from the Gauss double integral
    of the centerline and twist from the section frames (tests/verification/topology.py, 16
    samples per element), independent of ropekit's strain formulas.
    TOLERANCE: |Tw + Wr - turns| < 2e-3 at every output frame (the second-order quadrature
    of both integrals over 512 samples; measured 1e-4), the ring leaves its plane (writhe at the
    end at least 0.2 turn), and the run completes.
    """
    from topology import twist, writhe

    material = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
    ring = rk.Circle([0, 0, 0], 0.2, [0, 0, 1], [1, 0, 0])
    model = rk.Model([rk.Rod("ring", ring, rk.circle(0.01), material, 32, twist_turns=turns)],
                     damping=rk.Damping(alpha=alpha))
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=duration, fps=10, integrator="generalized_alpha",
                                                      rho_inf=0.8))
    s = np.linspace(0.0, ring.length, 16 * 32, endpoint=False)
    linking = []
    for frame in range(len(traj)):
        fields = traj.sample("ring", s, frame=frame)
        linking.append((twist(fields.frames[:, 0], fields.frames[:, 1]), writhe(fields.positions)))
    tw, wr = np.array(linking).T
    print(f"\n{turns} turns: {traj.reanchors} re-anchorings, {len(traj.steps)} steps; Tw {tw[0]:.4f} -> {tw[-1]:.4f}, "
          f"Wr {wr[0]:.4f} -> {wr[-1]:.4f}, max |Lk - turns| {np.abs(tw + wr - turns).max():.1e}")
    assert traj.status == "completed"
    assert np.abs(tw + wr - turns).max() < 2e-3
    assert wr[-1] > 0.2


def test_twisted_rod_with_ends_brought_together_forms_loops():
    """A straight rod (1 m, 10 mm rubber, E = 1e7 Pa, 24 elements) clamped at both ends; the
    end clamp turns three times about the rod's axis while it moves 0.6 m towards the other end
    (smooth keyframes over 2.5 s, then held 0.5 s), with mass damping alpha = 5 1/s and a weak
    gravity (1 m/s^2) across the axis to break the symmetry: the rod buckles into loops and a
    plectoneme, its tangent sweeping through every direction.

    SOURCE: the buckling of twisted rods (twist turns into writhe; Thompson & Champneys 1996):
    once buckled the rod's own twist Tw = 1/(2 pi) int rho1 ds falls below the imposed turns.
    TOLERANCE: the run completes (the paper's chart needs about a hundred cut-back steps here,
    printed for comparison); the end clamp ends at its keyframe (1e-9 m); the rod leaves its
    axis by more than 0.1 m; its twist at the end is below 80% of the three imposed turns.
    """
    from scipy.spatial.transform import Rotation

    x = np.linspace(0.0, 1.0, 25)
    ramp = x * x * (3.0 - 2.0 * x)
    turns = Rotation.from_rotvec((6.0 * np.pi * ramp)[:, None] * np.array([1.0, 0.0, 0.0])).as_quat()
    motion = rk.Keyframes(2.5 * x, positions=np.stack([1.0 - 0.6 * ramp, 0 * x, 0 * x], axis=1),
                          rotations=turns[:, [3, 0, 1, 2]])
    material = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
    rod = rk.Rod("r", rk.Line([0, 0, 0], [1.0, 0, 0], up=[0, 0, 1]), rk.circle(0.01), material, 24)

    def run(chart):
        model = rk.Model([rod], [rk.Clamp("r", "start"), rk.Clamp("r", "end", motion=motion)],
                         gravity=[0.0, 0.0, -1.0], damping=rk.Damping(alpha=5.0))
        return rk.solve_dynamic(model, rk.DynamicSettings(duration=3.0, fps=10, chart=chart,
                                                          integrator="generalized_alpha", rho_inf=0.8))

    traj = run("adaptive")
    s = np.linspace(0.0, 1.0, 8 * 24 + 1)
    fields = traj.sample("r", s)
    off_axis = max(np.linalg.norm(traj.sample("r", s, frame=k).positions[:, 1:], axis=1).max()
                   for k in range(len(traj)))
    twist = np.trapezoid(fields.strains[:, 1], s) / (2.0 * np.pi)
    print(f"\nplectoneme: {len(traj.steps)} steps, {traj.failed_steps} cut back, {traj.reanchors} re-anchorings; "
          f"largest distance from the axis {off_axis:.3f} m; twist at the end {twist:.2f} of 3 turns")
    assert traj.status == "completed"
    np.testing.assert_allclose(fields.positions[-1], [0.4, 0.0, 0.0], atol=1e-9)
    assert off_axis > 0.1
    assert twist < 0.8 * 3.0
    try:
        paper = run("euler321")
        print(f"the paper's chart: {len(paper.steps)} steps, {paper.failed_steps} cut back")
    except rk.ConvergenceError as exc:
        print(f"the paper's chart fails: {exc}")

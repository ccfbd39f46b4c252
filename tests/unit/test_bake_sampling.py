"""Sampling rods along their elements, and the cubic Bezier form of the sampled centerline."""

from __future__ import annotations

import numpy as np
import pytest

import ropekit as rk
from ropekit.bake.sampling import bezier_points, evaluate_bezier, sample_arc_lengths, sample_rod
from ropekit.errors import BakeError

from bake_states import ring_state_trajectory, straight_state_trajectory


def test_sample_arc_lengths_include_the_nodes():
    s = sample_arc_lengths(2.0, 4, 3, closed=False)
    assert len(s) == 13 and s[0] == 0.0 and s[-1] == 2.0
    np.testing.assert_allclose(s[::3], np.linspace(0.0, 2.0, 5), rtol=0, atol=1e-15)
    closed = sample_arc_lengths(2.0, 4, 3, closed=True)
    assert len(closed) == 12 and closed[-1] < 2.0  # s = L is s = 0 on a ring


def test_samples_are_the_trajectory_fields():
    """The samples are Trajectory.sample at the sample arc lengths, frame by frame (identity)."""
    tr = straight_state_trajectory()
    samples = sample_rod(tr, "rope", 3)
    for t in range(len(tr)):
        f = tr.sample("rope", samples.s, frame=t)
        np.testing.assert_array_equal(samples.positions[t], f.positions)
        np.testing.assert_array_equal(samples.frames[t], f.frames)
        np.testing.assert_array_equal(samples.strains[t], f.strains)
    assert samples.positions.shape == (len(tr), 19, 3)


@pytest.mark.parametrize("which", ["straight", "ring"])
def test_tangent_is_the_derivative_of_the_positions(which):
    """r' = (1 + e) i1 against central differences of the positions (step 1e-5 m) at the samples
    inside the elements (at a node r'' jumps and the difference is only first order). The
    difference error is ~ h^2 |r'''| / 6 < 1e-9; tolerance 1e-8."""
    tr = straight_state_trajectory() if which == "straight" else ring_state_trajectory()
    rod = tr.model.rods[0].name
    per_element = 5
    samples = sample_rod(tr, rod, per_element)
    inside = np.arange(len(samples.s)) % per_element != 0
    s, h, frame = samples.s[inside], 1e-5, len(tr) - 1
    fd = (tr.sample(rod, s + h, frame=frame).positions - tr.sample(rod, s - h, frame=frame).positions) / (2 * h)
    np.testing.assert_allclose(samples.tangents[frame, inside], fd, rtol=0, atol=1e-8)


def test_bezier_is_the_hermite_cubic_of_a_straight_reference():
    """Straight reference: each Bezier segment is the element's cubic itself. Reference: the
    element's interpolation (Trajectory.sample) at 7 points per segment; tolerance 1e-12 m."""
    tr = straight_state_trajectory()
    for per_element in (1, 2):
        samples = sample_rod(tr, "rope", per_element)
        control = bezier_points(samples)
        segments = len(samples.s) - 1
        assert control.shape == (len(tr), 3 * segments + 1, 3)
        t = np.tile(np.linspace(0.0, 1.0, 7), segments)
        seg = np.repeat(np.arange(segments), 7)
        s = samples.s[seg] + t * samples.spacing[seg]
        for frame in range(len(tr)):
            curve = evaluate_bezier(control[frame], seg, t, closed=False)
            np.testing.assert_allclose(curve, tr.sample("rope", s, frame=frame).positions, rtol=0, atol=1e-12)


def test_closed_rod_bezier_wraps():
    samples = sample_rod(ring_state_trajectory(), "ring", 2)
    control = bezier_points(samples)
    assert control.shape[1] == 3 * len(samples.s)  # periodic: no repeated end point
    last = evaluate_bezier(control[-1], np.array([len(samples.s) - 1]), np.array([1.0]), closed=True)
    np.testing.assert_allclose(last[0], samples.positions[-1, 0], rtol=0, atol=1e-15)


def test_bad_sampling_requests():
    tr = straight_state_trajectory()
    with pytest.raises(BakeError, match="samples per element must be a positive integer, got 0"):
        sample_rod(tr, "rope", 0)
    with pytest.raises(BakeError, match="unknown rod 'rop'; rods are: rope"):
        sample_rod(tr, "rop", 2)
    broken = straight_state_trajectory()
    broken.q[1, 3] = np.nan
    with pytest.raises(BakeError, match="non-finite"):
        sample_rod(broken, "rope", 2)


def test_rods_sampled_together_are_the_rods_sampled_one_by_one():
    """sample_rods (every strand of a groom in one evaluation per time sample) gives each rod's
    samples exactly as sample_rod one rod at a time does, to the bit, and so does
    Trajectory.sample_rods against Trajectory.sample, forces included: a dynamic groom (the
    forces carry the strands' inertia) and a static rope with a point load."""
    from ropekit.bake.sampling import sample_rods
    from ropekit.model.colliders import Sphere
    from ropekit.model.groom import Generate, Groom, RootSurface, generate, groom_rods
    from ropekit.model.motion import Spin
    from ropekit.scene.load import scene_from_dict
    from ropekit.solvers.dynamic import DynamicSettings, solve_dynamic

    vertices, faces = Sphere(center=[0, 0, 0], radius=0.1).surface(1.0)
    surface = RootSurface(vertices, faces, Spin([0, 0, 1], times=[0.0, 0.2], omega=[0.0, 3.0]), origin=np.zeros(3))
    strands = generate(surface, Generate(6, 0.05, seed=2, curl_radius=0.003, curl_turns=1.0), points_per_strand=9)
    rods, clamps, widths = groom_rods("hair", strands, 1e-4, surface, 3)
    model = rk.Model(rods, clamps, gravity=[0, 0, -9.81], grooms=(Groom("hair", tuple(r.name for r in rods), widths,
                                                                         surface),))
    groom = solve_dynamic(model, DynamicSettings(duration=0.05, fps=40, dt=0.005))
    beam = {"material": "steel", "elements": 4, "section": {"shape": "circle", "diameter": 0.01}}
    scene = scene_from_dict({
        "scene": {"name": "two_beams"},
        "materials": {"steel": {"youngs_modulus": 200e9, "poisson_ratio": 0.3, "density": 7850}},
        "rods": {"a": {**beam, "centerline": {"kind": "line", "start": [0, 0, 0], "end": [1, 0, 0]}},
                 "b": {**beam, "centerline": {"kind": "line", "start": [0, 1, 0], "end": [1, 1, 0.2]}}},
        "constraints": [{"kind": "clamp", "rod": r, "at": "start"} for r in ("a", "b")],
        "loads": [{"kind": "point_force", "rod": "b", "at": 0.6, "force": [0, 0, -50.0]}],
        "analysis": {"kind": "static", "load_steps": 2},
    })
    beams = rk.solve_static(scene.model, scene.analysis.settings)
    for tr in (groom, beams):
        names = [r.name for r in tr.model.rods]
        for together, alone in zip(sample_rods(tr, names, 3), [sample_rod(tr, n, 3) for n in names]):
            assert all(np.array_equal(a, b) for a, b in zip(together[3:], alone[3:]))
        for t in range(len(tr)):
            for together, name in zip(tr.sample_rods(names, frame=t), names):
                assert all(np.array_equal(a, b) for a, b in zip(together, tr.sample(name, frame=t)))


def test_the_kinematic_view_keeps_the_chart_and_its_branches():
    """kinematic_view samples the same positions, frames and strains as the trajectory itself
    in a chart whose element converts its end roll on a branch a whole turn away (a rod wound
    past pi): the view must carry the branches with the poles, or that element's frames inside
    it turn by up to a turn (to the bit)."""
    from ropekit.bake.sampling import kinematic_view
    from ropekit.fem.chart import Chart

    tr = straight_state_trajectory()
    mesh = tr.model.mesh
    poles = mesh.reference_chart.poles.copy()
    poles[3] = [0.0, 0.6, 0.8]  # element 3 its own pole: element 2 converts its end roll into it
    chart = Chart(mesh, poles)
    assert chart.converts[2]
    branches = np.array(chart.branches)
    branches[2] += 2.0 * np.pi
    tr.poles = np.repeat(poles[None], len(tr), axis=0)
    tr.branches = np.repeat(branches[None], len(tr), axis=0)
    view = kinematic_view(tr)
    s = np.linspace(0.0, tr.model.rods[0].length, 25)
    for t in range(len(tr)):
        a, b = tr.sample("rope", s, frame=t), view.sample("rope", s, frame=t)
        for key in ("positions", "frames", "strains"):
            assert np.array_equal(getattr(a, key), getattr(b, key))

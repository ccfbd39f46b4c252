"""Sampling rods along their elements, and the cubic Bezier form of the sampled centerline."""

from __future__ import annotations

import numpy as np
import pytest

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

"""Skeletons and skin weights, joint rotations as quaternions, and bake options."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf
from scipy.spatial.transform import Rotation

from ropekit.bake.options import BakeOptions
from ropekit.bake.sampling import sample_arc_lengths
from ropekit.bake.skin import continuous, joint_samples, matrices, quaternions, rod_skin
from ropekit.bake.space import Space
from ropekit.errors import BakeError


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("placement", ["samples", "nodes"])
def test_weights_are_hat_functions(closed, placement):
    """Two joints per vertex, indices in range, weights in [0, 1] summing to 1, and linear
    precision: sum w_j s_j = s (with s_j unwrapped across a closed rod's seam). Exact to float32."""
    length, elements, per_element = 2.0, 5, 3
    s = sample_arc_lengths(length, elements, per_element, closed)
    joints = joint_samples(elements, per_element, closed, placement)
    vertex_s = np.linspace(0.0, length, 301)
    skin = rod_skin(vertex_s, s, joints, length, closed)
    assert len(skin.joints) == len(joints) + 1 and skin.joints[0] == "root"
    assert skin.indices.min() >= 1 and skin.indices.max() <= len(joints)
    assert np.all((skin.weights >= 0) & (skin.weights <= 1))
    np.testing.assert_allclose(skin.weights.sum(axis=1), 1.0, rtol=0, atol=1e-7)
    js = s[joints][skin.indices - 1]
    if closed:
        js[:, 1] = np.where(js[:, 1] < js[:, 0], js[:, 1] + length, js[:, 1])
    np.testing.assert_allclose(np.sum(skin.weights * js, axis=1), vertex_s, rtol=0, atol=1e-6)
    at_joint = rod_skin(s[joints], s, joints, length, closed)
    assert np.all(at_joint.weights.max(axis=1) == 1.0)  # a vertex on a joint follows it alone


def test_joint_placement():
    assert list(joint_samples(3, 4, False, "nodes")) == [0, 4, 8, 12]
    assert list(joint_samples(3, 4, True, "nodes")) == [0, 4, 8]
    assert list(joint_samples(3, 2, False, "samples")) == list(range(7))
    with pytest.raises(BakeError, match="joints must be 'samples' or 'nodes', got 'bones'"):
        joint_samples(3, 2, False, "bones")


def test_quaternions_match_usd():
    """Against Gf.Matrix4d.ExtractRotationQuat of the same row-vector matrix, for random
    rotations and the half-turns where Shepperd's method switches branch. Tolerance 1e-12 (up
    to the sign of q)."""
    rotations = np.concatenate([
        Rotation.random(200, random_state=1).as_matrix(),
        Rotation.from_rotvec(np.pi * np.eye(3)).as_matrix(),
        Rotation.from_rotvec((np.pi - 1e-9) * np.array([[1, 1, 0], [0, 1, 1]]) / np.sqrt(2)).as_matrix(),
    ])
    frames = np.swapaxes(rotations, 1, 2)  # rows: the images of the axes
    ours = quaternions(frames)
    for frame, q in zip(frames, ours):
        g = Gf.Matrix4d(Gf.Matrix3d(*frame.ravel().tolist()), Gf.Vec3d(0.0)).ExtractRotationQuat()
        theirs = np.array([*g.GetImaginary(), g.GetReal()])
        assert abs(abs(np.dot(q, theirs)) - 1.0) < 1e-12
    np.testing.assert_allclose(np.linalg.norm(ours, axis=1), 1.0, atol=1e-15)


def test_quaternions_are_continuous_in_time():
    angle = np.linspace(0.0, 4 * np.pi, 50)  # two full turns about z: q and -q alternate without care
    frames = np.swapaxes(Rotation.from_rotvec(angle[:, None] * [0, 0, 1.0]).as_matrix(), 1, 2)[:, None]
    q = continuous(quaternions(frames))
    assert np.all(np.sum(q[1:] * q[:-1], axis=-1) > 0)


def test_matrices_and_space():
    frames = np.swapaxes(Rotation.random(4, random_state=2).as_matrix(), 1, 2)
    positions = np.random.default_rng(3).normal(size=(4, 3))
    m = matrices(positions, frames)
    local = np.array([0.1, -0.2, 0.3, 1.0])
    np.testing.assert_allclose((local @ m)[:, :3], positions + local[:3] @ frames, atol=1e-15)
    y = Space("Y", 0.01)
    np.testing.assert_allclose(y.points(np.array([1.0, 2.0, 3.0])), [100.0, 300.0, -200.0])
    np.testing.assert_allclose(y.to_ropekit(y.points(positions)), positions, atol=1e-14)


@pytest.mark.parametrize("change, message", [
    ({"format": "abc"}, "format must be one of 'usdc', 'usda', 'usdz', got 'abc'"),
    ({"samples": 0}, "samples must be an integer >= 1, got 0"),
    ({"sides": 2.5}, "sides must be an integer >= 3, got 2.5"),
    ({"up_axis": "X"}, "up_axis must be one of 'Z', 'Y', got 'X'"),
    ({"meters_per_unit": -1.0}, "meters_per_unit must be a positive number, got -1.0"),
    ({"color": (1.0, 2.0, 0.0)}, "color must be three numbers in [0, 1]"),
    ({"skin": 1}, "skin must be true or false, got 1"),
    ({"fps": 0}, "fps must be a positive number, got 0"),
])
def test_bad_options(change, message):
    with pytest.raises(BakeError) as info:
        BakeOptions(**change)
    assert message in str(info.value)


def test_option_changes():
    options = BakeOptions().with_changes(samples=2, sides=None)
    assert options.samples == 2 and options.sides == BakeOptions().sides
    with pytest.raises(BakeError, match="unknown bake option 'side'"):
        BakeOptions().with_changes(side=3)

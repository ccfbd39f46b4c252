"""The Bezier-chain reference centerline (what USD curves are read into)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ropekit.errors import ModelError
from ropekit.model.bezier import BezierCurve, bezier_from_basis

K = 4.0 / 3.0 * math.tan(math.pi / 8.0)  # handle length of the usual 4-segment Bezier circle


def bezier_circle(radius: float) -> np.ndarray:
    """3 control points per quarter: the classic approximation (radius error 2.7e-4 R)."""
    angles = np.arange(4) * math.pi / 2
    ends = radius * np.stack([np.cos(angles), np.sin(angles), np.zeros(4)], axis=1)
    tangents = np.stack([-np.sin(angles), np.cos(angles), np.zeros(4)], axis=1)
    nxt = np.roll(ends, -1, axis=0)
    return np.stack([ends, ends + K * radius * tangents, nxt - K * radius * np.roll(tangents, -1, axis=0)],
                    axis=1).reshape(-1, 3)


def test_closed_chain_is_a_closed_smooth_centerline():
    """The 4-segment Bezier circle of radius 2 as a closed centerline: length 2 pi R and radius R
    within the approximation's 2.7e-4 R, unit tangents along the curve, frames orthonormal and
    continuous across s = L = 0; the curvature is the chain's own."""
    c = BezierCurve(bezier_circle(2.0), up=np.array([0.0, 0.0, 1.0]), is_closed=True)
    assert c.closed and c.length == pytest.approx(4 * math.pi, rel=3e-4)
    s = np.linspace(0.0, c.length, 200, endpoint=False)
    p = c.evaluate(s)
    np.testing.assert_allclose(np.linalg.norm(p.positions, axis=1), 2.0, rtol=3e-4)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", p.frames, p.frames), np.broadcast_to(np.eye(3), (200, 3, 3)),
                               atol=1e-12)
    h = 1e-6
    fd = (c.evaluate(s + h).positions - c.evaluate(s - h).positions) / (2 * h)
    np.testing.assert_allclose(fd, p.frames[:, 0], atol=1e-5)  # arc-length parametrized: |R'| = 1
    wrap = c.evaluate([0.0, c.length])
    np.testing.assert_allclose(wrap.positions[0], wrap.positions[1], atol=1e-12)
    np.testing.assert_allclose(wrap.frames[0], wrap.frames[1], atol=1e-9)
    # curvature at the segment ends (s = k L / 4 by symmetry): the Bezier end-point curvature
    # 2 |(P1 - P0) x (P2 - P1)| / (3 |P1 - P0|^3), against the frames' finite differences (1e-5)
    p0, p1, p2 = bezier_circle(2.0)[:3]
    end = 2 * np.linalg.norm(np.cross(p1 - p0, p2 - p1)) / (3 * np.linalg.norm(p1 - p0) ** 3)
    k = c.evaluate(np.arange(4) * c.length / 4).curvatures
    np.testing.assert_allclose(np.linalg.norm(k, axis=1), end, rtol=1e-5)
    assert end == pytest.approx(0.5, rel=0.03)  # near 1 / R, but the approximation's curvature varies


def test_open_chain_ends_at_its_end_points():
    points = np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0], [4, 1, 0], [5, 0, 0], [6, 0, 0]], dtype=float)
    c = BezierCurve(points)
    np.testing.assert_allclose(c.evaluate([0.0, c.length]).positions, points[[0, -1]], atol=1e-12)


@pytest.mark.parametrize("count, closed", [(5, False), (3, False), (7, True), (3, True)])
def test_control_point_counts(count, closed):
    points = np.random.default_rng(0).normal(size=(count, 3))
    with pytest.raises(ModelError, match="control points"):
        BezierCurve(points, is_closed=closed)


def test_degenerate_chains():
    with pytest.raises(ModelError, match="segment of zero length"):
        BezierCurve(np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 0, 0]], dtype=float))
    with pytest.raises(ModelError, match="finite"):
        BezierCurve(np.array([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0], [3, 0, 0]], dtype=float))
    with pytest.raises(ModelError, match="unknown cubic basis 'hermite'"):
        bezier_from_basis(np.zeros((4, 3)), "hermite", False)
    with pytest.raises(ModelError, match="needs at least 4 control points, got 3"):
        bezier_from_basis(np.zeros((3, 3)), "bspline", False)

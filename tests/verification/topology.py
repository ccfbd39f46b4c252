"""Linking, twist and writhe of closed ribbons (Calugareanu-White: Lk = Tw + Wr).

Independent of ropekit's formulation: writhe is the Gauss double integral over the centerline,
twist the integral of the section frame's rotation rate about the tangent, from sampled points
and frames only.
"""

from __future__ import annotations

import numpy as np


def writhe(points: np.ndarray) -> float:
    """Wr of the closed curve through `points` (n, 3) (the last joins the first), by the Gauss
    double integral Wr = 1/(4 pi) int int (t1 x t2) . (r1 - r2) / |r1 - r2|^3 ds1 ds2 with the
    midpoint rule on the polygon's edges (second order in the edge length)."""
    edges = np.roll(points, -1, axis=0) - points
    mid = points + 0.5 * edges
    d = mid[:, None, :] - mid[None, :, :]
    dist = np.linalg.norm(d, axis=2)
    np.fill_diagonal(dist, np.inf)
    cross = np.cross(edges[:, None, :], edges[None, :, :])
    return float(np.sum(np.einsum("ijk,ijk->ij", cross, d) / dist**3) / (4.0 * np.pi))


def twist(tangents: np.ndarray, normals: np.ndarray) -> float:
    """Tw = 1/(2 pi) sum of the rotation of the section axis `normals` about the tangent from
    each sample to the next (n, 3 each; the last joins the first): the normals are parallel
    transported to the next sample and the angle to its normal is summed."""
    t0, t1 = tangents, np.roll(tangents, -1, axis=0)
    u0, u1 = normals, np.roll(normals, -1, axis=0)
    # parallel transport u0 from t0 to t1: rotate by the smallest rotation taking t0 to t1
    axis = np.cross(t0, t1)
    sin, cos = np.linalg.norm(axis, axis=1), np.einsum("ij,ij->i", t0, t1)
    k = axis / np.maximum(sin, 1e-300)[:, None]
    moved = (u0 * cos[:, None] + np.cross(k, u0) * sin[:, None]
             + k * np.einsum("ij,ij->i", k, u0)[:, None] * (1.0 - cos)[:, None])
    angle = np.arctan2(np.einsum("ij,ij->i", t1, np.cross(moved, u1)), np.einsum("ij,ij->i", moved, u1))
    return float(np.sum(angle) / (2.0 * np.pi))

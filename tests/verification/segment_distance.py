"""Exact distances between straight segments, independent of ropekit's contact code.

The closest points of two segments p0 + s d1 and q0 + t d2 (s, t in [0, 1]) by the clamped
closed form (Ericson, Real-Time Collision Detection, 2005, section 5.1.9), vectorized over pairs.
"""

from __future__ import annotations

import numpy as np


def segment_distances(p0, p1, q0, q1) -> np.ndarray:
    """Distances (n,) between segments p0-p1 and q0-q1, each (n, 3)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.einsum("ij,ij->i", d1, d1)
    e = np.einsum("ij,ij->i", d2, d2)
    f = np.einsum("ij,ij->i", d2, r)
    c = np.einsum("ij,ij->i", d1, r)
    b = np.einsum("ij,ij->i", d1, d2)
    denom = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(denom > 1e-300, np.clip((b * f - c * e) / denom, 0.0, 1.0), 0.0)
        t = np.where(e > 1e-300, (b * s + f) / e, 0.0)
        # t outside [0, 1]: clamp it and recompute s for the clamped t
        t_low, t_high = t < 0.0, t > 1.0
        t = np.clip(t, 0.0, 1.0)
        s = np.where(t_low, np.clip(-c / a, 0.0, 1.0), s)
        s = np.where(t_high, np.clip((b - c) / a, 0.0, 1.0), s)
    gap = (p0 + s[:, None] * d1) - (q0 + t[:, None] * d2)
    return np.linalg.norm(gap, axis=1)


def polyline_min_distance(a: np.ndarray, b: np.ndarray, skip: int = 0) -> float:
    """Smallest distance between the segments of polylines a (n, 3) and b (m, 3); with
    skip > 0 (a == b, one polyline against itself) pairs fewer than `skip` segments apart along
    the line are left out."""
    i, j = np.meshgrid(np.arange(len(a) - 1), np.arange(len(b) - 1), indexing="ij")
    i, j = i.ravel(), j.ravel()
    if skip:
        keep = j - i >= skip
        i, j = i[keep], j[keep]
    if i.size == 0:
        return np.inf
    return float(segment_distances(a[i], a[i + 1], b[j], b[j + 1]).min())


def polyline_self_min_distance(points: np.ndarray, skip: int, reach: float) -> float:
    """Smallest distance between segments of the polyline `points` (n, 3) at least `skip`
    segments apart along it, among those closer than `reach` (inf when none is): candidate
    pairs from a k-d tree of the segment midpoints, then the exact distances."""
    from scipy.spatial import cKDTree

    mid = 0.5 * (points[1:] + points[:-1])
    longest = float(np.linalg.norm(np.diff(points, axis=0), axis=1).max())
    pairs = cKDTree(mid).query_pairs(reach + longest, output_type="ndarray")  # midpoints within reach + a segment
    pairs = pairs[np.abs(pairs[:, 1] - pairs[:, 0]) >= skip]
    if not len(pairs):
        return np.inf
    i, j = pairs[:, 0], pairs[:, 1]
    return float(segment_distances(points[i], points[i + 1], points[j], points[j + 1]).min())

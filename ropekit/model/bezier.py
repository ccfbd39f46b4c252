"""A reference centerline that is a chain of cubic Bezier segments, as DCC tools and USD store
curves; B-spline and Catmull-Rom control points convert to it exactly.

The chain is parametrized by arc length like `Curve` (which it extends): the shape is exactly the
Bezier chain, iz is `up` made normal to the tangent. The chain must be smooth: a corner, where the
tangent turns between segments, has no frame and is rejected.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from .centerline import Curve, arc_quadrature

CORNER_TOLERANCE = 1e-3
"""Largest angle [rad] between the tangents on the two sides of a segment boundary."""


@dataclass(frozen=True, eq=False)
class BezierCurve(Curve):
    """Cubic Bezier chain through `points`: 3 m + 1 control points for m segments (open), or 3 m
    with the last segment running back to the first point (`is_closed`)."""

    def __post_init__(self) -> None:
        from scipy.interpolate import BPoly

        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or not np.all(np.isfinite(pts)):
            raise ModelError("Bezier control points must be a list of finite [x, y, z] points")
        step_ok = len(pts) % 3 == 0 if self.is_closed else len(pts) % 3 == 1
        if len(pts) < (6 if self.is_closed else 4) or not step_ok:
            raise ModelError(f"a {'closed' if self.is_closed else 'open'} cubic Bezier chain needs "
                             f"{'3 m' if self.is_closed else '3 m + 1'} control points (m segments), got {len(pts)}")
        chain = np.vstack([pts, pts[:1]]) if self.is_closed else pts
        control = np.stack([chain[0:-1:3], chain[1::3], chain[2::3], chain[3::3]])  # (4, m, 3)
        scale = float(np.max(np.ptp(chain, axis=0)))
        if scale <= 0 or np.any(np.linalg.norm(control[3] - control[0], axis=1) <= 1e-12 * scale):
            raise ModelError("the Bezier chain has a segment of zero length: the centerline is degenerate")
        _check_smooth(control, self.is_closed)
        t = np.arange(control.shape[1] + 1, dtype=float)  # one unit of parameter per segment
        self._parametrize(BPoly(control, t), arc_quadrature(t), pts)


def _check_smooth(control: np.ndarray, closed: bool) -> None:
    """Reject zero-length handles (no tangent at a segment end) and corners between segments."""
    p0, p1, p2, p3 = control
    start, end = p1 - p0, p3 - p2  # tangents at the segment ends (a third of the derivative)
    scale = np.linalg.norm(p3 - p0, axis=1)
    for name, handle in (("first", start), ("second", end)):
        short = np.linalg.norm(handle, axis=1) <= 1e-9 * scale
        if np.any(short):
            raise ModelError(f"the {name} handle of Bezier segment {int(np.argmax(short))} has zero length: "
                             "a rod's centerline needs a tangent everywhere")
    before, after = (end, np.roll(start, -1, axis=0)) if closed else (end[:-1], start[1:])
    if len(before):
        cos = np.einsum("ij,ij->i", before, after) / (np.linalg.norm(before, axis=1) * np.linalg.norm(after, axis=1))
        worst = int(np.argmin(cos))
        if cos[worst] < np.cos(CORNER_TOLERANCE):
            angle = np.degrees(np.arccos(np.clip(cos[worst], -1.0, 1.0)))
            raise ModelError(f"the Bezier chain has a corner at the end of segment {worst} (its tangent "
                             f"turns by {angle:.3g} degrees): a rod's centerline must be smooth")


def bezier_from_basis(points: np.ndarray, basis: str, periodic: bool) -> np.ndarray:
    """Bezier control points (as BezierCurve takes them) of a uniform cubic "bspline" or
    "catmullRom" curve with control points `points` (n, 3); "bezier" points pass through."""
    p = np.asarray(points, dtype=float)
    if basis == "bezier":
        return p
    if basis not in ("bspline", "catmullRom"):
        raise ModelError(f"unknown cubic basis {basis!r}; expected 'bezier', 'bspline' or 'catmullRom'")
    n = len(p)
    if n < (3 if periodic else 4):
        raise ModelError(f"a {basis} curve needs at least {3 if periodic else 4} control points, got {n}")
    first = np.arange(n) if periodic else np.arange(n - 3)  # each segment uses points i .. i + 3
    a, b, c, d = (p[(first + k) % n] for k in range(4))
    if basis == "bspline":
        segments = [(a + 4 * b + c) / 6, (2 * b + c) / 3, (b + 2 * c) / 3, (b + 4 * c + d) / 6]
    else:  # Catmull-Rom: the segment runs from b to c with tangents (c - a) / 2 and (d - b) / 2
        segments = [b, b + (c - a) / 6, c - (d - b) / 6, c]
    chain = np.stack(segments[:3], axis=1).reshape(-1, 3)  # (3 m, 3): each segment but its end point
    return chain if periodic else np.vstack([chain, segments[3][-1:]])

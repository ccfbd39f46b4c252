"""Control points of a sampled rod for each BasisCurves basis a bake writes.

Every kind passes through the rod's samples r_i (evenly spaced in reference arc length, h
apart) and leaves its ends along the element's own derivative r' = (1 + e) i1:

- "bezier": one cubic segment per sample interval, its inner points r_i +- h r'_i / 3
  (sampling.bezier_points; a straight element's Hermite cubic exactly);
- "catmullRom": the samples themselves, each interior tangent (r_(i+1) - r_(i-1)) / 2 per
  segment; an open rod gets one phantom point beyond each end, r_1 - 2 h r'_0 and
  r_(n-2) + 2 h r'_(n-1), so that its first and last segments start and end on the rod's ends
  with their true tangents (USD's nonperiodic catmullRom draws no segment to its first and last
  points). Error O(h^3);
- "bspline": the uniform cubic B-spline that interpolates the samples, with the end tangents
  h r' (the complete cubic spline through them, written in B-spline form). Its control points
  solve (c_(i-1) + 4 c_i + c_(i+1)) / 6 = r_i, with one phantom beyond each end of an open rod.
  Error O(h^4);
- "linear": the samples.

The written curves are affine in these points, so a blend of several strands' points is the
blended curve (render strands) and a translation moves the curve with them.
"""

from __future__ import annotations

import numpy as np

from ..errors import BakeError
from .sampling import RodSamples, bezier_points


def curve_points(samples: RodSamples, kind: str, positions: np.ndarray | None = None,
                 tangents: np.ndarray | None = None) -> np.ndarray:
    """Control points (..., m, 3) [m] of `kind` ("bezier", "catmullRom", "bspline" or
    "linear") for the samples' positions (..., n, 3) and derivatives r' (..., n, 3) [-] (by
    default the samples' own, every time sample). Every kind's first segment starts at the first
    sample, so per-sample ("varying") values line up with the samples."""
    r = samples.positions if positions is None else positions
    if kind == "linear":
        return r
    dr = samples.tangents if tangents is None else tangents
    if kind == "bezier":
        return bezier_points(samples, r, dr)
    if kind not in ("catmullRom", "bspline"):
        raise ValueError(f"unknown curve kind {kind!r}")
    if samples.closed and len(samples.s) < 3:
        raise BakeError(f"rod {samples.rod!r}: a closed {kind} curve needs at least 3 samples; "
                        "bake more samples per element")
    h = samples.spacing
    # the derivatives per segment at the ends (a uniform basis steps one sample interval a segment)
    start, end = h[0] * dr[..., 0, :], h[-1] * dr[..., -1, :]
    points = catmull_rom_points if kind == "catmullRom" else bspline_points
    return points(r, start, end, samples.closed)


def catmull_rom_points(r: np.ndarray, start: np.ndarray, end: np.ndarray, closed: bool) -> np.ndarray:
    """Catmull-Rom control points through the points r (..., n, 3): closed, r with its last
    point first (USD's segment i runs from control point i + 1 to i + 2); open, r with a phantom
    point before and after it that gives the first and last segments the derivatives `start`
    and `end` (..., 3) at the curve's ends."""
    if closed:
        return np.roll(r, 1, axis=-2)
    return _with_phantoms(r, start, end)


def bspline_points(r: np.ndarray, start: np.ndarray, end: np.ndarray, closed: bool) -> np.ndarray:
    """Uniform cubic B-spline control points whose curve passes through r (..., n, 3) at its
    segment ends: closed, n points (rolled as catmull_rom_points's); open, n + 2 (a phantom at
    each end), with the derivatives `start` and `end` (..., 3) at the curve's ends."""
    n = r.shape[-2]
    if closed:
        # circulant (1, 4, 1) / 6: diagonal in Fourier space, its eigenvalues (4 + 2 cos) / 6 >= 1 / 3
        eigenvalues = (4.0 + 2.0 * np.cos(2.0 * np.pi * np.arange(n // 2 + 1) / n)) / 6.0
        c = np.fft.irfft(np.fft.rfft(r, axis=-2) / eigenvalues[:, None], n=n, axis=-2)
        return np.roll(c, 1, axis=-2)
    from scipy.linalg import solve_banded

    # the end conditions (c_1 - c_-1) / 2 = start and (c_n - c_(n-2)) / 2 = end eliminate the
    # phantoms and leave a tridiagonal system for c_0 .. c_(n-1): rows (4, 2) / 6 and (2, 4) / 6
    # at its ends, (1, 4, 1) / 6 inside, every strand's and time sample's right-hand sides at once
    rhs = 6.0 * r
    rhs[..., 0, :] += 2.0 * start
    rhs[..., -1, :] -= 2.0 * end
    bands = np.ones((3, n))  # superdiagonal, diagonal, subdiagonal (solve_banded's layout)
    bands[1] = 4.0
    bands[0, 1] = bands[2, -2] = 2.0  # an open curve has n >= 2 samples (an element's two ends)
    columns = np.moveaxis(rhs, -2, 0)
    c = np.moveaxis(solve_banded((1, 1), bands, columns.reshape(n, -1)).reshape(columns.shape), 0, -2)
    return _with_phantoms(c, start, end)


def _with_phantoms(points: np.ndarray, start: np.ndarray, end: np.ndarray) -> np.ndarray:
    """points (..., n, 3) with a phantom before and after them, c_-1 = c_1 - 2 start and
    c_n = c_(n-2) + 2 end: both bases' curves then leave their end points with the derivatives
    `start` and `end` (..., 3), (c_1 - c_-1) / 2 and (c_n - c_(n-2)) / 2."""
    before = points[..., 1, :] - 2.0 * start
    after = points[..., -2, :] + 2.0 * end
    return np.concatenate([before[..., None, :], points, after[..., None, :]], axis=-2)


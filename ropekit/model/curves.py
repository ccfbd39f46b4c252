"""Many centerlines evaluated at once: a groom's thousands of strands, each a Curve, in one
vectorized pass over all their points instead of one pass of numpy calls per strand, whose
per-call overhead was the cost (1,000 strands: one model's quadrature points took 1.0 s one strand
at a time, 0.25 s together).

The values are those of each centerline's own `evaluate`, to the bit: the splines are evaluated
by the arithmetic of scipy's PPoly (the same sums in the same order), and the frames and
curvatures by the same numpy operations as Curve._evaluate, on the stacked points.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from numba import njit

from .centerline import Centerline, Curve, CurvePoints, _curvatures, _rolled

__all__ = ["arc_speeds", "evaluate_centerlines", "unit_tangents"]


@njit(cache=True, nogil=True, inline="always")
def _interval(x, v, hint):
    """scipy PPoly's piece for v among the increasing breakpoints x: the last i with x[i] <= v,
    within 0 .. len(x) - 2; `hint` first (consecutive points mostly share a piece)."""
    n = x.size
    if v >= x[n - 1]:
        return n - 2
    if 0 <= hint < n - 1 and x[hint] <= v < x[hint + 1]:
        return hint
    return min(max(np.searchsorted(x, v, side="right") - 1, 0), n - 2)


@njit(cache=True, nogil=True, inline="always")
def _piece(breaks, first, last, o, v, hint):
    """(i, piece, dx) of polynomial o at v: the piece scipy's PPoly takes (_interval, from
    `hint`), its index among all the stacked pieces, and v's offset from its start."""
    x = breaks[first[o]:last[o]]
    i = _interval(x, v, hint)
    return i, first[o] - o + i, v - x[i]


@njit(cache=True, nogil=True)
def _piecewise(breaks, coefficients, first, last, owner, t, nu, out):
    """out[p] = the nu-th derivative (nu < 4) at t[p] of piecewise polynomial owner[p], whose
    breakpoints are breaks[first[o]:last[o]] and whose pieces' coefficients, highest power
    first, are coefficients[:, first[o] - o + i] for its piece i: scipy's PPoly evaluation (the
    piece where searchsorted(x, t, "right") - 1 puts t, the ends' pieces beyond the ends, the
    powers summed from the lowest), so the same values to the bit."""
    order = coefficients.shape[0]
    i, previous = -1, -1
    for p in range(t.size):
        o = owner[p]
        i, piece, dx = _piece(breaks, first, last, o, t[p], i if o == previous else -1)
        previous = o
        for d in range(coefficients.shape[2]):
            res = 0.0
            z = 1.0
            for kp in range(nu, order):
                factor = 1.0
                for j in range(kp - nu + 1, kp + 1):
                    factor *= j
                res = res + coefficients[order - 1 - kp, piece, d] * z * factor
                z *= dx
            out[p, d] = res


@njit(cache=True, nogil=True)
def _speeds(breaks, coefficients, first, last, owner, t, out):
    """out[p] = |dR/dt| at t[p] of cubic spline owner[p] (_piecewise with nu = 1, three value
    dimensions, and numpy's norm: sqrt((x^2 + y^2) + z^2)), without the (n, 3) derivatives."""
    i, previous = -1, -1
    for p in range(t.size):
        o = owner[p]
        i, piece, dx = _piece(breaks, first, last, o, t[p], i if o == previous else -1)
        previous = o
        total = 0.0
        for d in range(3):  # _piecewise's terms, in its order
            res = coefficients[2, piece, d] * 1.0 * 1.0
            res = res + coefficients[1, piece, d] * dx * 2.0
            res = res + coefficients[0, piece, d] * (dx * dx) * 3.0
            total = total + res * res
        out[p] = np.sqrt(total)


class _Pieces:
    """Piecewise polynomials (scipy PPoly, one value dimension each) stacked for _piecewise."""

    def __init__(self, polynomials: Sequence) -> None:
        counts = np.array([len(p.x) for p in polynomials], dtype=np.int64)
        self.last = np.cumsum(counts)
        self.first = self.last - counts
        self.breaks = np.concatenate([p.x for p in polynomials])
        self.coefficients = np.concatenate([p.c.reshape(p.c.shape[0], p.c.shape[1], -1) for p in polynomials],
                                           axis=1)

    def __call__(self, owner: np.ndarray, t: np.ndarray, nu: int = 0) -> np.ndarray:
        out = np.empty((t.size, self.coefficients.shape[2]))
        _piecewise(self.breaks, self.coefficients, self.first, self.last, owner, t, nu, out)
        return out


def _batchable(centerline: Centerline) -> bool:
    """A Curve, whose spline is a PPoly (a cubic spline through points; a Bezier curve's
    Bernstein polynomials are evaluated by the curve itself)."""
    return type(centerline) is Curve


def evaluate_centerlines(centerlines: Sequence[Centerline], s: Sequence[np.ndarray]) -> list[CurvePoints]:
    """centerlines[i].evaluate(s[i]) for every i, the Curves among them in one pass."""
    out: list[CurvePoints | None] = [None] * len(centerlines)
    curves = [i for i, c in enumerate(centerlines) if _batchable(c)]
    for i, c in enumerate(centerlines):
        if not _batchable(c):
            out[i] = c.evaluate(s[i])
    if curves:
        arcs = [np.atleast_1d(np.asarray(s[i], dtype=float)) for i in curves]
        points = _evaluate_curves([centerlines[i] for i in curves], arcs)
        for i, p in zip(curves, points):
            out[i] = p
    return out


def _evaluate_curves(curves: list[Curve], arcs: list[np.ndarray]) -> list[CurvePoints]:
    """Curve._evaluate of each curve at its arc lengths, as one array computation (the same
    stencil of frames for the curvatures and their rates)."""
    counts = np.array([len(a) for a in arcs])
    owner = np.repeat(np.arange(len(curves)), counts)
    s = np.concatenate(arcs)
    lengths = np.array([c.length for c in curves])
    closed = np.array([c.closed for c in curves])
    up = np.array([c.up for c in curves])
    spline, t_of_s = _Pieces([c._spline for c in curves]), _Pieces([c._t_of_s for c in curves])

    def param(sigma, who):  # Curve._param
        return t_of_s(who, np.where(closed[who], np.mod(sigma, lengths[who]), sigma))[:, 0]

    length = lengths[owner]
    s_in = np.where(closed[owner], s, np.clip(s, 1e-4 * length, (1.0 - 1e-4) * length))
    h, hk = 1e-4 * length, 1e-6 * length
    centers = (s_in, s_in + h, s_in - h)
    stencil = np.concatenate([s] + [c + d for c in centers for d in (0.0, hk, -hk)])
    who = np.tile(owner, 10)
    d = spline(who, param(stencil, who), 1)  # Curve._frames
    ix = d / np.linalg.norm(d, axis=1)[:, None]
    u = up[who]
    iz = u - (ix[:, 0] * u[:, 0] + ix[:, 1] * u[:, 1] + ix[:, 2] * u[:, 2])[:, None] * ix
    iz /= np.linalg.norm(iz, axis=1)[:, None]
    frames = np.stack([ix, np.cross(iz, ix), iz], axis=1)
    n = len(s)
    at_s, stencils = frames[:n], frames[n:].reshape(3, 3, n, 3, 3)
    k, kp, km = (_curvatures(f, hk) for f in stencils)
    dk = (kp - km) / (2.0 * h)[:, None]
    positions = spline(owner, param(s, owner), 0)
    bounds = np.concatenate([[0], np.cumsum(counts)])
    return [_rolled(c.section_roll, positions[a:b], at_s[a:b], k[a:b], dk[a:b])
            for c, a, b in zip(curves, bounds[:-1], bounds[1:])]


def arc_speeds(splines: Sequence, quadratures: Sequence[tuple]) -> list[tuple[np.ndarray, np.ndarray]]:
    """For each cubic spline (a PPoly of R(t)) and its arc_quadrature, |dR/dt| at the
    quadrature's points (m - 1, 8) and sub-interval ends (m,): what Curve._parametrize
    evaluates, for many curves in one pass."""
    at = [np.concatenate([tq.ravel(), sub]) for sub, tq, _ in quadratures]
    counts = np.array([len(a) for a in at])
    pieces = _Pieces(splines)
    speed = np.empty(counts.sum())
    _speeds(pieces.breaks, pieces.coefficients, pieces.first, pieces.last, np.repeat(np.arange(len(at)), counts),
            np.concatenate(at), speed)
    bounds = np.concatenate([[0], np.cumsum(counts)])
    out = []
    for (sub, tq, _), a in zip(quadratures, bounds[:-1]):
        inner = a + tq.size
        out.append((speed[a:inner].reshape(tq.shape), speed[inner:inner + sub.size]))
    return out


def unit_tangents(curves: Sequence[Curve], s: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Curve._tangent of each (open) curve at its arc lengths s, in one pass."""
    counts = np.array([len(a) for a in s])
    owner = np.repeat(np.arange(len(curves)), counts)
    t = _Pieces([c._t_of_s for c in curves])(owner, np.concatenate(s))[:, 0]
    d = _Pieces([c._spline for c in curves])(owner, t, 1)
    ix = d / np.linalg.norm(d, axis=1)[:, None]
    return np.split(ix, np.cumsum(counts)[:-1])

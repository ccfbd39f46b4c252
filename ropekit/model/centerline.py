"""Reference centerlines R(s) with frames (ix, iy, iz)(s) and initial curvatures k(s) (Eq. 1-2).

Every centerline is parametrized by arc length s in [0, length] [m]. `evaluate(s)` returns the
positions (n, 3), the frames (n, 3, 3) with rows ix, iy, iz in global components (the matrix
T0 of Eq. 1b), the curvatures k = (k1, k2, k3) (n, 3) [1/m] with d/ds {ix, iy, iz} = K0 {ix, iy,
iz} (Eq. 2a), and dk/ds (n, 3) [1/m^2]. `section_roll` [rad] turns the section about ix.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np

from ..errors import ModelError


class CurvePoints(NamedTuple):
    positions: np.ndarray  # (n, 3) [m]
    frames: np.ndarray  # (n, 3, 3), rows ix, iy, iz
    curvatures: np.ndarray  # (n, 3) [1/m]
    curvature_rates: np.ndarray  # (n, 3) [1/m^2]


def _vector(value, name: str) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ModelError(f"{name} must be three finite numbers, got {value!r}")
    return v


def _unit(value, name: str) -> np.ndarray:
    v = _vector(value, name)
    n = np.linalg.norm(v)
    if n < 1e-12:
        raise ModelError(f"{name} must be a non-zero vector, got {value!r}")
    return v / n


def _normal_to(axis: np.ndarray, up: np.ndarray, name: str) -> np.ndarray:
    """`up` made normal to the unit vector `axis`; fails when they are parallel."""
    z = up - np.dot(up, axis) * axis
    n = np.linalg.norm(z)
    if n < 1e-6 * np.linalg.norm(up):
        raise ModelError(f"{name} is parallel to the centerline's tangent; choose another")
    return z / n


def _rolled(section_roll: float, r: np.ndarray, t0: np.ndarray, k: np.ndarray, dk: np.ndarray) -> CurvePoints:
    """A centerline's points with its section turned by `section_roll` [rad] about ix."""
    if section_roll:
        c, sn = math.cos(section_roll), math.sin(section_roll)
        t0 = t0.copy()
        iy, iz = t0[:, 1].copy(), t0[:, 2].copy()
        t0[:, 1], t0[:, 2] = c * iy + sn * iz, -sn * iy + c * iz
        # the Darboux vector is unchanged; only its components along iy, iz turn
        k, dk = k.copy(), dk.copy()
        for arr in (k, dk):
            y, z = arr[:, 1].copy(), arr[:, 2].copy()
            arr[:, 1], arr[:, 2] = c * y + sn * z, -sn * y + c * z
    return CurvePoints(r, t0, k, dk)


def _curvatures(frames: np.ndarray, h) -> np.ndarray:
    """k (n, 3) from the frames (3, n, 3, 3) at s, s + h and s - h (Eq. 2a by central
    differences); h a step [m] or one per point (n,)."""
    f, fp, fm = frames
    d = (fp - fm) / (2.0 * np.asarray(h))[..., None, None]  # d/ds of rows ix, iy, iz
    k1 = np.einsum("ij,ij->i", d[:, 1], f[:, 2])
    k2 = -np.einsum("ij,ij->i", d[:, 0], f[:, 2])
    k3 = np.einsum("ij,ij->i", d[:, 0], f[:, 1])
    return np.stack([k1, k2, k3], axis=1)


@dataclass(frozen=True, eq=False)
class Centerline:
    """Base class: subclasses give `length`, `closed` and `_evaluate(s)` before the roll."""

    section_roll: float = field(default=0.0, kw_only=True)

    length: float = field(init=False, default=0.0)
    closed: bool = field(init=False, default=False)

    def evaluate(self, s) -> CurvePoints:
        s = np.atleast_1d(np.asarray(s, dtype=float))
        return _rolled(self.section_roll, *self._evaluate(s))

    def _evaluate(self, s: np.ndarray):  # pragma: no cover - abstract
        raise NotImplementedError

    def _set(self, **values) -> None:
        for key, value in values.items():
            object.__setattr__(self, key, value)


@dataclass(frozen=True, eq=False)
class Line(Centerline):
    """Straight line from `start` to `end`; `iz` is `up` made normal to the line."""

    start: np.ndarray
    end: np.ndarray
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))

    def __post_init__(self) -> None:
        start, end = _vector(self.start, "start"), _vector(self.end, "end")
        length = float(np.linalg.norm(end - start))
        if length <= 0:
            raise ModelError("line start and end coincide: the centerline is degenerate")
        ix = (end - start) / length
        iz = _normal_to(ix, _vector(self.up, "up"), "up")
        self._set(start=start, end=end, length=length, _frame=np.array([ix, np.cross(iz, ix), iz]))

    def _evaluate(self, s):
        n = len(s)
        r = self.start + s[:, None] * self._frame[0]
        return r, np.broadcast_to(self._frame, (n, 3, 3)).copy(), np.zeros((n, 3)), np.zeros((n, 3))


@dataclass(frozen=True, eq=False)
class Arc(Centerline):
    """Circular arc from `start` heading along `tangent`, turning right-handedly about `normal`
    by `angle` [rad]; iz = normal, k3 = 1 / radius."""

    start: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    radius: float
    angle: float

    def __post_init__(self) -> None:
        start = _vector(self.start, "start")
        iz = _unit(self.normal, "normal")
        t = _vector(self.tangent, "tangent")
        if abs(np.dot(_unit(t, "tangent"), iz)) > 1e-6:
            raise ModelError("arc tangent must be normal to the arc's normal")
        ix0 = _normal_to(iz, t, "tangent")
        if not (self.radius > 0 and math.isfinite(self.radius)):
            raise ModelError(f"arc radius must be positive, got {self.radius!r}")
        if not (self.angle > 0 and math.isfinite(self.angle)):
            raise ModelError(f"arc angle must be positive, got {self.angle!r}")
        self._set(start=start, normal=iz, tangent=ix0, length=float(self.radius * self.angle))

    def _evaluate(self, s):
        th = s / self.radius
        ix0, iz = self.tangent, self.normal
        iy0 = np.cross(iz, ix0)
        c, sn = np.cos(th)[:, None], np.sin(th)[:, None]
        r = self.start + self.radius * (sn * ix0 + (1.0 - c) * iy0)
        ix = c * ix0 + sn * iy0
        iy = -sn * ix0 + c * iy0
        frames = np.stack([ix, iy, np.broadcast_to(iz, ix.shape)], axis=1)
        k = np.zeros((len(s), 3))
        k[:, 2] = 1.0 / self.radius
        return r, frames, k, np.zeros_like(k)


@dataclass(frozen=True, eq=False)
class Circle(Arc):
    """Closed circle: s = 0 at center + radius * start_direction, running right-handedly about
    `normal`; iz = normal. A ring is one closed rod."""

    def __init__(self, center, radius: float, normal, start_direction, *, section_roll: float = 0.0):
        n = _unit(normal, "normal")
        d0 = _normal_to(n, _vector(start_direction, "start_direction"), "start_direction")
        if not (radius > 0 and math.isfinite(radius)):
            raise ModelError(f"circle radius must be positive, got {radius!r}")
        super().__init__(
            start=_vector(center, "center") + radius * d0, tangent=np.cross(n, d0), normal=n,
            radius=float(radius), angle=2.0 * math.pi, section_roll=section_roll,
        )
        self._set(closed=True, center=_vector(center, "center"))


@dataclass(frozen=True, eq=False)
class Helix(Centerline):
    """Helix about `axis` through `center`: R = c + r (cos t d0 + sin t (a x d0)) + pitch t/(2 pi) a.

    Frenet frame: ix tangent, iy toward the axis, iz binormal; k = (torsion, 0, curvature),
    both constant. Negative `pitch` gives a left-handed helix. `turns` may be fractional.
    """

    center: np.ndarray
    axis: np.ndarray
    radius: float
    pitch: float
    turns: float
    start_direction: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))

    def __post_init__(self) -> None:
        a = _unit(self.axis, "axis")
        d0 = _normal_to(a, _vector(self.start_direction, "start_direction"), "start_direction")
        for key in ("radius", "turns"):
            v = getattr(self, key)
            if not (v > 0 and math.isfinite(v)):
                raise ModelError(f"helix {key} must be positive, got {v!r}")
        if not math.isfinite(self.pitch):
            raise ModelError(f"helix pitch must be finite, got {self.pitch!r}")
        c = self.pitch / (2.0 * math.pi)
        sigma = math.hypot(self.radius, c)
        self._set(center=_vector(self.center, "center"), axis=a, start_direction=d0,
                  length=float(2.0 * math.pi * self.turns * sigma), _c=c, _sigma=sigma)

    def _evaluate(self, s):
        r0, c, sigma = self.radius, self._c, self._sigma
        d0, a = self.start_direction, self.axis
        e2 = np.cross(a, d0)
        th = (s / sigma)[:, None]
        radial = np.cos(th) * d0 + np.sin(th) * e2
        r = self.center + r0 * radial + c * th * a
        ix = (r0 * (-np.sin(th) * d0 + np.cos(th) * e2) + c * a) / sigma
        iy = -radial
        frames = np.stack([ix, iy, np.cross(ix, iy)], axis=1)
        k = np.tile([c / sigma**2, 0.0, r0 / sigma**2], (len(s), 1))
        return r, frames, k, np.zeros_like(k)


GAUSS_8 = np.polynomial.legendre.leggauss(8)
"""8-point Gauss-Legendre points and weights on [-1, 1], for a curve's arc length."""


def arc_quadrature(t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where a curve's arc length s(t) is integrated: 8-point Gauss on 32 sub-intervals per
    segment of its breakpoints t. Returns the sub-interval ends (m,), the Gauss points
    (m - 1, 8) and the sub-intervals' half widths (m - 1,)."""
    sub = np.linspace(t[0], t[-1], 32 * (len(t) - 1) + 1)
    mid, half = 0.5 * (sub[1:] + sub[:-1]), 0.5 * np.diff(sub)
    return sub, mid[:, None] + half[:, None] * GAUSS_8[0], half


def _hermite(x: np.ndarray, y: np.ndarray, dydx: np.ndarray):
    """The cubic Hermite interpolant of values y and slopes dydx at increasing x (n,), as a
    scipy PPoly: CubicHermiteSpline's coefficients, without its checks of the input (a fifth
    of a groom strand's construction)."""
    from scipy.interpolate import PPoly

    dx = np.diff(x)
    slope = np.diff(y) / dx
    t = (dydx[:-1] + dydx[1:] - 2 * slope) / dx
    return PPoly.construct_fast(np.stack((t / dx, (slope - dydx[:-1]) / dx - t, dydx[:-1], y[:-1])), x)


def _spline_points(points, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """A curve's points (the first repeated at the end when closed) and their chord-length
    parameters, checked."""
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise ModelError("curve points must be a list of at least two [x, y, z] points")
    if closed:
        pts = np.vstack([pts, pts[:1]])
    chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    if np.any(chords <= 1e-12 * max(chords.max(), 1e-300)):
        raise ModelError("curve has repeated consecutive points: the centerline is degenerate")
    if closed and len(pts) < 4:
        raise ModelError("a closed curve needs at least three distinct points")
    return pts, np.concatenate([[0.0], np.cumsum(chords)])


@dataclass(frozen=True, eq=False)
class Curve(Centerline):
    """Smooth curve through `points` (a cubic spline in chord length, re-parametrized by arc
    length); iz is `up` made normal to the tangent. `closed` joins the last point to the first
    with a periodic spline."""

    points: np.ndarray
    up: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    is_closed: bool = False

    def __post_init__(self) -> None:
        from scipy.interpolate import CubicSpline

        pts, t = _spline_points(self.points, self.is_closed)
        spline = CubicSpline(t, pts, bc_type="periodic" if self.is_closed else "not-a-knot")
        self._parametrize(spline, arc_quadrature(t), pts)

    @classmethod
    def through(cls, points: Sequence[np.ndarray], ups: Sequence[np.ndarray]) -> list[Curve]:
        """Curve(points[i], ups[i]) for every i (open curves), their splines evaluated in one
        pass for all of them (model.curves): the same curves to the bit, a groom's strands in a
        fraction of the time."""
        from scipy.interpolate import CubicSpline

        from .curves import arc_speeds, unit_tangents

        if not len(points):
            return []
        prepared = [_spline_points(p, False) for p in points]
        splines = [CubicSpline(t, pts) for pts, t in prepared]
        quadratures = [arc_quadrature(t) for _, t in prepared]
        curves = []
        for (pts, _), spline, up, quadrature, speeds in zip(prepared, splines, ups, quadratures,
                                                            arc_speeds(splines, quadratures)):
            curve = object.__new__(cls)  # the fields __init__ would set, then what __post_init__ computes
            curve._set(points=pts, up=up, is_closed=False, section_roll=0.0)
            curve._parametrize(spline, quadrature, pts, speeds, check=False)
            curves.append(curve)
        probes = [c._probe() for c in curves]
        for curve, ix in zip(curves, unit_tangents(curves, probes)):
            curve._check_up(ix)
        return curves

    def _parametrize(self, spline, quadrature, pts: np.ndarray, speeds=None, check: bool = True) -> None:
        """Take `spline`(t, nu), piecewise cubic with breakpoints t, as the curve: its arc-length
        parametrization (from `quadrature`, arc_quadrature(t)), its length, and (`check`) the
        check of `up` against its tangent. `speeds`: |dR/dt| at the quadrature's points and
        sub-interval ends, if computed already."""
        sub, tq, half = quadrature
        if speeds is None:
            speeds = np.linalg.norm(spline(tq, 1), axis=-1), np.linalg.norm(spline(sub, 1), axis=1)
        speed, speed_at_sub = speeds
        s_table = np.concatenate([[0.0], np.cumsum((speed * GAUSS_8[1]).sum(axis=1) * half)])
        self._set(
            points=pts, up=_vector(self.up, "up"), length=float(s_table[-1]), closed=bool(self.is_closed),
            # t(s) with its exact derivative dt/ds = 1 / |dR/dt|, so |dR/ds| = 1 to ~1e-6
            _spline=spline, _t_of_s=_hermite(s_table, sub, 1.0 / speed_at_sub),
        )
        if check:
            self._check_up(self._tangent(self._probe()))

    def _probe(self) -> np.ndarray:
        """Where the tangent is checked against `up`: 16 points per spline point."""
        return np.linspace(0.0, self.length, 16 * len(self.points))

    def _check_up(self, ix: np.ndarray) -> None:
        up = self.up
        if np.min(np.linalg.norm(up - (ix @ up)[:, None] * ix, axis=1)) < 1e-3 * np.linalg.norm(up):
            raise ModelError("curve tangent becomes parallel to `up`; choose another up vector")

    def _param(self, s):
        return self._t_of_s(np.mod(s, self.length) if self.closed else s)

    def _tangent(self, s):
        d = self._spline(self._param(s), 1)
        return d / np.linalg.norm(d, axis=1)[:, None]

    def _frames(self, s):
        ix = self._tangent(s)
        up = self.up
        # the dot written out, not ix @ up (BLAS), so that model.curves' stacked curves match it to the bit
        iz = up - (ix[:, 0] * up[0] + ix[:, 1] * up[1] + ix[:, 2] * up[2])[:, None] * ix
        iz /= np.linalg.norm(iz, axis=1)[:, None]
        return np.stack([ix, np.cross(iz, ix), iz], axis=1)

    def _evaluate(self, s):
        if not self.closed:
            # keep the finite differences inside the spline's range
            s_in = np.clip(s, 1e-4 * self.length, (1.0 - 1e-4) * self.length)
        else:
            s_in = s
        h, hk = 1e-4 * self.length, 1e-6 * self.length
        # the frames at s, and for k at s_in and s_in +- h (dk/ds) the frames at +- hk about
        # each: one spline evaluation of all ten (a groom evaluates thousands of short curves,
        # where numpy's per-call overhead is the cost)
        centers = (s_in, s_in + h, s_in - h)
        stencil = np.concatenate([s] + [c + d for c in centers for d in (0.0, hk, -hk)])
        frames = self._frames(stencil)
        at_s, stencils = frames[: len(s)], frames[len(s):].reshape(3, 3, len(s), 3, 3)
        k, kp, km = (_curvatures(f, hk) for f in stencils)
        dk = (kp - km) / (2.0 * h)
        return self._spline(self._param(s)), at_s, k, dk

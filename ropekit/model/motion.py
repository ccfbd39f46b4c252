"""Prescribed rigid motions of supports (drivers): spins and keyframed poses.

A motion maps time t [s] to a rigid pose: a rotation (scipy Rotation, applied to the held
section frame) and the position [m] of the held point, with their first and second time
derivatives available through finite differences of smooth interpolants. Supports stay affine
in the unknowns at every time (DESIGN.md): only the right-hand side and the held directions
change with t.

scipy.spatial.transform is imported where a rotation is made, not with the module: it takes
0.2 s, which every command and every batch worker would pay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ModelError

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation


def _times(values, what: str) -> np.ndarray:
    t = np.asarray(values, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ModelError(f"{what} must be at least two increasing finite times, got {values!r}")
    return t


_EYE = np.eye(3)


@dataclass(frozen=True, eq=False)
class Spin:
    """Rotation about `axis` (global, through the held point) by angle(t) [rad].

    Either a constant angular acceleration, omega(t) = omega0 + alpha t [rad/s, rad/s^2], or a
    table of angular speeds `omega` at `times`, interpolated smoothly (PCHIP, no overshoot) and
    integrated exactly. Before the first table time the speed is the first value.
    """

    axis: np.ndarray
    omega0: float = 0.0
    alpha: float = 0.0
    times: np.ndarray | None = None
    omega: np.ndarray | None = None

    def __post_init__(self) -> None:
        axis = np.asarray(self.axis, dtype=float)
        if axis.shape != (3,) or not np.all(np.isfinite(axis)) or np.linalg.norm(axis) < 1e-12:
            raise ModelError(f"spin axis must be a non-zero vector, got {self.axis!r}")
        object.__setattr__(self, "axis", axis / np.linalg.norm(axis))
        k = self.axis
        object.__setattr__(self, "_cross", np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]]))
        object.__setattr__(self, "_outer", np.outer(k, k))
        if (self.times is None) != (self.omega is None):
            raise ModelError("a spin table needs both `times` and `omega`")
        if self.times is not None:
            t = _times(self.times, "spin times")
            w = np.asarray(self.omega, dtype=float)
            if w.shape != t.shape or not np.all(np.isfinite(w)):
                raise ModelError("spin omega must have one finite speed per time")
            from scipy.interpolate import PchipInterpolator  # on use: the package costs 0.4 s to import

            speed = PchipInterpolator(t, w, extrapolate=True)
            object.__setattr__(self, "_angle_table", speed.antiderivative())
            object.__setattr__(self, "_t0", t[0])
            object.__setattr__(self, "_w0", w[0])

    def angle(self, t: float) -> float:
        if self.times is None:
            return self.omega0 * t + 0.5 * self.alpha * t * t
        if t <= self._t0:
            return self._w0 * (t - self._t0) + 0.0
        return float(self._angle_table(t) - self._angle_table(self._t0))

    def rotation(self, t: float) -> Rotation:
        from scipy.spatial.transform import Rotation

        return Rotation.from_rotvec(self.axis * self.angle(t))

    def matrix(self, t: float) -> np.ndarray:
        """The rotation at t as a 3x3 matrix (Rodrigues' formula; cheaper than `rotation`, and
        the solvers ask for it several times a step)."""
        angle = self.angle(t)
        c, s = math.cos(angle), math.sin(angle)
        return c * _EYE + s * self._cross + (1.0 - c) * self._outer

    def position(self, t: float, rest: np.ndarray) -> np.ndarray:
        return rest


@dataclass(frozen=True, eq=False)
class Keyframes:
    """A keyframed pose: `positions` (K, 3) [m, global] of the held point and `rotations` (K, 4)
    quaternions [w, x, y, z] applied to its reference frame, at `times` (K,) [s].

    `interpolation` "linear" (piecewise linear, slerp) or "smooth" (cubic spline, C2 rotation
    spline). Either list may be omitted: the point stays put, or the frame keeps its rest
    orientation. Before the first and after the last time the pose holds.
    """

    times: np.ndarray
    positions: np.ndarray | None = None
    rotations: np.ndarray | None = None
    interpolation: str = "smooth"

    def __post_init__(self) -> None:
        t = _times(self.times, "keyframe times")
        object.__setattr__(self, "times", t)
        if self.interpolation not in ("linear", "smooth"):
            raise ModelError(f"keyframe interpolation must be 'linear' or 'smooth', got {self.interpolation!r}")
        if self.positions is None and self.rotations is None:
            raise ModelError("keyframes need `positions`, `rotations` or both")
        if self.positions is not None:
            p = np.asarray(self.positions, dtype=float)
            if p.shape != (len(t), 3) or not np.all(np.isfinite(p)):
                raise ModelError(f"keyframe positions must be {len(t)} points [x, y, z]")
            object.__setattr__(self, "positions", p)
            from scipy.interpolate import CubicSpline  # on use: the package costs 0.4 s to import

            interp = CubicSpline(t, p, bc_type="clamped") if self.interpolation == "smooth" else None
            object.__setattr__(self, "_position_spline", interp)
        if self.rotations is not None:
            wxyz = np.asarray(self.rotations, dtype=float)
            if wxyz.shape != (len(t), 4) or not np.all(np.isfinite(wxyz)) or np.any(np.linalg.norm(wxyz, axis=1) < 1e-12):
                raise ModelError(f"keyframe rotations must be {len(t)} non-zero quaternions [w, x, y, z]")
            from scipy.spatial.transform import Rotation, RotationSpline, Slerp

            rots = Rotation.from_quat(wxyz[:, [1, 2, 3, 0]])
            interp = RotationSpline(t, rots) if self.interpolation == "smooth" else Slerp(t, rots)
            object.__setattr__(self, "rotations", wxyz)
            object.__setattr__(self, "_rotation_interp", interp)

    def _clamp_time(self, t: float) -> float:
        return float(np.clip(t, self.times[0], self.times[-1]))

    def rotation(self, t: float) -> Rotation:
        if self.rotations is None:
            from scipy.spatial.transform import Rotation

            return Rotation.identity()
        return self._rotation_interp([self._clamp_time(t)])[0]

    def matrix(self, t: float) -> np.ndarray:
        """The rotation at t as a 3x3 matrix."""
        return self.rotation(t).as_matrix()

    def position(self, t: float, rest: np.ndarray) -> np.ndarray:
        if self.positions is None:
            return rest
        tc = self._clamp_time(t)
        if self._position_spline is not None:
            return self._position_spline(tc)
        return np.array([np.interp(tc, self.times, self.positions[:, c]) for c in range(3)])


@dataclass(frozen=True, eq=False)
class Riding:
    """A point carried by a rigid body: the body turns by `body`'s rotation about `origin` (a
    point of the body at rest [m, global]) and `origin` moves as `body` moves a held point. A
    hair root riding on an animated head; the held frame turns with the body."""

    body: "Spin | Keyframes"
    origin: np.ndarray

    def __post_init__(self) -> None:
        if not isinstance(self.body, (Spin, Keyframes)):
            raise ModelError(f"a riding point needs a spin or keyframes, got {self.body!r}")
        origin = np.asarray(self.origin, dtype=float)
        if origin.shape != (3,) or not np.all(np.isfinite(origin)):
            raise ModelError(f"a riding point's origin must be three finite numbers, got {self.origin!r}")
        object.__setattr__(self, "origin", origin)

    @property
    def times(self) -> np.ndarray | None:
        return self.body.times

    def rotation(self, t: float) -> Rotation:
        return self.body.rotation(t)

    def matrix(self, t: float) -> np.ndarray:
        return self._pose(t)[0]

    def position(self, t: float, rest: np.ndarray) -> np.ndarray:
        turn, origin = self._pose(t)
        return origin + (np.asarray(rest, dtype=float) - self.origin) @ turn.T  # rest (3,) or (n, 3)

    def _pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The body's rotation and the origin's position at t, kept for the last t asked: all the
        roots of a groom share one Riding and ask at the same times."""
        last = getattr(self, "_last", None)
        if last is None or last[0] != t:
            last = (t, self.body.matrix(t), self.body.position(t, self.origin))
            object.__setattr__(self, "_last", last)
        return last[1], last[2]


Motion = Spin | Keyframes | Riding

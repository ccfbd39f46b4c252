"""Cameras that contain every rod over the whole run, and where a camera puts a point on screen.

A perspective camera looks from `position` at `focal_point` with `view_up` up and a vertical
view angle `view_angle` (VTK's convention); the image is `width` by `height` pixels. Framing
fits the camera's distance so that every corner of the rods' bounding box, over every rendered
frame and padded by the section radius, lies inside the image with a margin on each side.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..errors import PreviewError

VIEW_ANGLE = 30.0
"""Vertical view angle [degrees] (VTK's default)."""

MARGIN = 0.08
"""Fraction of the half-width and half-height kept free round the framed rods."""


class Camera(NamedTuple):
    position: np.ndarray  # (3,) [m], global axes
    focal_point: np.ndarray  # (3,) [m]
    view_up: np.ndarray  # (3,) unit, orthogonal to the viewing direction
    view_angle: float = VIEW_ANGLE  # vertical [degrees]

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward) unit vectors of the view, forward from the camera to the target."""
        forward = _unit(self.focal_point - self.position)
        right = _unit(np.cross(forward, self.view_up))
        return right, np.cross(right, forward), forward


class Bounds(NamedTuple):
    lower: np.ndarray  # (3,) [m]
    upper: np.ndarray  # (3,) [m]

    @property
    def center(self) -> np.ndarray:
        return 0.5 * (self.lower + self.upper)

    @property
    def corners(self) -> np.ndarray:
        """(8, 3) corners of the box."""
        pick = np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool)
        return np.where(pick, self.upper, self.lower)

    @property
    def radius(self) -> float:
        """Half the diagonal [m]: the radius of the sphere round the box."""
        return 0.5 * float(np.linalg.norm(self.upper - self.lower))


def bounds(points: np.ndarray, pad: float = 0.0) -> Bounds:
    """The axis-aligned box of points (..., 3) [m], grown by `pad` [m] on every side (the
    section radius, so tubes and not only centerlines fit)."""
    flat = np.asarray(points, dtype=float).reshape(-1, 3)
    if not len(flat) or not np.all(np.isfinite(flat)):
        raise PreviewError("nothing to frame: no finite rod positions")
    return Bounds(flat.min(axis=0) - pad, flat.max(axis=0) + pad)


def frame_box(box: Bounds, direction, view_up, aspect: float, focal_point=None,
              view_angle: float = VIEW_ANGLE, margin: float = MARGIN) -> Camera:
    """The camera on the ray from `focal_point` (default the box centre) along `direction`,
    just far enough for the whole box to lie inside the image of width / height `aspect`."""
    target = box.center if focal_point is None else np.asarray(focal_point, dtype=float)
    away = _unit(np.asarray(direction, dtype=float))
    up = _orthogonal_up(away, view_up)
    right = np.cross(-away, up)
    tan_v = (1.0 - margin) * math.tan(math.radians(view_angle) / 2.0)
    tan_h = tan_v * aspect
    rel = box.corners - target
    # a corner at depth d = D - rel . away from the camera is inside when |x| <= d tan_h, |y| <= d tan_v
    need = np.maximum(np.abs(rel @ right) / tan_h, np.abs(rel @ up) / tan_v) + rel @ away
    distance = max(float(need.max()), 1e-6 * max(box.radius, 1e-9), 1e-9)
    return Camera(target + distance * away, target, up, view_angle)


def turntable(box: Bounds, direction, view_up, aspect: float, count: int, focal_point=None,
              view_angle: float = VIEW_ANGLE, margin: float = MARGIN, distance: float | None = None) -> list[Camera]:
    """`count` cameras turning once round `view_up` through the target, starting along
    `direction`, at `distance` [m] or else at the distance that keeps the box's bounding sphere
    inside the image at every angle."""
    target = box.center if focal_point is None else np.asarray(focal_point, dtype=float)
    away = _unit(np.asarray(direction, dtype=float))
    up = _orthogonal_up(away, view_up)
    axis = _unit(np.asarray(view_up, dtype=float))
    radius = box.radius + float(np.linalg.norm(target - box.center))
    half = math.atan((1.0 - margin) * math.tan(math.radians(view_angle) / 2.0) * min(aspect, 1.0))
    distance = max(radius / math.sin(half), 1e-9) if distance is None else float(distance)
    cameras = []
    for angle in 2.0 * math.pi * np.arange(count) / count:
        turn = _rotation(axis, angle)
        cameras.append(Camera(target + distance * (turn @ away), target, turn @ up, view_angle))
    return cameras


def placed(position, focal_point, view_up, view_angle: float = VIEW_ANGLE) -> Camera:
    """A camera at a given position looking at a given point."""
    position, focal_point = np.asarray(position, dtype=float), np.asarray(focal_point, dtype=float)
    if np.linalg.norm(position - focal_point) <= 1e-12:
        raise PreviewError("camera_position coincides with the point it looks at")
    return Camera(position, focal_point, _orthogonal_up(_unit(position - focal_point), view_up), view_angle)


def project(camera: Camera, points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Pixel coordinates (..., 2) as (column, row), row 0 at the top, of points (..., 3) [m] in
    front of the camera: where the renderer draws them."""
    right, up, forward = camera.basis()
    rel = np.asarray(points, dtype=float) - camera.position
    depth = rel @ forward
    scale = (height / 2.0) / math.tan(math.radians(camera.view_angle) / 2.0)
    column = width / 2.0 + scale * (rel @ right) / depth
    row = height / 2.0 - scale * (rel @ up) / depth
    return np.stack([column, row], axis=-1)


def _unit(v: np.ndarray) -> np.ndarray:
    norm = float(np.linalg.norm(v))
    if norm <= 1e-300:
        raise PreviewError("a camera direction is the zero vector")
    return v / norm


def _orthogonal_up(away: np.ndarray, view_up) -> np.ndarray:
    """`view_up` made orthogonal to the viewing direction."""
    up = np.asarray(view_up, dtype=float)
    up = up - (up @ away) * away
    if np.linalg.norm(up) <= 1e-9 * np.linalg.norm(view_up):
        raise PreviewError("the camera looks along view_up: give a camera_direction (or position) off that axis")
    return _unit(up)


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """The rotation matrix of `angle` [rad] about the unit `axis` (Rodrigues)."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)

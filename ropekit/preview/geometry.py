"""What a preview draws, as arrays: each rod's tube in the rendered samples, the field it is
coloured by, and the ground grid. No rendering here (render.py draws these).

Tubes are the bake's own (ropekit.bake: sampled from the element interpolation, swept with the
section outline, texture coordinates u around and v along), so a preview shows exactly what a
bake writes.
"""

from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from ..bake.options import BakeOptions
from ..bake.rods import bake_rods
from ..bake.sampling import RodSamples, kinematic_view, sample_rods
from ..bake.tube import TubeTopology, sweep

FIELD_TITLES = {
    "strain": "axial strain e [-]",
    "twist": "twist rho1 - k1 [rad/m]",
    "moment": "bending moment [N m]",
}
SIGNED_FIELDS = ("strain", "twist")
"""Fields with a sign: coloured on a diverging map centred on zero."""


class RodGeometry(NamedTuple):
    name: str
    samples: RodSamples  # in the rendered time samples only (see `index`)
    tube: TubeTopology
    index: dict  # time sample of the trajectory -> position in `samples`

    def tube_at(self, sample: int) -> tuple[np.ndarray, np.ndarray]:
        """Vertex positions and unit normals (V, 3) of the tube in time sample `sample`."""
        k = self.index[int(sample)]
        return sweep(self.tube, self.samples.positions[k], self.samples.frames[k])

    def field_at(self, field: str, sample: int) -> np.ndarray:
        """The field `field` at every tube vertex (V,) in time sample `sample`."""
        k = self.index[int(sample)]
        return field_values(self.samples.strains[k], self.samples.moments[k], field)[self.tube.sample]


def rod_geometry(trajectory, samples: Sequence[int], per_element: int = 4, sides: int = 16) -> list[RodGeometry]:
    """Every rod of `trajectory` but the strands of grooms, sampled in the time samples `samples`
    (their distinct values)."""
    used = sorted({int(k) for k in samples})
    options = BakeOptions(samples=per_element, sides=sides, skin=False)
    return [RodGeometry(rod.name, rod.samples, rod.tube, {k: i for i, k in enumerate(used)})
            for rod in bake_rods(kinematic_view(trajectory), options, frames=used, strands=False)]


class GroomGeometry(NamedTuple):
    """A groom as drawn: its strands' points (T, G, n, 3) and its root surface's vertices
    (T, V, 3) in the rendered time samples (see `index`), and the surface's triangles."""

    strands: np.ndarray
    surface: np.ndarray
    faces: np.ndarray
    index: dict


def groom_geometry(trajectory, samples: Sequence[int], per_element: int = 2) -> list[GroomGeometry]:
    """Every groom of `trajectory` in the time samples `samples` (their distinct values)."""
    used = sorted({int(k) for k in samples})
    out = []
    for groom in trajectory.model.grooms:
        strands = np.stack([r.positions for r in sample_rods(trajectory, list(groom.rods), per_element, used)], axis=1)
        surface = np.stack([groom.surface.vertices_at(float(trajectory.time[k])) for k in used])
        out.append(GroomGeometry(strands, surface, groom.surface.faces, {k: i for i, k in enumerate(used)}))
    return out


def field_values(strains: np.ndarray, moments: np.ndarray, field: str) -> np.ndarray:
    """Values (...) of a result field from sampled strains (..., 4) and moments (..., 3):
    axial strain e [-], twist rho1 - k1 [rad/m], or the bending moment's magnitude
    sqrt(M2^2 + M3^2) [N m]."""
    if field == "strain":
        return strains[..., 0]
    if field == "twist":
        return strains[..., 1]
    if field == "moment":
        return np.hypot(moments[..., 1], moments[..., 2])
    raise ValueError(f"unknown field {field!r}")


def field_range(rods: Sequence[RodGeometry], field: str) -> tuple[float, float]:
    """The colour range of `field` over every rod and rendered sample: symmetric about zero
    for signed fields, from zero for the moment's magnitude, never empty."""
    largest = max(float(np.max(np.abs(field_values(r.samples.strains, r.samples.moments, field)))) for r in rods)
    largest = largest if largest > 0 else 1.0  # an unstrained rod still gets a colour bar
    return (-largest, largest) if field in SIGNED_FIELDS else (0.0, largest)


def nice_step(span: float, lines: int = 10) -> float:
    """A round grid spacing (1, 2 or 5 times a power of ten) giving about `lines` lines over `span`."""
    raw = max(span, 1e-9) / lines
    power = 10.0 ** math.floor(math.log10(raw))
    return power * min((m for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw), default=10.0)


def ground_grid(lower: np.ndarray, upper: np.ndarray, view_up, gap: float) -> tuple[np.ndarray, np.ndarray]:
    """Line segments of a square grid on the plane normal to `view_up`, `gap` [m] below the
    lowest point of the box (lower, upper), reaching half the box's size past it on every side:
    (points (P, 3), segments (S, 2) point indices)."""
    up = np.asarray(view_up, dtype=float)
    up = up / np.linalg.norm(up)
    helper = np.eye(3)[int(np.argmin(np.abs(up)))]
    a = np.cross(up, helper)
    a /= np.linalg.norm(a)
    b = np.cross(up, a)
    corners = np.where(np.array([[i >> k & 1 for k in range(3)] for i in range(8)], dtype=bool), upper, lower)
    level = float(np.min(corners @ up)) - gap
    ca, cb = corners @ a, corners @ b
    size = max(float(np.ptp(ca)), float(np.ptp(cb)), 1e-6)
    step = nice_step(2.0 * size)
    ticks_a = step * np.arange(math.floor((ca.min() - size / 2) / step), math.ceil((ca.max() + size / 2) / step) + 1)
    ticks_b = step * np.arange(math.floor((cb.min() - size / 2) / step), math.ceil((cb.max() + size / 2) / step) + 1)
    origin = level * up

    def segments(along, across, ticks, ends):
        start = origin + ticks[:, None] * across + ends[0] * along
        stop = origin + ticks[:, None] * across + ends[1] * along
        return np.stack([start, stop], axis=1)

    lines = np.concatenate([segments(a, b, ticks_b, ticks_a[[0, -1]]), segments(b, a, ticks_a, ticks_b[[0, -1]])])
    return lines.reshape(-1, 3), np.arange(2 * len(lines)).reshape(-1, 2)

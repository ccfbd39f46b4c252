"""Grooms for the stage: a groom's strands as one set of curves, its render strands blended from
them frame by frame, and its root surface where its motion carries it.

Curve points are the control points of the bake's curve kind (bake.basis: cubic Bezier,
Catmull-Rom or B-spline, or the samples for linear curves) of every strand at every time sample.
Render strands are blended from the guides' points: every kind's curve is affine in its points,
so a blend of them is the curve of the blended strand, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..model.groom import Groom, interpolate
from .rods import BakedRod
from .basis import curve_points


@dataclass(frozen=True)
class BakedGroom:
    """One groom to write: its name, its strands' curve points (T, G, n, 3) [m] and widths
    (G,) [m], its render strands (per time sample, a function giving (R, n, 3), or None) with
    their widths, and the root surface's vertices per time sample (T, V, 3) and faces."""

    name: str
    points: np.ndarray
    widths: np.ndarray
    render: Callable[[int], np.ndarray] | None
    render_widths: np.ndarray | None
    surface: np.ndarray
    faces: np.ndarray


def bake_grooms(model, baked: list[BakedRod], times: np.ndarray,
                curves: str = "bezier") -> tuple[list[BakedGroom], list[BakedRod]]:
    """The model's grooms from the baked rods, and the rods that belong to no groom."""
    by_name = {rod.name: rod for rod in baked}
    grooms, used = [], set()
    for groom in model.grooms:
        strands = [by_name[name] for name in groom.rods]
        used.update(groom.rods)
        points = np.stack([curve_points(r.samples, curves) for r in strands], axis=1)  # (T, G, n, 3)
        roots = np.stack([r.samples.positions[:, 0] for r in strands], axis=1)  # (T, G, 3)
        surface = np.stack([groom.surface.vertices_at(float(t)) for t in times])
        grooms.append(BakedGroom(groom.name, points, groom.widths, _render(groom, points, roots, times),
                                 None if groom.render is None else _render_widths(groom), surface,
                                 groom.surface.faces))
    return grooms, [rod for rod in baked if rod.name not in used]


def _render(groom: Groom, points: np.ndarray, roots: np.ndarray,
            times: np.ndarray) -> Callable[[int], np.ndarray] | None:
    """The render strands' curve points at time sample k, from the guides' `points` (T, G, n, 3)
    and roots (T, G, 3), which a Catmull-Rom or B-spline curve's first point is not."""
    if groom.render is None:
        return None
    render = groom.render

    def frame(k: int) -> np.ndarray:
        render_roots = groom.surface.placed(render.roots, float(times[k]))
        return interpolate(render, points[k], render_roots, roots[k])

    return frame


def _render_widths(groom: Groom) -> np.ndarray:
    """Each render strand's width: the blend of its guides' widths."""
    return np.einsum("rk,rk->r", groom.render.weights, groom.widths[groom.render.guides])

"""Positions, frames and strains of a rod at evenly spaced points of every element, over time.

The values come from the element's own interpolation through `Trajectory.sample`, so they are
the finite-element solution itself, not a fit to the nodes. The samples of an open rod run from
s = 0 to s = L inclusive; those of a closed rod stop one spacing short of L (s = L is s = 0).
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from ..errors import BakeError
from ..trajectory import Trajectory


class RodSamples(NamedTuple):
    """One rod sampled at n points in T time samples. Global components, SI units."""

    rod: str
    closed: bool
    length: float  # reference length L [m]
    s: np.ndarray  # (n,) reference arc length [m]
    radius: np.ndarray  # (n,) radius of the bounding circle of the section [m]
    positions: np.ndarray  # (T, n, 3) centerline [m]
    frames: np.ndarray  # (T, n, 3, 3) rows i1, i2, i3
    strains: np.ndarray  # (T, n, 4) e, rho1 - k1, rho2 - k2, rho3 - k3 [-, 1/m]
    moments: np.ndarray | None = None  # (T, n, 3) M1, M2, M3 [N m], deformed frame

    @property
    def tangents(self) -> np.ndarray:
        """dr/ds = (1 + e) i1 (T, n, 3) [-]: the derivative of the element's position
        interpolation with respect to the reference arc length."""
        return (1.0 + self.strains[..., 0:1]) * self.frames[..., 0, :]

    @property
    def spacing(self) -> np.ndarray:
        """Reference arc length from each sample to the next (n - 1 open, n closed) [m]."""
        if self.closed:
            return np.diff(np.append(self.s, self.length))
        return np.diff(self.s)


def sample_arc_lengths(length: float, elements: int, per_element: int, closed: bool) -> np.ndarray:
    """Arc lengths [m] of `per_element` evenly spaced samples per element, nodes included."""
    count = elements * per_element
    s = np.linspace(0.0, length, count + 1)
    return s[:-1] if closed else s


def sample_rod(trajectory, rod: str, per_element: int = 4, frames: Sequence[int] | None = None) -> RodSamples:
    """Sample `rod` of `trajectory` with `per_element` points per element (>= 1) in the time
    samples `frames` (default: all)."""
    return sample_rods(trajectory, [rod], per_element, frames)[0]


def sample_rods(trajectory, rods: Sequence[str], per_element: int = 4,
                frames: Sequence[int] | None = None) -> list[RodSamples]:
    """sample_rod of each of `rods`, all of them in one evaluation per time sample (a groom's
    strands); the same samples, to the bit."""
    if isinstance(per_element, bool) or not isinstance(per_element, (int, np.integer)) or per_element < 1:
        raise BakeError(f"samples per element must be a positive integer, got {per_element!r}")
    names = [r.name for r in trajectory.model.rods]
    for rod in rods:
        if rod not in names:
            raise BakeError(f"unknown rod {rod!r}; rods are: {', '.join(names)}")
    if not rods:
        return []
    chosen = [trajectory.model.rods[names.index(rod)] for rod in rods]
    s = [sample_arc_lengths(r.length, r.elements, int(per_element), r.closed) for r in chosen]
    frames = list(range(len(trajectory)) if frames is None else frames)
    if not frames:
        raise BakeError("nothing to bake: the result has no time samples")
    shapes = {"positions": (3,), "frames": (3, 3), "strains": (4,), "moments": (3,)}
    arrays = [{key: np.empty((len(frames), len(arcs)) + shape) for key, shape in shapes.items()} for arcs in s]
    for k, t in enumerate(frames):  # filled sample by sample: a groom's fields of every sample would not fit
        # samples hold no forces: the force recovery's inertia integrals (most of a sample) are left out
        for values, fields in zip(arrays, trajectory.sample_rods(rods, s, frame=int(t), inertia=False)):
            for key in shapes:
                values[key][k] = getattr(fields, key)
    out = []
    for r, arcs, values in zip(chosen, s, arrays):
        if not (np.all(np.isfinite(values["positions"])) and np.all(np.isfinite(values["frames"]))):
            raise BakeError(f"rod {r.name!r}: the result holds non-finite positions or frames")
        out.append(RodSamples(r.name, r.closed, r.length, arcs, np.full(len(arcs), r.section.radius),
                              values["positions"], values["frames"], values["strains"], values["moments"]))
    return out


def bezier_points(samples: RodSamples, positions: np.ndarray | None = None,
                  tangents: np.ndarray | None = None) -> np.ndarray:
    """Cubic Bezier control points (..., 3 n - 2, 3) open or (..., 3 n, 3) closed, one segment per
    sample interval: r_i, r_i + h r'_i / 3, r_j - h r'_j / 3, r_j with h the reference spacing.
    For a straight reference each segment is exactly the element's Hermite cubic."""
    r = samples.positions if positions is None else positions
    dr = samples.tangents if tangents is None else tangents
    h = samples.spacing[:, None] / 3.0
    if samples.closed:
        a, da, b, db = r, dr, np.roll(r, -1, axis=-2), np.roll(dr, -1, axis=-2)
    else:
        a, da, b, db = r[..., :-1, :], dr[..., :-1, :], r[..., 1:, :], dr[..., 1:, :]
    segments = np.stack([a, a + h * da, b - h * db], axis=-2)  # (..., m, 3, 3)
    points = segments.reshape(*segments.shape[:-3], -1, 3)
    return points if samples.closed else np.concatenate([points, r[..., -1:, :]], axis=-2)


def evaluate_bezier(control: np.ndarray, segment: np.ndarray, t: np.ndarray, closed: bool) -> np.ndarray:
    """Points (n, 3) of a chain of cubic Bezier segments (control points as bezier_points gives
    them) at parameter t in [0, 1] of the given segments."""
    count = len(control)
    i = 3 * np.asarray(segment)
    idx = i[:, None] + np.arange(4)
    p = control[idx % count if closed else idx]  # (n, 4, 3)
    t = np.asarray(t, dtype=float)[:, None]
    u = 1.0 - t
    return u**3 * p[:, 0] + 3 * u * u * t * p[:, 1] + 3 * u * t * t * p[:, 2] + t**3 * p[:, 3]


def kinematic_view(trajectory: Trajectory) -> Trajectory:
    """The same states, chart and load factors without rates and accelerations. Positions,
    frames, strains and moments sampled from it are the trajectory's own; its forces lack the
    inertia terms, which spares the force recovery's inertia integrals (two thirds of a sample's
    cost) where only the geometry and the strains are wanted."""
    from ..trajectory import Trajectory

    return Trajectory(trajectory.model, trajectory.time, trajectory.q, load_factor=trajectory.load_factor,
                      poles=trajectory.poles, branches=trajectory.branches)

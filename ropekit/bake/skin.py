"""A skeleton along a rod and the linear-blend skin that makes its tube follow it.

Joints sit at rod samples: at every node ("nodes") or at every sample ("samples"). They hang
from one root joint at the origin, so each joint's transform is its world transform and a
joint's scale never reaches another joint. A joint's transform is the frame (i1, i2, i3) at its
sample, placed at the centerline and stretched by 1 + e along i1 (so the skinned tube keeps
r' = (1 + e) i1 between joints).

The weights of a vertex are the hat functions of its reference arc length over the joints:
two joints per vertex, linear between them, summing to 1, and exact at a joint. With joints at
every sample each tube ring sits on its joint and skinning reproduces the swept tube; with
joints at the nodes the rings in between are blended, which on a rod of curvature kappa and
element length h falls short of the swept tube by up to about kappa h^2 / 8.

Transforms use USD's row-vector convention: a point p (row) maps to p M, the first three rows of
M are the images of the joint's axes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import BakeError
from .choices import JOINT_PLACEMENTS

ROOT = "root"


class Skin(NamedTuple):
    """Joints of one rod and the weights of its tube's vertices."""

    joints: tuple[str, ...]  # joint paths, the root first: "root", "root/j0000", ...
    joint_sample: np.ndarray  # (J,) the rod sample each non-root joint sits at
    indices: np.ndarray  # (V, 2) int32 joint indices (into `joints`) of each vertex
    weights: np.ndarray  # (V, 2) float32, each row summing to 1


def joint_samples(elements: int, per_element: int, closed: bool, placement: str) -> np.ndarray:
    """Indices of the samples that carry joints (samples as sample_arc_lengths gives them)."""
    if placement not in JOINT_PLACEMENTS:
        raise BakeError(f"joints must be 'samples' or 'nodes', got {placement!r}")
    count = elements * per_element + (0 if closed else 1)
    step = per_element if placement == "nodes" else 1
    return np.arange(0, count, step)


def rod_skin(vertex_s: np.ndarray, sample_s: np.ndarray, joint_sample: np.ndarray, length: float,
             closed: bool) -> Skin:
    """Hat-function weights of vertices at reference arc lengths `vertex_s` (V,) [m] over the
    joints at samples `joint_sample` of a rod sampled at `sample_s` (n,) [m]."""
    js = sample_s[joint_sample]
    count = len(js)
    if count < 2:
        raise BakeError("a skeleton needs at least two joints")
    knots = np.append(js, length) if closed else js  # a closed rod's last interval wraps to joint 0
    j = np.clip(np.searchsorted(knots, vertex_s, side="right") - 1, 0, len(knots) - 2)
    x = np.clip((vertex_s - knots[j]) / (knots[j + 1] - knots[j]), 0.0, 1.0)
    nxt = (j + 1) % count
    indices = np.stack([j, nxt], axis=1) + 1  # joint 0 is the root
    weights = np.stack([1.0 - x, x], axis=1)
    names = (ROOT,) + tuple(f"{ROOT}/j{i:04d}" for i in range(count))
    return Skin(names, joint_sample, indices.astype(np.int32), weights.astype(np.float32))


def matrices(positions: np.ndarray, frames: np.ndarray) -> np.ndarray:
    """Rigid transforms (..., 4, 4) with rotation rows i1, i2, i3 and translation `positions`."""
    out = np.zeros(positions.shape[:-1] + (4, 4))
    out[..., :3, :3] = frames
    out[..., 3, :3] = positions
    out[..., 3, 3] = 1.0
    return out


def quaternions(frames: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) as (x, y, z, w) of the rotations whose row-vector matrices are
    `frames` (..., 3, 3); w >= 0. Shepperd's method: the largest of w, x, y, z is found first."""
    r = np.swapaxes(frames, -1, -2)  # column convention: columns i1, i2, i3
    m00, m11, m22 = r[..., 0, 0], r[..., 1, 1], r[..., 2, 2]
    candidates = np.stack([1 + m00 + m11 + m22, 1 + m00 - m11 - m22, 1 - m00 + m11 - m22, 1 - m00 - m11 + m22], -1)
    pick = np.argmax(candidates, axis=-1)
    big = 0.5 * np.sqrt(np.maximum(np.take_along_axis(candidates, pick[..., None], -1)[..., 0], 1e-300))
    quarter = 0.25 / big
    d21, d02, d10 = r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]
    s01, s02, s12 = r[..., 0, 1] + r[..., 1, 0], r[..., 0, 2] + r[..., 2, 0], r[..., 1, 2] + r[..., 2, 1]
    wxyz = np.select(
        [pick[..., None] == k for k in range(4)],
        [np.stack([big, d21 * quarter, d02 * quarter, d10 * quarter], -1),
         np.stack([d21 * quarter, big, s01 * quarter, s02 * quarter], -1),
         np.stack([d02 * quarter, s01 * quarter, big, s12 * quarter], -1),
         np.stack([d10 * quarter, s02 * quarter, s12 * quarter, big], -1)],
    )
    wxyz /= np.linalg.norm(wxyz, axis=-1, keepdims=True)
    wxyz *= np.where(wxyz[..., :1] < 0, -1.0, 1.0)
    return np.concatenate([wxyz[..., 1:], wxyz[..., :1]], axis=-1)


def continuous(quats: np.ndarray) -> np.ndarray:
    """Quaternions (T, J, 4) with signs flipped so each is on the same side as the one before it
    in time: interpolation between time samples then takes the short way round."""
    flips = np.ones(quats.shape[:-1])
    if len(quats) > 1:
        same = np.sum(quats[1:] * quats[:-1], axis=-1) >= 0
        flips[1:] = np.cumprod(np.where(same, 1.0, -1.0), axis=0)
    return quats * flips[..., None]


def joint_scales(strains: np.ndarray) -> np.ndarray:
    """Joint scales (..., 3): 1 + e along the joint's x axis (i1), 1 across."""
    scales = np.ones(strains.shape[:-1] + (3,))
    scales[..., 0] = 1.0 + strains[..., 0]
    return scales

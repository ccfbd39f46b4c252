"""Everything a writer needs of each rod: samples over time, the rest pose, the tube, the skin."""

from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from ..model.section import Section
from .options import BakeOptions
from .sampling import RodSamples, sample_rods
from .skin import Skin, joint_samples, rod_skin
from .tube import TubeTopology, section_profile, tube_topology


class BakedRod(NamedTuple):
    name: str
    section: Section
    samples: RodSamples
    rest_positions: np.ndarray  # (n, 3) reference centerline at the samples [m]
    rest_frames: np.ndarray  # (n, 3, 3) reference frames (rows ix, iy, iz) at the samples
    tube: TubeTopology
    skin: Skin | None  # None unless options.skin


def bake_rods(trajectory, options: BakeOptions, frames: Sequence[int] | None = None,
              strands: bool = True) -> list[BakedRod]:
    """Sample every rod of `trajectory` (in the time samples `frames`, default all) and build
    its tube and, with `options.skin`, its skin (not for the strands of a groom, which are
    written as curves only); `strands=False` leaves the strands out altogether."""
    from ..model.curves import evaluate_centerlines

    rods = [rod for rod in trajectory.model.rods if strands or rod.name not in trajectory.model.strands]
    sampled = sample_rods(trajectory, [rod.name for rod in rods], options.samples, frames)
    references = evaluate_centerlines([rod.centerline for rod in rods], [samples.s for samples in sampled])
    out = []
    for rod, samples, reference in zip(rods, sampled, references):
        tube = tube_topology(samples.s, rod.length, rod.closed, section_profile(rod.section, options.sides))
        skin = None
        if options.skin and rod.name not in trajectory.model.strands:
            joints = joint_samples(rod.elements, options.samples, rod.closed, options.joints)
            skin = rod_skin(tube.s, samples.s, joints, rod.length, rod.closed)
        out.append(BakedRod(rod.name, rod.section, samples, reference.positions, reference.frames, tube, skin))
    return out

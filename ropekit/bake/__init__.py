"""Baking: rods sampled along their elements, swept tube meshes, skeletons and skin weights, and
the entry points that write them (see docs/bake.md).

Nothing here imports pxr or trimesh until it writes: `ropekit.usd` writes what these modules
compute, `tube` wraps meshes with trimesh.
"""

from .options import BakeOptions
from .outputs import bake_scene, bake_usd, export_frame, frame_meshes
from .sampling import RodSamples, sample_rod

__all__ = ["BakeOptions", "RodSamples", "bake_scene", "bake_usd", "export_frame", "frame_meshes", "sample_rod"]

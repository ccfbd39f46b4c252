"""Baking: rods sampled along their elements, swept tube meshes, skeletons and skin weights, and
the entry points that write them (see docs/bake.md).

Nothing here imports pxr or trimesh until it writes: `ropekit.usd` writes what these modules
compute, `tube` wraps meshes with trimesh. The names are imported on first use, so that the
command line can read the options' choices without loading the solvers.
"""

from ..lazy import exports

_MODULES = {
    ".options": ["BakeOptions"],
    ".outputs": ["bake_scene", "bake_usd", "export_frame", "frame_meshes"],
    ".sampling": ["RodSamples", "sample_rod"],
}
__getattr__, __dir__, __all__ = exports(__name__, _MODULES)

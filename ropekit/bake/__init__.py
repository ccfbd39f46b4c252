"""Baking: rods sampled along their elements, swept tube meshes, skeletons and skin weights.

Nothing here imports pxr; `ropekit.usd` writes what these modules compute.
"""

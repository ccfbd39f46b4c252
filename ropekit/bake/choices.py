"""The names a bake's options choose from. This module imports nothing, so that the command line
lists them (argparse choices) without loading numpy, which would delay the start of a batch's
worker processes (cli._batch)."""

STAGE_FORMATS = ("usdc", "usda", "usdz")
CURVE_KINDS = ("bezier", "catmullRom", "bspline", "linear", "none")
"""Centerlines as BasisCurves (basis.py): cubic Bezier, Catmull-Rom or B-spline, a polyline, or none."""
JOINT_PLACEMENTS = ("samples", "nodes")
"""Where a skeleton's joints sit (skin.py): at every rod sample, or at every node."""
UP_AXES = ("Z", "Y")
"""A baked file's up axis (space.py)."""

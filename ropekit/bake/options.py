"""What a bake writes and how: one immutable set of options, checked when it is made."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

from ..errors import BakeError
from .choices import CURVE_KINDS, JOINT_PLACEMENTS, STAGE_FORMATS, UP_AXES
from .space import Space

STATIC_FPS = 24.0
"""Time codes per second of a static run's load steps (one load step per time code)."""


@dataclass(frozen=True)
class BakeOptions:
    """Options of a USD bake (see docs/bake.md)."""

    format: str = "usdc"  # "usdc", "usda" or "usdz"
    curves: str = "bezier"  # BasisCurves: "bezier" (cubic, exact), "linear" or "none"
    skin: bool = True  # the tube as a UsdSkel skinned mesh
    mesh: bool = False  # the tube as a plain mesh with time-sampled points
    samples: int = 4  # samples (tube rings, curve points) per element
    sides: int = 16  # segments around a round or elliptical section
    joints: str = "samples"  # a joint at every "samples" or at every "nodes"
    up_axis: str = "Z"
    meters_per_unit: float = 1.0
    fps: float | None = None  # time codes per second (default: the run's fps; statics 24)
    color: tuple[float, float, float] = (0.72, 0.52, 0.32)  # linear RGB in [0, 1]
    roughness: float = 0.6
    stripes: bool = False  # a stripe texture along the rod that shows its twist
    clip_frames: int = 0  # time samples per value-clip layer of a groom's curves (0: all in the stage)

    def __post_init__(self) -> None:
        for key, choices in (("format", STAGE_FORMATS), ("curves", CURVE_KINDS), ("joints", JOINT_PLACEMENTS),
                             ("up_axis", UP_AXES)):
            value = getattr(self, key)
            if value not in choices:
                raise BakeError(f"{key} must be one of {', '.join(repr(c) for c in choices)}, got {value!r}")
        for key in ("skin", "mesh", "stripes"):
            if not isinstance(getattr(self, key), bool):
                raise BakeError(f"{key} must be true or false, got {getattr(self, key)!r}")
        for key, least in (("samples", 1), ("sides", 3), ("clip_frames", 0)):
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < least:
                raise BakeError(f"{key} must be an integer >= {least}, got {value!r}")
        if self.fps is not None and not _positive(self.fps):
            raise BakeError(f"fps must be a positive number, got {self.fps!r}")
        if not _positive(self.meters_per_unit):
            raise BakeError(f"meters_per_unit must be a positive number, got {self.meters_per_unit!r}")
        color = tuple(self.color) if isinstance(self.color, (list, tuple)) else ()
        if len(color) != 3 or not all(_number(c) and 0.0 <= c <= 1.0 for c in color):
            raise BakeError(f"color must be three numbers in [0, 1], got {self.color!r}")
        object.__setattr__(self, "color", tuple(float(c) for c in color))
        if not (_number(self.roughness) and 0.0 <= self.roughness <= 1.0):
            raise BakeError(f"roughness must be a number in [0, 1], got {self.roughness!r}")

    @property
    def space(self) -> Space:
        return Space(self.up_axis, float(self.meters_per_unit))

    def with_changes(self, **changes) -> "BakeOptions":
        """A copy with some options changed; None values leave an option as it is."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise BakeError(f"unknown bake option {unknown[0]!r}; options are: {', '.join(sorted(known))}")
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


def _number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value)


def _positive(value) -> bool:
    return _number(value) and value > 0

"""The coordinate system of a baked file: its up axis and length unit.

ropekit works in metres with Z up. A Y-up file gets the data rotated by -90 degrees about X,
(x, y, z) -> (x, z, -y), so what was up stays up; a file in centimetres gets lengths times 100.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import BakeError
from .choices import UP_AXES

_Z_TO_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])  # rows: new x, y, z in old axes


@dataclass(frozen=True)
class Space:
    """`up_axis` ("Z" or "Y") and `meters_per_unit` (> 0) of a written file."""

    up_axis: str = "Z"
    meters_per_unit: float = 1.0

    def __post_init__(self) -> None:
        if self.up_axis not in UP_AXES:
            raise BakeError(f"up axis must be 'Z' or 'Y', got {self.up_axis!r}")
        m = self.meters_per_unit
        if isinstance(m, bool) or not isinstance(m, (int, float)) or not (math.isfinite(m) and m > 0):
            raise BakeError(f"meters per unit must be a positive number, got {m!r}")

    @property
    def rotation(self) -> np.ndarray:
        """(3, 3) matrix taking ropekit components to file components: v_file = rotation @ v."""
        return _Z_TO_Y if self.up_axis == "Y" else np.eye(3)

    @property
    def scale(self) -> float:
        """File units per metre."""
        return 1.0 / self.meters_per_unit

    def points(self, x: np.ndarray) -> np.ndarray:
        """Positions (..., 3) [m] in file units and axes; x itself, not a copy, in metres with Z up
        (as `vectors` returns v): the copy cost 0.17 s a frame of 100,000 render strands."""
        v = self.vectors(x)
        return v if self.meters_per_unit == 1.0 else self.scale * v

    def vectors(self, v: np.ndarray) -> np.ndarray:
        """Directions (..., 3) in file axes (unscaled)."""
        return v if self.up_axis == "Z" else v @ self.rotation.T

    def frames(self, f: np.ndarray) -> np.ndarray:
        """Frames (..., 3, 3), rows i1, i2, i3, in file axes."""
        return self.vectors(f)

    def lengths(self, x):
        """Lengths [m] in file units."""
        return self.scale * x

    def to_ropekit(self, x: np.ndarray) -> np.ndarray:
        """Positions (..., 3) read from a file in this space back to metres, Z up."""
        v = x if self.up_axis == "Z" else x @ self.rotation
        return v * self.meters_per_unit

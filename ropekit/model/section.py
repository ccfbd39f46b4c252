"""Cross sections: area, bending moments I2 = int z^2 dA, I3 = int y^2 dA, torsion constant.

The section's y axis is the rod's `iy` (the `width` direction), its z axis `iz` (`height`).
The torsion constant J includes the warping correction c1 of Eq. 13b (GJ is the torsional
stiffness); for the rectangle it is the Saint-Venant series of the theory of elasticity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ModelError


@dataclass(frozen=True)
class Section:
    """Geometric properties of one cross section, SI units ([m^2], [m^4])."""

    shape: str
    area: float
    i2: float  # int z^2 dA, bending about iy
    i3: float  # int y^2 dA, bending about iz
    torsion_constant: float
    width: float  # extent along iy [m]
    height: float  # extent along iz [m]
    inner: float = 0.0  # inner diameter of a tube [m]

    @property
    def radius(self) -> float:
        """Radius of the circle that bounds the section [m] (for contact and drawing)."""
        if self.shape == "rectangle":
            return 0.5 * math.hypot(self.width, self.height)
        return 0.5 * max(self.width, self.height)


def _positive(**values: float) -> None:
    for key, value in values.items():
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ModelError(f"section {key} must be a positive number, got {value!r}")


def circle(diameter: float) -> Section:
    """Solid circle of the given diameter."""
    _positive(diameter=diameter)
    i = math.pi * diameter**4 / 64.0
    return Section("circle", math.pi * diameter**2 / 4.0, i, i, 2.0 * i, diameter, diameter)


def tube(outer_diameter: float, inner_diameter: float) -> Section:
    """Hollow circle (thick-walled tube)."""
    _positive(outer_diameter=outer_diameter)
    if not (isinstance(inner_diameter, (int, float)) and 0 <= inner_diameter < outer_diameter):
        raise ModelError(f"section inner_diameter must lie in [0, outer_diameter), got {inner_diameter!r}")
    i = math.pi * (outer_diameter**4 - inner_diameter**4) / 64.0
    area = math.pi * (outer_diameter**2 - inner_diameter**2) / 4.0
    return Section("tube", area, i, i, 2.0 * i, outer_diameter, outer_diameter, inner_diameter)


def ellipse(width: float, height: float) -> Section:
    """Solid ellipse with axes `width` along iy and `height` along iz; J = pi a^3 b^3 / (a^2 + b^2)."""
    _positive(width=width, height=height)
    a, b = width / 2.0, height / 2.0
    return Section(
        "ellipse", math.pi * a * b, math.pi * a * b**3 / 4.0, math.pi * a**3 * b / 4.0,
        math.pi * a**3 * b**3 / (a * a + b * b), width, height,
    )


def rectangle_torsion_constant(width: float, height: float, terms: int = 50) -> float:
    """Saint-Venant torsion constant of a solid rectangle (Timoshenko & Goodier, series in odd n).

    J = a b^3 [1/3 - (64 / pi^5)(b / a) sum_{n odd} tanh(n pi a / (2 b)) / n^5], a >= b.
    """
    a, b = max(width, height), min(width, height)
    series = sum(math.tanh(n * math.pi * a / (2.0 * b)) / n**5 for n in range(1, 2 * terms, 2))
    return a * b**3 * (1.0 / 3.0 - 64.0 / math.pi**5 * (b / a) * series)


def rectangle(width: float, height: float) -> Section:
    """Solid rectangle, `width` along iy and `height` along iz."""
    _positive(width=width, height=height)
    return Section(
        "rectangle", width * height, width * height**3 / 12.0, height * width**3 / 12.0,
        rectangle_torsion_constant(width, height), width, height,
    )

"""Isotropic linear-elastic materials (the reduced stiffness of Eq. 12)."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ModelError


@dataclass(frozen=True)
class Material:
    """Young's modulus E [Pa], shear modulus G [Pa], density [kg/m^3].

    Give `shear_modulus` or `poisson_ratio` (G = E / (2 (1 + nu))), not both.
    """

    youngs_modulus: float
    shear_modulus: float
    density: float
    name: str = "material"

    def __post_init__(self) -> None:
        for key in ("youngs_modulus", "shear_modulus"):
            if not getattr(self, key) > 0:
                raise ModelError(f"material {self.name!r}: {key} must be positive, got {getattr(self, key)}")
        if not self.density >= 0:
            raise ModelError(f"material {self.name!r}: density must be non-negative, got {self.density}")

    @classmethod
    def from_moduli(
        cls,
        youngs_modulus: float,
        *,
        poisson_ratio: float | None = None,
        shear_modulus: float | None = None,
        density: float = 0.0,
        name: str = "material",
    ) -> "Material":
        """Build from E and either nu or G."""
        if (poisson_ratio is None) == (shear_modulus is None):
            raise ModelError(f"material {name!r}: give exactly one of poisson_ratio and shear_modulus")
        if poisson_ratio is not None:
            if not -1.0 < poisson_ratio < 0.5:
                raise ModelError(f"material {name!r}: poisson_ratio must lie in (-1, 0.5), got {poisson_ratio}")
            shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson_ratio))
        return cls(float(youngs_modulus), float(shear_modulus), float(density), name)

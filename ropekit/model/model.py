"""The immutable model: rods, constraints and loads, checked once when built."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..errors import ModelError
from .colliders import Collider, ContactSettings
from .motion import Motion
from .rod import Rod

DOF_NAMES = ("u", "v", "w", "du", "dv", "dw", "phi")
"""The seven unknowns of a node: displacements along (ix, iy, iz) [m], their s-derivatives, and
the torsion angle phi [rad] (DESIGN.md ordering; the paper orders them u, v, w, phi, w', v', u')."""


def _vec3(value, what: str) -> np.ndarray:
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ModelError(f"{what} must be three finite numbers, got {value!r}")
    return v


# ----------------------------------------------------------------------------- loads


@dataclass(frozen=True, eq=False)
class PointForce:
    """A dead force [N] in global components at arc length `at` of a rod."""

    rod: str
    at: str | float
    force: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", _vec3(self.force, "point_force force"))


@dataclass(frozen=True, eq=False)
class PointMoment:
    """A point moment [N m]: dead (about a fixed global axis) or, with `follower`, fixed in the
    section frame (its global components given at the reference configuration)."""

    rod: str
    at: str | float
    moment: np.ndarray
    follower: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "moment", _vec3(self.moment, "point_moment moment"))


@dataclass(frozen=True, eq=False)
class DistributedForce:
    """A dead force per unit length [N/m] in global components along the whole rod."""

    rod: str
    force: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "force", _vec3(self.force, "distributed_force force"))


# ----------------------------------------------------------------------------- constraints


@dataclass(frozen=True, eq=False)
class Pin:
    """The centerline point at `at` held at `position` [m] (default: where it is in the reference);
    a `motion` (Spin or Keyframes) moves it over time."""

    rod: str
    at: str | float
    position: np.ndarray | None = None
    motion: Motion | None = None


@dataclass(frozen=True, eq=False)
class Rotate:
    """A prescribed rotation about a global `axis` through the held point by `angle` [rad] at
    full load; at load factor lam the held frame is turned by lam * angle (any number of turns)."""

    axis: np.ndarray
    angle: float

    def __post_init__(self) -> None:
        axis = _vec3(self.axis, "rotate axis")
        if np.linalg.norm(axis) < 1e-12:
            raise ModelError(f"rotate axis must be a non-zero vector, got {self.axis!r}")
        if isinstance(self.angle, bool) or not isinstance(self.angle, (int, float, np.floating)) \
                or not np.isfinite(self.angle):
            raise ModelError(f"rotate angle must be a finite number of radians, got {self.angle!r}")
        object.__setattr__(self, "axis", axis / np.linalg.norm(axis))
        object.__setattr__(self, "angle", float(self.angle))

    def matrix(self, lam: float) -> np.ndarray:
        """The rotation by lam * angle about the axis (3, 3), Rodrigues' formula."""
        c, s = np.cos(lam * self.angle), np.sin(lam * self.angle)
        k = self.axis
        kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
        return c * np.eye(3) + s * kx + (1.0 - c) * np.outer(k, k)


@dataclass(frozen=True, eq=False)
class Clamp:
    """A pin plus the tangent direction and the section's roll at `at` (axial stretch stays free).

    `direction` (global, default the reference tangent) and `roll` [rad] about it set the held
    frame; with both defaults the section keeps its reference orientation. A `motion` turns the
    held frame and moves the held point over time (a spinning hub, an animated handle).
    In statics, `rotate` turns the held frame about a global axis by an angle proportional to
    the load factor (a twist that grows with the load), and `slide` (global) frees the held
    point along a direction: only its two components normal to `slide` are held.
    """

    rod: str
    at: str | float
    position: np.ndarray | None = None
    direction: np.ndarray | None = None
    roll: float = 0.0
    motion: Motion | None = None
    rotate: Rotate | None = None
    slide: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.slide is not None:
            slide = _vec3(self.slide, "clamp slide")
            if np.linalg.norm(slide) < 1e-12:
                raise ModelError(f"clamp slide must be a non-zero direction, got {self.slide!r}")
            object.__setattr__(self, "slide", slide / np.linalg.norm(slide))


@dataclass(frozen=True, eq=False)
class Fix:
    """Prescribed values of named nodal unknowns (see DOF_NAMES) at a node."""

    rod: str
    at: str | float
    values: dict = field(default_factory=dict)


@dataclass(frozen=True, eq=False)
class Joint:
    """A socket joint (Eq. 24): `rod` at `at` and `other` at `other_at` share their position."""

    rod: str
    at: str | float
    other: str
    other_at: str | float


@dataclass(frozen=True)
class Damping:
    """Rayleigh damping C = alpha M + beta K: alpha [1/s] (mass), beta [s] (stiffness)."""

    alpha: float = 0.0
    beta: float = 0.0

    def __post_init__(self) -> None:
        for key in ("alpha", "beta"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ModelError(f"damping {key} must be a non-negative number, got {v!r}")

    @classmethod
    def from_ratios(cls, ratios, frequencies) -> "Damping":
        """alpha, beta giving damping ratios (zeta1, zeta2) at frequencies (f1, f2) [Hz]:
        zeta = alpha / (2 omega) + beta omega / 2."""
        z = np.asarray(ratios, dtype=float)
        f = np.asarray(frequencies, dtype=float)
        if z.shape != (2,) or f.shape != (2,) or np.any(z < 0) or np.any(f <= 0) or f[0] == f[1]:
            raise ModelError("damping ratios need two non-negative ratios at two distinct positive frequencies")
        w = 2.0 * np.pi * f
        a = np.array([[1.0 / (2.0 * w[0]), w[0] / 2.0], [1.0 / (2.0 * w[1]), w[1] / 2.0]])
        alpha, beta = np.linalg.solve(a, z)
        if alpha < 0 or beta < 0:
            raise ModelError("these damping ratios need a negative Rayleigh coefficient; choose others")
        return cls(float(alpha), float(beta))

    @property
    def active(self) -> bool:
        return self.alpha > 0 or self.beta > 0


Load = PointForce | PointMoment | DistributedForce
Constraint = Pin | Clamp | Fix | Joint


@dataclass(frozen=True, eq=False)
class Model:
    """Rods, constraints and loads; gravity [m/s^2] acts on every rod as a dead load."""

    rods: tuple[Rod, ...]
    constraints: tuple = ()
    loads: tuple = ()
    gravity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    name: str = "scene"
    damping: Damping = field(default_factory=Damping)
    colliders: tuple = ()
    contact: ContactSettings | None = None  # None: no contact unless colliders or self_contact ask
    grooms: tuple = ()  # groom.Groom: which rods are the strands of a groom, for the bakers

    def __post_init__(self) -> None:
        object.__setattr__(self, "rods", tuple(self.rods))
        object.__setattr__(self, "colliders", tuple(self.colliders))
        for c in self.colliders:
            if not isinstance(c, Collider):
                raise ModelError(f"colliders must be Plane, Sphere, Capsule, Box or MeshCollider, got {c!r}")
        object.__setattr__(self, "constraints", tuple(self.constraints))
        object.__setattr__(self, "loads", tuple(self.loads))
        object.__setattr__(self, "gravity", _vec3(self.gravity, "gravity"))
        if not self.rods:
            raise ModelError("a model needs at least one rod")
        names = [r.name for r in self.rods]
        if len(set(names)) != len(names):
            raise ModelError(f"rod names must be unique, got {names}")
        for item in self.constraints + self.loads:
            rod = self.rod(item.rod)
            if hasattr(item, "at"):
                s = rod.arc_length(item.at, f"{type(item).__name__.lower()} at")
                if isinstance(item, Fix):
                    rod.node_at(s, "fix at")
                    bad = set(item.values) - set(DOF_NAMES)
                    if bad:
                        raise ModelError(f"fix values: unknown unknowns {sorted(bad)}; valid: {list(DOF_NAMES)}")
            if isinstance(item, Joint):
                self.rod(item.other).arc_length(item.other_at, "joint other_at")
        object.__setattr__(self, "grooms", tuple(self.grooms))
        for groom in self.grooms:
            missing = set(groom.rods) - set(names)
            if missing:
                raise ModelError(f"groom {groom.name!r}: its strands {sorted(missing)[:3]} are not rods of the model")

    def rod(self, name: str) -> Rod:
        return self.rods[self.rod_index(name)]

    def rod_index(self, name: str) -> int:
        index = self._rod_indices.get(name)
        if index is None:
            raise ModelError(f"unknown rod {name!r}; rods are {[r.name for r in self.rods][:20]}")
        return index

    @cached_property
    def strands(self) -> frozenset[str]:
        """The names of the rods that are strands of a groom."""
        return frozenset(name for groom in self.grooms for name in groom.rods)

    @cached_property
    def _rod_indices(self) -> dict[str, int]:
        return {r.name: i for i, r in enumerate(self.rods)}

    @cached_property
    def constraint_system(self):
        """The constraints as affine equations with their elimination, built once."""
        from ..constraints import ConstraintSystem

        return ConstraintSystem(self)

    @property
    def has_contact(self) -> bool:
        """Whether anything can touch: colliders, several rods, or a self-contacting rod, with
        contact not switched off (contact = None means on when colliders or self contact ask;
        rods touching each other need contact settings)."""
        return bool(self.colliders) or any(r.self_contact for r in self.rods) or \
            (self.contact is not None and len(self.rods) > 1)

    @cached_property
    def contact_system(self):
        """The contact geometry and barrier (contact.py), built once; None without contact."""
        if not self.has_contact:
            return None
        from ..contact import ContactSystem

        return ContactSystem(self)

    @cached_property
    def mesh(self):
        """The discretization (DOF layout, quadrature-point geometry), built once."""
        from ..fem.mesh import Mesh

        return Mesh(self)

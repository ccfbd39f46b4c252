"""A rod: a reference centerline with a section, a material and an element count."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ModelError
from .centerline import Centerline
from .material import Material
from .section import Section


REST_SHAPES = ("centerline", "straight")
"""Where a rod is free of stress: along its centerline, or straight (Rod.rest_shape)."""


@dataclass(frozen=True, eq=False)
class Rod:
    """One rod of `elements` equal elements along its centerline (closed centerlines make rings).

    `twist_turns` (closed rods only): whole turns of twist closed into the ring, its linking
    number relative to the reference frames; the closing element adds 2 pi twist_turns to the
    roll it reads at its end (the ring's phi goes once around by that much).
    `self_contact`: the rod may not pass through itself (contact.py; other rods and colliders
    are always contacts); `contact_radius` [m]: its thickness for contact (default: the
    radius of the circle bounding the section).
    `rest_shape`: "centerline" (the rod is stress-free along its centerline) or "straight" (it is
    stress-free straight: the centerline is only where it starts, bent against its stiffness, as
    a rope laid or tied along a path is; the twist of the centerline's frames is kept as
    stress-free, so the rod starts without torsion).
    `stretch_scale`: a factor on the axial stiffness EA only (not on the mass or bending). The
    cubic element cannot bend without some spurious stretch, so a very slender rod (hair: length
    1000 diameters) bends too stiffly at coarse meshes (membrane locking); a factor of 0.01
    removes most of it while the rod stays practically inextensible (docs/theory.md)."""

    name: str
    centerline: Centerline
    section: Section
    material: Material
    elements: int
    twist_turns: int = 0
    self_contact: bool = False
    contact_radius: float | None = None
    stretch_scale: float = 1.0
    rest_shape: str = "centerline"

    def __post_init__(self) -> None:
        if self.rest_shape not in REST_SHAPES:
            raise ModelError(f"rod {self.name!r}: rest_shape must be one of {REST_SHAPES}, got {self.rest_shape!r}")
        scale = self.stretch_scale
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or not (math.isfinite(scale) and 0 < scale <= 1):
            raise ModelError(f"rod {self.name!r}: stretch_scale must be a number in (0, 1], got {scale!r}")
        if not isinstance(self.elements, (int, np.integer)) or isinstance(self.elements, bool) or self.elements < 1:
            raise ModelError(f"rod {self.name!r}: elements must be a positive integer, got {self.elements!r}")
        if self.closed and self.elements < 3:
            raise ModelError(f"rod {self.name!r}: a closed rod needs at least 3 elements, got {self.elements}")
        if not isinstance(self.twist_turns, (int, np.integer)) or isinstance(self.twist_turns, bool):
            raise ModelError(f"rod {self.name!r}: twist_turns must be a whole number, got {self.twist_turns!r}")
        if not isinstance(self.self_contact, bool):
            raise ModelError(f"rod {self.name!r}: self_contact must be true or false, got {self.self_contact!r}")
        if self.contact_radius is not None and not (
                isinstance(self.contact_radius, (int, float)) and math.isfinite(self.contact_radius)
                and self.contact_radius > 0):
            raise ModelError(f"rod {self.name!r}: contact_radius must be a positive number, got {self.contact_radius!r}")
        if self.twist_turns and not self.closed:
            raise ModelError(f"rod {self.name!r}: twist_turns needs a closed centerline (an open rod is "
                             "twisted through its supports)")

    @property
    def thickness(self) -> float:
        """Contact radius [m]."""
        return self.contact_radius if self.contact_radius is not None else self.section.radius

    @property
    def length(self) -> float:
        return self.centerline.length

    @property
    def closed(self) -> bool:
        return self.centerline.closed

    @property
    def node_count(self) -> int:
        return self.elements if self.closed else self.elements + 1

    @property
    def node_s(self) -> np.ndarray:
        """Arc lengths of the nodes [m], (node_count,)."""
        return np.linspace(0.0, self.length, self.elements + 1)[: self.node_count]

    def arc_length(self, at: str | float, what: str = "at") -> float:
        """Resolve `at` ("start", "end" or an arc length [m]) to an arc length on this rod."""
        if isinstance(at, str):
            if at == "start":
                return 0.0
            if at == "end":
                return self.length
            raise ModelError(f"{what} must be 'start', 'end' or an arc length in m, got {at!r}")
        if isinstance(at, bool) or not isinstance(at, (int, float, np.floating, np.integer)) or not math.isfinite(at):
            raise ModelError(f"{what} must be 'start', 'end' or an arc length in m, got {at!r}")
        tol = 1e-9 * self.length
        if not -tol <= at <= self.length + tol:
            raise ModelError(f"{what} = {at} lies outside rod {self.name!r} (length {self.length:.6g} m)")
        return float(min(max(at, 0.0), self.length))

    def node_at(self, s: float, what: str = "at") -> int:
        """Index of the node at arc length s; fails when s is not at a node."""
        h = self.length / self.elements
        j = int(round(s / h))
        if abs(j * h - s) > 1e-9 * self.length:
            raise ModelError(f"{what} = {s} is not at a node of rod {self.name!r} (spacing {h:.6g} m)")
        return j % self.node_count

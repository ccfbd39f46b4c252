"""Immutable model descriptions: materials, sections, centerlines, rods, constraints, loads."""

from .centerline import Arc, Centerline, Circle, Curve, Helix, Line
from .material import Material
from .motion import Keyframes, Spin
from .model import (
    DOF_NAMES, Clamp, Damping, DistributedForce, Fix, Joint, Model, Pin, PointForce, PointMoment, Rotate,
)
from .rod import Rod
from .section import Section, circle, ellipse, rectangle, tube

__all__ = [
    "Arc", "Centerline", "Circle", "Curve", "Helix", "Line", "Material", "DOF_NAMES", "Clamp",
    "Damping", "DistributedForce", "Keyframes", "Spin", "Fix", "Joint", "Model", "Pin",
    "PointForce", "PointMoment", "Rod", "Rotate", "Section", "circle", "ellipse", "rectangle", "tube",
]

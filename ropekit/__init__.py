"""ropekit: geometrically exact rods (Duan, Li & Pai 2013) for rope, cable and hair assets."""

from .errors import ConstraintError, ConvergenceError, ModelError, RopekitError, SceneError
from .model import (
    Arc, Circle, Clamp, Curve, Damping, DistributedForce, Fix, Helix, Joint, Keyframes, Line,
    Material, Model, Pin, PointForce, PointMoment, Rod, Rotate, Spin, circle, ellipse, rectangle, tube,
)
from .solvers.arclength import ArcLengthSettings, solve_arclength
from .solvers.dynamic import DynamicSettings, solve_dynamic
from .solvers.shooting import ShootingSettings, solve_shooting
from .solvers.static import StaticSettings, solve_static
from .trajectory import Trajectory

__version__ = "0.1.0"

__all__ = [
    "ArcLengthSettings", "Rotate", "ShootingSettings", "solve_arclength", "solve_shooting",
    "Arc", "Circle", "Clamp", "ConstraintError", "ConvergenceError", "Curve", "Damping",
    "DistributedForce", "DynamicSettings", "Fix", "Helix", "Joint", "Keyframes", "Line", "Material",
    "Model", "ModelError", "Pin", "PointForce", "PointMoment", "Rod", "RopekitError", "SceneError",
    "Spin", "StaticSettings", "Trajectory", "circle", "ellipse", "rectangle", "solve_dynamic",
    "solve_static", "tube",
]

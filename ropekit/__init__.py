"""ropekit: geometrically exact rods (Duan, Li & Pai 2013) for rope, cable and hair assets.

Every public name is importable from here; the solvers (and with them numba and scipy) are
imported on first use, so that the command line starts quickly.
"""

from .errors import ConstraintError, ConvergenceError, ModelError, RopekitError, SceneError  # noqa: F401
from .lazy import exports

__version__ = "0.1.0"

_MODULES = {
    ".model": [
        "Arc", "Circle", "Clamp", "Curve", "Damping", "DistributedForce", "Fix", "Helix", "Joint", "Keyframes",
        "Line", "Material", "Model", "Pin", "PointForce", "PointMoment", "Rod", "Rotate", "Spin", "circle",
        "ellipse", "rectangle", "tube",
    ],
    ".solvers.arclength": ["ArcLengthSettings", "solve_arclength"],
    ".solvers.dynamic": ["DynamicSettings", "solve_dynamic"],
    ".solvers.shooting": ["ShootingSettings", "solve_shooting"],
    ".solvers.static": ["StaticSettings", "solve_static"],
    ".trajectory": ["Trajectory"],
}
__getattr__, __dir__, _LAZY = exports(__name__, _MODULES)
__all__ = sorted(["ConstraintError", "ConvergenceError", "ModelError", "RopekitError", "SceneError", *_LAZY])

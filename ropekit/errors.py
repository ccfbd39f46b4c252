"""Every user-facing failure of ropekit, each subclassing the matching builtin."""

from __future__ import annotations


class RopekitError(Exception):
    """Base class of ropekit's own errors."""


class ModelError(RopekitError, ValueError):
    """A model description that cannot be built: bad dimensions, names, arc lengths."""


class SceneError(ModelError):
    """A scene file that cannot be loaded; the message names the file and the key path."""

    def __init__(self, reason: str, *, file: str | None = None, key: str | None = None):
        self.reason = reason
        self.file = file
        self.key = key
        where = ": ".join(part for part in (file, key) if part)
        super().__init__(f"{where}: {reason}" if where else reason)


class ConstraintError(ModelError):
    """Constraints that contradict each other or cannot be satisfied."""


class ConvergenceError(RopekitError, RuntimeError):
    """A solver that finally failed; `result` keeps everything computed before the failure."""

    def __init__(self, message: str, result=None):
        super().__init__(message)
        self.result = result


class BakeError(ModelError):
    """Bake options or geometry that cannot be baked: an unknown option value, a rod that is not
    in the model, non-finite positions."""


class UsdError(ModelError):
    """A USD file or prim that cannot be read as asked; `field` names the input at fault
    ("file", "prim", "curve" or "time") so a scene loader can point at its key."""

    def __init__(self, reason: str, *, field: str = "file"):
        super().__init__(reason)
        self.field = field


class ResultError(ModelError):
    """A run folder that cannot be read back: a missing or damaged result.npz or scene.json."""


class PreviewError(ModelError):
    """Preview options that cannot be rendered: an unknown option value, a bad size, colour,
    camera or frame, or an output folder that is not a preview folder."""


class RenderError(RopekitError, RuntimeError):
    """Rendering that cannot run on this machine: no working OpenGL."""


class DependencyError(RopekitError, ImportError):
    """A package that this feature needs is not installed; the message says which and how to
    install it."""


class RunLogError(ResultError):
    """An MCAP run log that cannot be read back: missing, truncated or damaged."""

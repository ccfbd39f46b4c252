"""What a preview renders and writes: one immutable set of options, checked when it is made."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace

from ..errors import PreviewError

MODES = ("auto", "animation", "still", "turntable")
MOVIE_FORMATS = ("mp4", "gif", "none")
FIELDS = ("none", "strain", "twist", "moment")
MAX_SIZE = 8192


@dataclass(frozen=True)
class PreviewOptions:
    """Options of an off-screen preview (see docs/preview.md). Lengths in metres, global axes
    (Z up as simulated); colours are display RGB in [0, 1]."""

    width: int = 640  # image size [pixels]
    height: int = 480
    fps: float | None = None  # frames per second (default: the run's fps; statics 24)
    movie: str = "mp4"  # "mp4", "gif" or "none"
    frames: bool = True  # write every frame as a PNG
    mode: str = "auto"  # "animation", "still", "turntable"; auto: animation of a dynamic run, else a still
    frame: int = -1  # the time sample of a still or turntable (negative counts from the end)
    turntable_seconds: float = 4.0  # one turn of the camera
    camera_position: tuple[float, float, float] | None = None  # default: framed automatically
    camera_direction: tuple[float, float, float] = (0.4, -1.0, 0.35)  # from the target towards the camera
    look_at: tuple[float, float, float] | None = None  # default: the centre of the rods' bounds
    view_up: tuple[float, float, float] = (0.0, 0.0, 1.0)
    background: tuple[float, float, float] = (1.0, 1.0, 1.0)
    grid: bool = True  # a ground grid under the lowest point of the run
    stripes: bool = True  # a dark stripe along each tube: it winds as the rod twists
    color: tuple[float, float, float] = (0.80, 0.55, 0.30)
    color_by: str = "none"  # "strain" (axial e), "twist" (rho1 - k1), "moment" (bending |M|)
    color_range: tuple[float, float] | None = None  # default: the field's range over the rendered frames
    samples: int = 4  # tube rings per element
    sides: int = 16  # segments around a round section
    anti_aliasing: bool = True  # render at twice the size and average 2 x 2 blocks

    def __post_init__(self) -> None:
        for key, choices in (("mode", MODES), ("movie", MOVIE_FORMATS), ("color_by", FIELDS)):
            value = getattr(self, key)
            if value not in choices:
                raise PreviewError(f"{key} must be one of {', '.join(repr(c) for c in choices)}, got {value!r}")
        for key in ("frames", "grid", "stripes", "anti_aliasing"):
            if not isinstance(getattr(self, key), bool):
                raise PreviewError(f"{key} must be true or false, got {getattr(self, key)!r}")
        for key, least, most in (("width", 16, MAX_SIZE), ("height", 16, MAX_SIZE), ("samples", 1, 64),
                                 ("sides", 3, 256)):
            value = getattr(self, key)
            if not _integer(value) or not least <= value <= most:
                raise PreviewError(f"{key} must be an integer in [{least}, {most}], got {value!r}")
        if not _integer(self.frame):
            raise PreviewError(f"frame must be an integer, got {self.frame!r}")
        if self.movie == "mp4" and (self.width % 2 or self.height % 2):
            # H.264 in yuv420p (what players accept) halves the chroma resolution
            raise PreviewError(f"an mp4 needs an even width and height, got {self.width}x{self.height}")
        for key in ("fps", "turntable_seconds"):
            value = getattr(self, key)
            if value is not None and not (_number(value) and value > 0):
                raise PreviewError(f"{key} must be a positive number, got {value!r}")
        for key in ("camera_position", "look_at", "camera_direction", "view_up"):
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, _vector(key, value, nonzero=key in ("camera_direction", "view_up")))
        for key in ("background", "color"):
            value = tuple(getattr(self, key)) if isinstance(getattr(self, key), (list, tuple)) else ()
            if len(value) != 3 or not all(_number(c) and 0.0 <= c <= 1.0 for c in value):
                raise PreviewError(f"{key} must be three numbers in [0, 1], got {getattr(self, key)!r}")
            object.__setattr__(self, key, tuple(float(c) for c in value))
        if self.color_range is not None:
            value = tuple(self.color_range) if isinstance(self.color_range, (list, tuple)) else ()
            if len(value) != 2 or not all(_number(c) for c in value) or not value[0] < value[1]:
                raise PreviewError(f"color_range must be two increasing numbers [low, high], got {self.color_range!r}")
            object.__setattr__(self, "color_range", (float(value[0]), float(value[1])))

    def with_changes(self, **changes) -> "PreviewOptions":
        """A copy with some options changed; None values leave an option as it is."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise PreviewError(f"unknown preview option {unknown[0]!r}; options are: {', '.join(sorted(known))}")
        return replace(self, **{k: v for k, v in changes.items() if v is not None})


def _integer(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, numbers.Integral)


def _number(value) -> bool:
    return not isinstance(value, bool) and isinstance(value, numbers.Real) and math.isfinite(value)


def _vector(key: str, value, nonzero: bool) -> tuple[float, float, float]:
    items = tuple(value) if isinstance(value, (list, tuple)) else ()
    if len(items) != 3 or not all(_number(c) for c in items):
        raise PreviewError(f"{key} must be three numbers [x, y, z], got {value!r}")
    if nonzero and not any(items):
        raise PreviewError(f"{key} must be a non-zero vector, got [0, 0, 0]")
    return tuple(float(c) for c in items)

"""Time codes of a result's samples: seconds times frames per second, or load-step numbers."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..errors import BakeError
from .options import STATIC_FPS


class Timing(NamedTuple):
    codes: np.ndarray  # (T,) time code of each sample
    per_second: float  # time codes per second


def timing(trajectory, fps: float | None = None) -> Timing:
    """Time codes of `trajectory`'s samples. A dynamic result (one with rates) puts sample t [s]
    at time code t * fps, a whole number for output frames at the run's fps; `fps` defaults to
    the spacing of the samples. A static result puts load step k at time code k, `fps` (default
    STATIC_FPS) steps per second."""
    count = len(trajectory)
    if trajectory.qdot is None:
        return Timing(np.arange(count, dtype=float), float(fps or STATIC_FPS))
    time = np.asarray(trajectory.time, dtype=float)
    if fps is None:
        steps = np.diff(time)
        fps = 1.0 / float(np.median(steps)) if count > 1 and np.all(steps > 0) else STATIC_FPS
        fps = round(fps) if abs(fps - round(fps)) < 1e-6 * fps else fps
    codes = time * fps
    whole = np.round(codes)
    codes = np.where(np.abs(codes - whole) < 1e-6, whole, codes)
    if np.any(np.diff(codes) <= 0):
        raise BakeError("the result's sample times do not increase; cannot make time codes")
    return Timing(codes, float(fps))

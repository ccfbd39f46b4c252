"""Which time sample each preview frame shows, and at what time.

A dynamic result's sample at t [s] plays at t; a static result's load step k at k / fps (the
bake's time codes, ropekit.bake.timing). An animation at `fps` shows at t0 + j / fps the
sample nearest that time, so the run's own fps shows every sample once; a still or a turntable
shows one sample in every frame.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..bake.timing import timing
from ..errors import PreviewError
from .options import PreviewOptions


class Timeline(NamedTuple):
    samples: np.ndarray  # (F,) the time sample of each frame
    times: np.ndarray  # (F,) when the frame plays [s]
    fps: float  # frames per second of the movie
    mode: str  # "animation", "still" or "turntable"


def timeline(trajectory, options: PreviewOptions, run_fps: float | None = None) -> Timeline:
    """The frames of a preview of `trajectory` (`run_fps`: a dynamic run's output rate)."""
    count = len(trajectory)
    if count == 0:
        raise PreviewError("nothing to preview: the result has no time samples")
    codes = timing(trajectory, run_fps if trajectory.qdot is not None else options.fps)
    seconds = codes.codes / codes.per_second
    fps = float(options.fps or codes.per_second)
    mode = options.mode
    if mode == "auto":
        mode = "animation" if trajectory.qdot is not None and count > 1 else "still"
    if mode == "animation":
        frames = int(np.floor((seconds[-1] - seconds[0]) * fps + 1e-9)) + 1
        times = seconds[0] + np.arange(frames) / fps
        if count == 1:
            return Timeline(np.zeros(frames, dtype=int), times, fps, mode)
        after = np.clip(np.searchsorted(seconds, times), 1, count - 1)
        nearest = np.where(times - seconds[after - 1] <= seconds[after] - times, after - 1, after)
        return Timeline(nearest, times, fps, mode)
    frame = options.frame
    if not -count <= frame < count:
        raise PreviewError(f"frame {frame} is out of range: the result has {count} time samples (0 .. {count - 1})")
    frame %= count
    frames = 1 if mode == "still" else max(1, round(options.turntable_seconds * fps))
    return Timeline(np.full(frames, frame), seconds[frame] + np.arange(frames) / fps, fps, mode)

"""Movies of preview frames: H.264 MP4 through imageio-ffmpeg (its bundled ffmpeg), or an
animated GIF through imageio's Pillow plugin (the only module that imports imageio).

A movie is written under a temporary name in its folder and renamed when complete, so it
appears whole or not at all. The MP4 is encoded on one thread: x264 then gives the same bytes
for the same frames.
"""

from __future__ import annotations

import os
import uuid
from pathlib import Path

import numpy as np

from ..errors import DependencyError, PreviewError


def _imageio():
    try:
        import imageio.v2 as imageio
        import imageio.v3 as iio
    except ImportError as exc:
        raise DependencyError("preview movies need imageio and imageio-ffmpeg: "
                              "pip install imageio imageio-ffmpeg") from exc
    return imageio, iio


class MovieWriter:
    """Frames (height, width, 3) uint8 appended one at a time to `path` (.mp4 or .gif) at `fps`."""

    def __init__(self, path: str | os.PathLike, fps: float) -> None:
        self.path = Path(path)
        self.kind = self.path.suffix.lower().lstrip(".")
        if self.kind not in ("mp4", "gif"):
            raise PreviewError(f"{self.path}: movies are .mp4 or .gif files")
        self.fps = float(fps)
        self.tmp = self.path.parent / f".tmp-{uuid.uuid4().hex}.{self.kind}"
        self.frames: list[np.ndarray] = []  # a GIF is written at once (its palette spans all frames)
        self.writer = None
        if self.kind == "mp4":
            imageio, _ = _imageio()
            try:
                self.writer = imageio.get_writer(
                    self.tmp, format="FFMPEG", mode="I", fps=self.fps, codec="libx264", pixelformat="yuv420p",
                    macro_block_size=2, ffmpeg_log_level="error", output_params=["-threads", "1"])
            except (ImportError, RuntimeError) as exc:  # no ffmpeg binary
                raise DependencyError(f"cannot write {self.path.name}: {exc} (pip install imageio-ffmpeg)") from exc

    def append(self, image: np.ndarray) -> None:
        if self.writer is not None:
            self.writer.append_data(image)
        else:
            self.frames.append(image)

    def close(self) -> Path:
        """Finish the movie and rename it into place; returns its path."""
        try:
            if self.writer is not None:
                self.writer.close()
                self.writer = None
            else:
                _, iio = _imageio()
                # GIF delays are in hundredths of a second: 1000 / fps ms rounds to them
                iio.imwrite(self.tmp, np.stack(self.frames), plugin="pillow", extension=".gif",
                            duration=1000.0 / self.fps, loop=0)
            os.replace(self.tmp, self.path)
        finally:
            self.abort()
        return self.path

    def abort(self) -> None:
        """Drop a movie that will not be finished (nothing is left behind)."""
        if self.writer is not None:
            try:
                self.writer.close()
            finally:
                self.writer = None
        if self.tmp.exists():
            self.tmp.unlink()

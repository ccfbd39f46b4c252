"""Off-screen previews: the rods' tubes rendered with pyvista (VTK) into PNG frames and an MP4
or GIF, with no display and no GPU (see docs/preview.md).

pyvista and VTK are imported by `render` only, when the first frame is rendered; imageio by
`movie`, when a movie is written. Importing this package costs numpy only.
"""

from .options import PreviewOptions
from .outputs import Frame, Preview, preview_scene, render_frames, write_preview

__all__ = ["Frame", "Preview", "PreviewOptions", "preview_scene", "render_frames", "write_preview"]

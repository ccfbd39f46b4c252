"""Off-screen previews: the rods' tubes rendered with pyvista (VTK) into PNG frames and an MP4
or GIF, with no display and no GPU (see docs/preview.md).

pyvista and VTK are imported by `render` only, when the first frame is rendered; imageio by
`movie`, when a movie is written. The names are imported on first use, so that the command line
can read the options' choices without loading the solvers.
"""

from ..lazy import exports

_MODULES = {
    ".options": ["PreviewOptions"],
    ".outputs": ["Frame", "Preview", "preview_scene", "render_frames", "write_preview"],
}
__getattr__, __dir__, __all__ = exports(__name__, _MODULES)

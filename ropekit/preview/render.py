"""The off-screen renderer: one pyvista Plotter, reused for every frame (the only module that
imports pyvista or VTK, and only when a Renderer is made).

Tubes keep their topology, so each frame only rewrites the points, normals and colour values of
meshes already on the GPU. Shading is smooth from the tube's own section normals (pyvista's
`smooth_shading` would recompute normals in a pipeline on every frame); the stripe is a texture
over the tube's texture coordinates, multiplied into the lit colour. `Plotter.screenshot()`
renders only on its first call, so every frame renders explicitly before it is read back.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..bake.tube import TubeTopology
from ..errors import DependencyError
from .framing import Camera
from .gl import configure_environment

DIVERGING = np.array([[0.23, 0.30, 0.75], [0.87, 0.87, 0.87], [0.71, 0.02, 0.15]])
"""Colour map of signed fields: blue (negative), grey (zero), red (positive)."""

SEQUENTIAL = np.array([[0.99, 0.96, 0.80], [0.99, 0.65, 0.25], [0.85, 0.20, 0.10], [0.45, 0.0, 0.15]])
"""Colour map of magnitudes: pale yellow (zero) to dark red."""

GRID_COLOR = (0.62, 0.64, 0.68)
COLLIDER_COLOR = (0.55, 0.58, 0.62)
HAIR_COLOR = (0.35, 0.22, 0.12)
SKIN_COLOR = (0.85, 0.72, 0.62)


class Tube(NamedTuple):
    mesh: object  # pyvista.PolyData: its point arrays are rewritten in place every frame
    normals: np.ndarray  # view of the mesh's normals
    values: np.ndarray | None  # view of the mesh's field values (colour by field), or None


def _pyvista():
    configure_environment()
    try:
        import pyvista
    except ImportError as exc:  # a core dependency; a broken install still gets a clear message
        raise DependencyError("previews need pyvista and vtk: pip install pyvista vtk") from exc
    return pyvista


def color_table(stops: np.ndarray, count: int = 256) -> np.ndarray:
    """(count, 4) RGBA uint8: the colours `stops` (k, 3) in [0, 1] spaced evenly, linearly between."""
    x = np.linspace(0.0, 1.0, count)
    at = np.linspace(0.0, 1.0, len(stops))
    rgb = np.stack([np.interp(x, at, stops[:, c]) for c in range(3)], axis=1)
    return np.concatenate([np.round(255 * rgb), np.full((count, 1), 255)], axis=1).astype(np.uint8)


class Renderer:
    """An off-screen plotter making `width` x `height` images with a `background` colour (RGB in
    [0, 1]). With `anti_aliasing` it renders at twice the size and averages each 2 x 2 block:
    on Mesa's software rasterizer that costs about 4x a plain frame, where VTK's own SSAA pass
    costs about 9x and 4x multisampling 6x (its FXAA needs a display)."""

    def __init__(self, width: int, height: int, background=(1.0, 1.0, 1.0), anti_aliasing: bool = True) -> None:
        pv = _pyvista()
        self._pv = pv
        self.size = (int(width), int(height))
        self.factor = 2 if anti_aliasing else 1
        window = [self.factor * self.size[0], self.factor * self.size[1]]
        self.plotter = pv.Plotter(off_screen=True, window_size=window, lighting="light kit")
        self.plotter.set_background(tuple(background))
        self.plotter.ren_win.SetMultiSamples(0)

    def __enter__(self) -> "Renderer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self.plotter is not None:
            self.plotter.close()
            self.plotter = None

    def add_tube(self, topology: TubeTopology, color, stripe: np.ndarray | None = None,
                 field: tuple[str, tuple[float, float], bool] | None = None) -> Tube:
        """A tube mesh in the tube's topology, placed later by `update_tube`. `stripe`: a
        (h, w, 3) uint8 texture over u (around) and v (along); `field`: (colour bar title,
        value range, signed) to colour it by per-vertex values."""
        pv = self._pv
        count = topology.vertex_count
        mesh = pv.PolyData.from_regular_faces(np.zeros((count, 3)), topology.triangles)
        mesh.point_data["Normals"] = np.zeros((count, 3))
        mesh.point_data.active_normals_name = "Normals"
        mesh.active_texture_coordinates = np.asarray(topology.uv, dtype=np.float32)
        # some ambient light keeps a rope a few pixels thick in its colour (its lit centre is narrow)
        kwargs = dict(color=tuple(color), smooth_shading=False, ambient=0.3, diffuse=0.8, specular=0.2,
                      specular_power=20.0, texture=None if stripe is None else pv.Texture(stripe))
        values = None
        if field is not None:
            title, (low, high), signed = field
            mesh.point_data["field"] = np.zeros(count)
            table = pv.LookupTable(values=color_table(DIVERGING if signed else SEQUENTIAL))
            table.scalar_range = (low, high)
            kwargs.update(scalars="field", cmap=table, clim=(low, high), show_scalar_bar=True,
                          scalar_bar_args=dict(title=title, color=(0.1, 0.1, 0.1), vertical=False,
                                               position_x=0.2, position_y=0.03, width=0.6, height=0.09,
                                               fmt="%.3g", n_labels=5))
            kwargs.pop("color")
            values = mesh.point_data["field"]
        actor = self.plotter.add_mesh(mesh, reset_camera=False, **kwargs)
        if field is not None:
            self.plotter.scalar_bar.SetTextPositionToPrecedeScalarBar()  # labels under the bar, title over it
        actor.prop.interpolation = "phong"  # smooth: shaded from the point normals
        return Tube(mesh, mesh.point_data["Normals"], values)

    def update_tube(self, tube: Tube, points: np.ndarray, normals: np.ndarray,
                    values: np.ndarray | None = None) -> None:
        """Place a tube: vertex positions and normals (V, 3), field values (V,) when coloured."""
        tube.mesh.points[:] = points
        tube.mesh.GetPoints().Modified()
        tube.normals[:] = normals
        tube.mesh.GetPointData().GetNormals().Modified()
        if tube.values is not None and values is not None:
            tube.values[:] = values
            tube.mesh.GetPointData().GetArray("field").Modified()

    def add_lines(self, points: np.ndarray, segments: np.ndarray, color=GRID_COLOR) -> None:
        """Static line segments (S, 2) between points (P, 3), unlit (the ground grid)."""
        pv = self._pv
        cells = np.hstack([np.full((len(segments), 1), 2), segments]).ravel()
        self.plotter.add_mesh(pv.PolyData(np.asarray(points, dtype=float), lines=cells), color=tuple(color),
                              lighting=False, line_width=float(self.factor), reset_camera=False)

    def add_mesh(self, vertices: np.ndarray, triangles: np.ndarray, color=COLLIDER_COLOR):
        """A triangle mesh: vertices (V, 3) [m], triangles (F, 3) (a collider, a groom's root
        surface); returns it, for `update_points` when it moves."""
        mesh = self._pv.PolyData.from_regular_faces(np.asarray(vertices, dtype=float), np.asarray(triangles))
        self.plotter.add_mesh(mesh, color=tuple(color), smooth_shading=False, reset_camera=False)
        return mesh

    def add_strands(self, count: int, points_per_strand: int, color=HAIR_COLOR, width_px: float = 1.5):
        """`count` polylines of `points_per_strand` points each (a groom's strands), lit as lines
        of `width_px` pixels; placed later by `update_points`. Returns the mesh."""
        pv = self._pv
        n = points_per_strand
        cells = np.hstack([np.full((count, 1), n), np.arange(count * n).reshape(count, n)]).ravel()
        mesh = pv.PolyData(np.zeros((count * n, 3)), lines=cells)
        self.plotter.add_mesh(mesh, color=tuple(color), line_width=float(width_px * self.factor), ambient=0.4,
                              reset_camera=False)
        return mesh

    @staticmethod
    def update_points(mesh, points: np.ndarray) -> None:
        """New vertex positions (V, 3) for a mesh of add_strands or add_mesh."""
        mesh.points[:] = points
        mesh.GetPoints().Modified()

    def set_camera(self, camera: Camera) -> None:
        cam = self.plotter.camera
        cam.position = tuple(camera.position)
        cam.focal_point = tuple(camera.focal_point)
        cam.up = tuple(camera.view_up)
        cam.view_angle = float(camera.view_angle)

    def image(self) -> np.ndarray:
        """Render and read back the frame: (height, width, 3) uint8, row 0 at the top."""
        self.plotter.renderer.ResetCameraClippingRange()
        self.plotter.render()
        image = np.asarray(self.plotter.screenshot(return_img=True))
        return image if self.factor == 1 else box_filter(image, self.factor)


def box_filter(image: np.ndarray, factor: int) -> np.ndarray:
    """(h / f, w / f, 3) uint8: the mean of every f x f block of `image` (h, w, 3), rounded."""
    total = np.zeros((image.shape[0] // factor, image.shape[1] // factor, image.shape[2]), dtype=np.uint16)
    for i in range(factor):  # f^2 strided views (4 for f = 2), each a whole-image array operation
        for j in range(factor):
            total += image[i::factor, j::factor]
    return ((total + factor * factor // 2) // (factor * factor)).astype(np.uint8)

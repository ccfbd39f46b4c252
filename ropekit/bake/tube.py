"""Swept tube meshes of rods: fixed topology, the section following the frames.

A ring of vertices sits at every sample of the rod; the section outline (circle, ellipse or
rectangle) lies in the plane of (i2, i3), so twist turns the rings. Texture coordinates: `u`
runs once around the outline, from 0 to 1 (fraction of its perimeter), `v` along the rod in
metres of reference arc length, so a texture keeps its scale whatever the rod's length and
moves with the material. Open rods get flat end caps; closed rods join their last ring to the
first (the seam ring repeats the first ring's positions with v = L, so only the UVs are cut).

The topology is built once in numpy; `sweep` places it for any number of frames. trimesh is
used only to wrap a placed tube and to write GLB / OBJ / PLY, always with `process=False` so
no vertex is merged and the topology stays the same across frames.
"""

from __future__ import annotations

import math
import os
from typing import NamedTuple

import numpy as np

from ..atomic import write_bytes_atomic
from ..errors import BakeError
from ..model.section import Section


class Profile(NamedTuple):
    """A section outline in section coordinates (y along i2, z along i3), counterclockwise
    about i1. Hard edges (rectangle corners) repeat a point with each face's normal."""

    points: np.ndarray  # (m, 2) [m]
    normals: np.ndarray  # (m, 2) unit outward normals
    u: np.ndarray  # (m,) fraction of the perimeter, 0 .. 1
    edges: np.ndarray  # (e, 2) profile vertex pairs that make the side quads
    outline: np.ndarray  # (k,) the distinct points in order, for the end caps


def section_profile(section: Section, sides: int = 16) -> Profile:
    """The outline of `section`: circle and tube (outer surface) and ellipse with `sides`
    segments, rectangle with its four faces."""
    if isinstance(sides, bool) or not isinstance(sides, (int, np.integer)) or sides < 3:
        raise BakeError(f"tube sides must be an integer >= 3, got {sides!r}")
    if section.shape == "rectangle":
        w, h = section.width / 2.0, section.height / 2.0
        corners = np.array([[w, -h], [w, h], [-w, h], [-w, -h]])
        face_normals = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]])
        points = np.stack([corners, np.roll(corners, -1, axis=0)], axis=1).reshape(8, 2)
        normals = np.repeat(face_normals, 2, axis=0)
        side = np.linalg.norm(np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1)
        start = np.concatenate([[0.0], np.cumsum(side)])
        u = np.stack([start[:-1], start[1:]], axis=1).ravel() / start[-1]
        edges = np.arange(8).reshape(4, 2)
        return Profile(points, normals, u, edges, np.arange(0, 8, 2))
    a, b = section.width / 2.0, section.height / 2.0  # circle, tube: a == b
    theta = 2.0 * math.pi * np.arange(sides + 1) / sides
    c, s = np.cos(theta), np.sin(theta)
    c[-1], s[-1] = 1.0, 0.0  # the seam vertex repeats the first exactly
    points = np.stack([a * c, b * s], axis=1)
    normals = np.stack([b * c, a * s], axis=1)
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    chord = np.linalg.norm(np.diff(points, axis=0), axis=1)
    length = np.concatenate([[0.0], np.cumsum(chord)])
    u = length / length[-1]
    edges = np.stack([np.arange(sides), np.arange(1, sides + 1)], axis=1)
    return Profile(points, normals, u, edges, np.arange(sides))


class TubeTopology(NamedTuple):
    """The fixed part of a tube: what carries every vertex and how vertices make faces."""

    sample: np.ndarray  # (V,) index of the rod sample whose position and frame carry the vertex
    offsets: np.ndarray  # (V, 2) section coordinates (y, z) [m]
    normals: np.ndarray  # (V, 3) normal components along (i1, i2, i3)
    s: np.ndarray  # (V,) reference arc length of the vertex [m] (L on a closed rod's seam ring)
    uv: np.ndarray  # (V, 2) texture coordinates: u around (0..1), v along [m]
    face_counts: np.ndarray  # (F,) vertices per face: 4 (sides) or 3 (caps)
    face_indices: np.ndarray  # (sum face_counts,) vertex indices, counterclockwise seen from outside
    triangles: np.ndarray  # (F3, 3) the same faces as triangles

    @property
    def vertex_count(self) -> int:
        return len(self.sample)


def tube_topology(s: np.ndarray, length: float, closed: bool, profile: Profile) -> TubeTopology:
    """The tube over samples at arc lengths `s` (n,) [m] of a rod of reference length `length`."""
    n, m = len(s), len(profile.points)
    ring_sample = np.append(np.arange(n), 0) if closed else np.arange(n)
    ring_s = np.append(s, length) if closed else np.asarray(s, dtype=float)
    rings = len(ring_sample)

    sample = np.repeat(ring_sample, m)
    offsets = np.tile(profile.points, (rings, 1))
    normals = np.zeros((rings * m, 3))
    normals[:, 1:] = np.tile(profile.normals, (rings, 1))
    vs = np.repeat(ring_s, m)
    uv = np.stack([np.tile(profile.u, rings), vs], axis=1)

    base = (np.arange(rings - 1) * m)[:, None]  # first vertex of each ring but the last
    a = (base + profile.edges[:, 0]).ravel()
    b = (base + profile.edges[:, 1]).ravel()
    quads = np.stack([a, b, b + m, a + m], axis=1)

    vertices = [(sample, offsets, normals, vs, uv)]
    triangles = [quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]]
    faces, counts = [quads.ravel()], [np.full(len(quads), 4)]
    if not closed:
        first = rings * m
        for end, facing in ((0, -1.0), (n - 1, 1.0)):
            *cap, tri = _cap(profile, first, end, ring_s[end], facing)
            vertices.append(cap)
            first += len(cap[0])
            triangles.append(tri)
            faces.append(tri.ravel())
            counts.append(np.full(len(tri), 3))
    sample, offsets, normals, vs, uv = (np.concatenate(part) for part in zip(*vertices))
    return TubeTopology(sample, offsets, normals, vs, uv, np.concatenate(counts).astype(np.int32),
                        np.concatenate(faces).astype(np.int32), np.vstack(triangles).astype(np.int64))


def _cap(profile: Profile, first: int, sample: int, s: float, facing: float):
    """A flat end cap facing `facing` i1: a center vertex (index `first`) and the outline, as
    (sample, offsets, normals, s, uv) of its vertices and its triangles. Cap UVs map the
    section's bounding disc onto the unit square."""
    k = len(profile.outline)
    points = np.vstack([[0.0, 0.0], profile.points[profile.outline]])
    normals = np.zeros((k + 1, 3))
    normals[:, 0] = facing
    rho = float(np.max(np.linalg.norm(points, axis=1)))
    uv = 0.5 + points / (2.0 * rho)
    center = np.full(k, first)
    ring = first + 1 + np.arange(k)
    following = first + 1 + (np.arange(k) + 1) % k
    # counterclockwise seen from outside: the end cap faces +i1, the start cap -i1
    tri = np.stack([center, ring, following] if facing > 0 else [center, following, ring], axis=1)
    return np.full(k + 1, sample), points, normals, np.full(k + 1, s), uv, tri


def sweep(topology: TubeTopology, positions: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertex positions and unit normals (..., V, 3) of the tube placed on centerline samples
    `positions` (..., n, 3) with frames (..., n, 3, 3) (rows i1, i2, i3)."""
    f = frames[..., topology.sample, :, :]
    y, z = topology.offsets[:, 0:1], topology.offsets[:, 1:2]
    points = positions[..., topology.sample, :] + y * f[..., 1, :] + z * f[..., 2, :]
    normals = np.einsum("vk,...vkc->...vc", topology.normals, f)
    return points, normals


def to_trimesh(topology: TubeTopology, points: np.ndarray, normals: np.ndarray | None = None, name: str = "tube",
               color=(0.72, 0.52, 0.32), roughness: float = 0.6):
    """A trimesh.Trimesh of one placed tube: triangles, vertex normals, UVs and a PBR material
    (`color` linear RGB in [0, 1]); unprocessed, so no vertex is merged."""
    trimesh = _trimesh()
    material = trimesh.visual.material.PBRMaterial(name=name, baseColorFactor=[*color, 1.0],
                                                   roughnessFactor=roughness, metallicFactor=0.0)
    return trimesh.Trimesh(vertices=points, faces=topology.triangles, vertex_normals=normals,
                           visual=trimesh.visual.TextureVisuals(uv=topology.uv, material=material), process=False)


MESH_FORMATS = ("glb", "obj", "ply")


def export_meshes(path: str | os.PathLike, meshes: dict) -> None:
    """Write trimesh meshes (name -> Trimesh) to one GLB, OBJ or PLY file, chosen by the file's
    extension; PLY holds one mesh, so the rods are concatenated. Written to a temporary file in
    the target folder, then renamed into place."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in MESH_FORMATS:
        got = f"'.{ext}'" if ext else "no extension"
        raise BakeError(f"{path}: mesh files must end in .glb, .obj or .ply, got {got}")
    if not meshes:
        raise BakeError(f"{path}: no meshes to write")
    trimesh = _trimesh()
    if ext == "ply":  # one mesh: the rods' vertices stacked, their faces renumbered
        parts = list(meshes.values())
        offsets = np.cumsum([0] + [len(m.vertices) for m in parts[:-1]])
        item = trimesh.Trimesh(np.vstack([m.vertices for m in parts]),
                               np.vstack([m.faces + k for m, k in zip(parts, offsets)]),
                               vertex_normals=np.vstack([m.vertex_normals for m in parts]), process=False)
    else:
        item = trimesh.Scene()
        for name, mesh in meshes.items():
            item.add_geometry(mesh, node_name=name, geom_name=name)
    files = {}
    if ext == "obj":
        mtl = os.path.splitext(os.path.basename(path))[0] + ".mtl"
        text, files = trimesh.exchange.obj.export_obj(item, include_normals=True, include_texture=True,
                                                      return_texture=True, mtl_name=mtl)
        data = text.encode("utf-8")
    else:
        data = item.export(file_type=ext)
    for name, content in files.items():  # the material library of an OBJ
        write_bytes_atomic(os.path.join(os.path.dirname(os.path.abspath(path)), name), content)
    write_bytes_atomic(path, data)




def _trimesh():
    try:
        import trimesh
    except ImportError as exc:  # a core dependency; a broken install still gets a clear message
        raise BakeError("mesh export needs trimesh: pip install trimesh") from exc
    return trimesh

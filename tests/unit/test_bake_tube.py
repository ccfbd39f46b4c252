"""Swept tube meshes: topology, caps and seams, normals, UVs, twist, and GLB / OBJ / PLY files."""

from __future__ import annotations

import math
import struct
import zlib

import numpy as np
import pytest
import trimesh

import ropekit as rk
from ropekit.bake.options import BakeOptions
from ropekit.bake.outputs import export_frame, frame_meshes
from ropekit.bake.sampling import sample_rod
from ropekit.bake.texture import STRIPE_BAND, png_bytes, stripe_image
from ropekit.bake.tube import section_profile, sweep, to_trimesh, tube_topology
from ropekit.errors import BakeError

from bake_states import ring_state_trajectory, straight_state_trajectory

SECTIONS = {
    "circle": rk.circle(0.02),
    "tube": rk.tube(0.02, 0.01),
    "ellipse": rk.ellipse(0.03, 0.01),
    "rectangle": rk.rectangle(0.03, 0.01),
}


def straight(section, closed=False, n=11, length=1.0):
    s = np.linspace(0.0, length, n)
    s = s[:-1] if closed else s
    topology = tube_topology(s, length, closed, section_profile(section, 24))
    positions = np.stack([s, np.zeros_like(s), np.zeros_like(s)], axis=1)
    return topology, sweep(topology, positions, np.broadcast_to(np.eye(3), (len(s), 3, 3)))


def outline_area(profile) -> float:
    p = profile.points[profile.outline]
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


@pytest.mark.parametrize("name", SECTIONS)
def test_open_tube_is_a_closed_surface_with_outward_normals(name):
    """Merging the repeated seam and cap vertices gives a watertight surface of Euler number 2
    (a sphere), wound consistently, enclosing the prism: volume = outline area x length
    (identity, to round-off). Normals are unit and outward (positive on every face)."""
    section = SECTIONS[name]
    topology, (points, normals) = straight(section)
    merged = trimesh.Trimesh(points, topology.triangles, process=True)
    assert merged.is_watertight and merged.is_winding_consistent and merged.euler_number == 2
    area = outline_area(section_profile(section, 24))
    assert merged.volume == pytest.approx(area * 1.0, rel=1e-12)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-15)
    face = trimesh.Trimesh(points, topology.triangles, process=False).face_normals
    assert np.min(np.sum(face * normals[topology.triangles].mean(axis=1), axis=1)) > 0.5


@pytest.mark.parametrize("name", ["circle", "rectangle"])
def test_closed_tube_is_seamless(name):
    """A closed rod's tube is a torus (Euler number 0) once the seam ring is merged; the seam
    ring repeats the first ring's positions and normals exactly, with v = L."""
    trajectory = ring_state_trajectory()
    samples = sample_rod(trajectory, "ring", 3)
    topology = tube_topology(samples.s, samples.length, True, section_profile(SECTIONS[name], 16))
    points, normals = sweep(topology, samples.positions[-1], samples.frames[-1])
    merged = trimesh.Trimesh(points, topology.triangles, process=True)
    assert merged.is_watertight and merged.is_winding_consistent and merged.euler_number == 0
    m = len(section_profile(SECTIONS[name], 16).points)
    n = len(samples.s)
    np.testing.assert_array_equal(points[n * m:(n + 1) * m], points[:m])
    np.testing.assert_array_equal(normals[n * m:(n + 1) * m], normals[:m])
    np.testing.assert_array_equal(topology.uv[n * m:(n + 1) * m, 1], samples.length)


def test_uvs_run_around_and_along_in_metres():
    topology, _ = straight(SECTIONS["ellipse"], length=2.5)
    profile = section_profile(SECTIONS["ellipse"], 24)
    sides = topology.face_counts == 4
    side_vertices = np.unique(topology.face_indices[: 4 * np.count_nonzero(sides)])
    u, v = topology.uv[side_vertices].T
    assert u.min() == 0.0 and u.max() == 1.0
    np.testing.assert_array_equal(v, topology.s[side_vertices])  # v is the reference arc length [m]
    assert v.max() == 2.5
    # u is the fraction of the perimeter: equal steps of chord length between outline points
    chord = np.linalg.norm(np.diff(profile.points, axis=0), axis=1)
    np.testing.assert_allclose(np.diff(profile.u), chord / chord.sum(), rtol=1e-12)


def test_twist_turns_the_rings():
    """A rod twisted by phi(s) = 2 rad * s at t = 1 (and straight otherwise, up to the
    prescribed wave): each ring's first vertex lies at the section's y offset along i2, and i2
    turns about the tangent as the frames say (Trajectory frames, identity)."""
    trajectory = straight_state_trajectory()
    samples = sample_rod(trajectory, "rope", 2)
    section = trajectory.model.rods[0].section
    topology = tube_topology(samples.s, samples.length, False, section_profile(section, 8))
    points, _ = sweep(topology, samples.positions[-1], samples.frames[-1])
    m = 9
    first = points[0:len(samples.s) * m:m]
    np.testing.assert_allclose(first - samples.positions[-1], section.width / 2 * samples.frames[-1, :, 1],
                               rtol=0, atol=1e-15)
    # the ring turns: i2 at the end is far from i2 at the start
    i2 = samples.frames[-1, :, 1]
    assert np.dot(i2[0], i2[-1]) < math.cos(1.5)


def test_topology_is_fixed_and_trimesh_keeps_it():
    trajectory = straight_state_trajectory()
    samples = sample_rod(trajectory, "rope", 2)
    topology = tube_topology(samples.s, samples.length, False, section_profile(SECTIONS["circle"], 8))
    all_points, all_normals = sweep(topology, samples.positions, samples.frames)
    assert all_points.shape == (len(trajectory), topology.vertex_count, 3)
    for t in range(len(trajectory)):
        mesh = to_trimesh(topology, all_points[t], all_normals[t])
        assert mesh.vertices.shape == (topology.vertex_count, 3)  # nothing merged (process=False)
        np.testing.assert_array_equal(mesh.faces, topology.triangles)
        np.testing.assert_array_equal(mesh.vertices, all_points[t])


def test_bad_tube_requests():
    with pytest.raises(BakeError, match="tube sides must be an integer >= 3, got 2"):
        section_profile(SECTIONS["circle"], 2)


@pytest.mark.parametrize("ext", ["glb", "obj", "ply"])
def test_frame_files_read_back(tmp_path, ext):
    """One frame's tubes to a mesh file and back with trimesh: same vertices (float32 in GLB;
    OBJ with 8 digits), Y up for GLB as glTF requires."""
    trajectory = straight_state_trajectory()
    options = BakeOptions(sides=8, samples=2)
    path = tmp_path / f"frame.{ext}"
    export_frame(trajectory, path, frame=2, options=options)
    expected = frame_meshes(trajectory, 2, options)["rope"].vertices
    if ext == "glb":
        expected = expected @ np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]).T
    back = trimesh.load(path, process=False, force="mesh")
    assert back.vertices.shape == expected.shape
    np.testing.assert_allclose(back.vertices, expected, rtol=0, atol=1e-7)
    if ext == "obj":
        assert (tmp_path / "frame.mtl").is_file()
        assert len(back.visual.uv) == len(expected)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([f"frame.{ext}"] + (["frame.mtl"] if ext == "obj" else []))


def test_frame_file_errors_leave_nothing(tmp_path):
    trajectory = straight_state_trajectory()
    with pytest.raises(BakeError, match=r"must end in \.glb, \.obj or \.ply"):
        export_frame(trajectory, tmp_path / "frame.stl")
    with pytest.raises(BakeError, match="frame 5 is out of range: the result has 5 time samples"):
        export_frame(trajectory, tmp_path / "frame.glb", frame=5)
    assert list(tmp_path.iterdir()) == []


def test_stripe_texture_png():
    """The PNG decodes (by its specification: chunks, CRCs, zlib, filter 0) to the image: white,
    with the dark band where u is in STRIPE_BAND."""
    image = stripe_image(64, 8)
    data = png_bytes(image)
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    chunks, pos = {}, 8
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind, body = data[pos + 4:pos + 8], data[pos + 8:pos + 8 + length]
        (crc,) = struct.unpack(">I", data[pos + 8 + length:pos + 12 + length])
        assert crc == zlib.crc32(kind + body)
        chunks[kind] = body
        pos += 12 + length
    width, height, depth, color, *_ = struct.unpack(">IIBBBBB", chunks[b"IHDR"])
    assert (width, height, depth, color) == (64, 8, 8, 2)
    rows = np.frombuffer(zlib.decompress(chunks[b"IDAT"]), np.uint8).reshape(8, 1 + 64 * 3)
    assert np.all(rows[:, 0] == 0)
    np.testing.assert_array_equal(rows[:, 1:].reshape(8, 64, 3), image)
    u = (np.arange(64) + 0.5) / 64
    band = (u >= STRIPE_BAND[0]) & (u < STRIPE_BAND[1])
    assert np.all(image[:, band] < 60) and np.all(image[:, ~band] == 255)
    assert png_bytes(stripe_image(64, 8)) == data

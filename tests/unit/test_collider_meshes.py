"""display_meshes: the colliders that bakes and previews draw, named, planes sized to the scene."""

import numpy as np

import ropekit as rk
from ropekit.model.colliders import Plane, Sphere, display_meshes


def model(colliders=()):
    rod = rk.Rod("rope", rk.Line([0, 0, 1], [1, 0, 1], up=[0, 1, 0]), rk.circle(0.01),
                 rk.Material.from_moduli(1e6, poisson_ratio=0.45, density=1000.0), elements=4)
    return rk.Model([rod], colliders=list(colliders))


def test_no_colliders_no_meshes():
    assert display_meshes(model()) == {}


def test_names_sizes_and_planes_left_out():
    meshes = display_meshes(model([Plane(point=[5, 5, 0]), Sphere(center=[0.5, 0, 0.3], radius=0.2)]))
    assert list(meshes) == ["plane_0", "sphere_1"]
    sphere = meshes["sphere_1"]
    np.testing.assert_allclose(np.linalg.norm(sphere.vertices - [0.5, 0, 0.3], axis=1), 0.2, rtol=1e-9)
    plane = np.asarray(meshes["plane_0"].vertices)
    np.testing.assert_allclose(plane[:, 2], 0.0, atol=1e-12)  # in the plane ...
    np.testing.assert_allclose(plane[:, :2].mean(axis=0), [0.5, 0.0], atol=1e-12)  # ... under the scene's centre
    size = 1.0  # the scene (rod and sphere) spans 1 m along x
    np.testing.assert_allclose(np.ptp(plane[:, :2], axis=0), 3 * size, rtol=1e-9)
    assert list(display_meshes(model([Plane(), Sphere(radius=0.1)]), planes=False)) == ["sphere_1"]

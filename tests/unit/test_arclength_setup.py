"""Clamp rotations and slides as affine rows, arc-length settings and scene keys, and the
stability helpers (inertia and eigenvalues nearest zero of a banded reduced tangent)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ropekit as rk
from ropekit.constraints import reduce
from ropekit.errors import ModelError, SceneError
from ropekit.fem.blocks import BlockMatrix
from ropekit.scene import scene_from_dict
from ropekit.solvers.stability import _negative_pivots, reduced_stability

MATERIAL = rk.Material.from_moduli(1e7, poisson_ratio=0.3)


def _rod(elements=4):
    return rk.Rod("r", rk.Line([0, 0, 0], [1, 0, 0], up=[0, 0, 1]), rk.circle(0.01), MATERIAL, elements)


def test_slide_frees_only_the_slide_direction():
    model = rk.Model([_rod()], [rk.Clamp("r", "start"), rk.Clamp("r", "end", slide=[1, 1, 0])])
    red = reduce(model, 1.0)
    end = model.mesh.node_dofs(0, 4)[:3]
    span = red.basis[end].toarray()  # the free motions of the end point (reference = global here)
    assert np.linalg.matrix_rank(span, tol=1e-10) == 1
    direction = span[:, np.argmax(np.abs(span).sum(axis=0))]
    np.testing.assert_allclose(abs(direction @ [1, 1, 0]) / np.linalg.norm(direction), math.sqrt(2), atol=1e-12)


def test_rotate_turns_the_held_frame_with_the_load_factor_through_several_turns():
    """A clamp rotated 720 degrees about its tangent: the held roll phi is lam * 4 pi when the
    state it is taken near has followed (the branch logic of held rolls)."""
    model = rk.Model([_rod()], [rk.Clamp("r", "start", rotate=rk.Rotate([1, 0, 0], 4 * math.pi))])
    phi_dof = model.mesh.node_dofs(0, 0)[6]
    q = np.zeros(model.mesh.dof_count)
    for lam in np.linspace(0.05, 1.0, 20):
        q = reduce(model, lam, near=q).particular
        assert q[phi_dof] == pytest.approx(lam * 4 * math.pi, abs=1e-9)
    # turned about an axis normal to the tangent, the held tangent follows: a . n = 0 rows
    model = rk.Model([_rod()], [rk.Clamp("r", "start", rotate=rk.Rotate([0, 0, 1], math.pi / 2))])
    red = reduce(model, 0.5)
    slope = model.mesh.node_dofs(0, 0)[3:6]
    tangent = red.particular[slope] + [1, 0, 0]
    free = red.basis[slope].toarray()
    tangents = tangent[:, None] + free  # every held tangent is along (cos 45, sin 45, 0)
    for t in np.column_stack([tangent, tangents]).T:
        if np.linalg.norm(t) > 1e-9:
            assert abs(np.cross(t, [math.cos(math.pi / 4), math.sin(math.pi / 4), 0])[2]) < 1e-9 * np.linalg.norm(t)


def test_bad_rotations_and_slides_are_model_errors():
    with pytest.raises(ModelError, match="rotate axis"):
        rk.Rotate([0, 0, 0], 1.0)
    with pytest.raises(ModelError, match="rotate angle"):
        rk.Rotate([1, 0, 0], float("nan"))
    with pytest.raises(ModelError, match="slide"):
        rk.Clamp("r", "end", slide=[0, 0, 0])
    with pytest.raises(ModelError, match="initial_step"):
        rk.ArcLengthSettings(initial_step=0.5, max_step=0.1)
    with pytest.raises(ModelError, match="chart"):
        rk.ArcLengthSettings(chart="quaternion")


def _scene(**analysis):
    return {
        "materials": {"m": {"youngs_modulus": 1e7, "poisson_ratio": 0.3, "density": 0}},
        "rods": {"r": {"material": "m", "elements": 4, "section": {"shape": "circle", "diameter": 0.01},
                       "centerline": {"kind": "line", "start": [0, 0, 0], "end": [1, 0, 0]}}},
        "constraints": [{"kind": "clamp", "rod": "r", "at": "start", "rotate": {"axis": [1, 0, 0], "angle": 90}},
                        {"kind": "clamp", "rod": "r", "at": "end", "slide": [1, 0, 0]}],
        "analysis": {"kind": "arclength", **analysis},
    }


def test_scene_keys_build_the_clamps_and_the_settings():
    scene = scene_from_dict(_scene(target=0.5, max_step=0.2, chart="euler321"))
    start, end = scene.model.constraints
    np.testing.assert_allclose(start.rotate.axis, [1, 0, 0])
    assert start.rotate.angle == pytest.approx(math.pi / 2)
    np.testing.assert_allclose(end.slide, [1, 0, 0])
    s = scene.analysis.settings
    assert scene.analysis.kind == "arclength" and isinstance(s, rk.ArcLengthSettings)
    assert (s.target, s.max_step, s.chart, s.initial_step) == (0.5, 0.2, "euler321", 0.05)


@pytest.mark.parametrize("change, key, reason", [
    ({"constraints": [{"kind": "clamp", "rod": "r", "at": "start", "slide": [0, 0, 0]}]},
     "constraints[0].slide", "non-zero"),
    ({"constraints": [{"kind": "clamp", "rod": "r", "at": "start", "rotate": {"axis": [1, 0, 0]}}]},
     "constraints[0].rotate", "missing required key 'angle'"),
    ({"analysis": {"kind": "arclength", "load_steps": 10}}, "analysis.load_steps", "chooses its own steps"),
    ({"analysis": {"kind": "arclength", "initial_step": 0.5}}, "analysis.initial_step", "must not exceed max_step"),
    ({"analysis": {"kind": "arclength", "duration": 1.0}}, "analysis.duration", "dynamic"),
])
def test_bad_scene_keys_name_the_key(change, key, reason):
    doc = {**_scene(), **change}
    with pytest.raises(SceneError) as info:
        scene_from_dict(doc, source="ring.toml")
    assert f"ring.toml: {key}" in str(info.value) and reason in str(info.value)


def test_inertia_and_nearest_eigenvalues_of_a_banded_tangent():
    """A rod's reduced tangent made indefinite by a compressive axial load beyond two Euler
    loads: the LDL^T pivots count the negative eigenvalues of the dense solver, and the
    eigenvalues nearest zero match."""
    model = rk.Model([_rod(12)], [rk.Pin("r", "start"), rk.Fix("r", "end", {"v": 0.0, "w": 0.0}),
                                  rk.Fix("r", "start", {"phi": 0.0})],
                     [rk.PointForce("r", "end", [-4.5 * math.pi**2 * 1e7 * rk.circle(0.01).i2, 0, 0])])
    red = reduce(model, 1.0)
    q = rk.solve_static(model, rk.StaticSettings(load_steps=1)).q[-1]  # straight, compressed
    from ropekit.solvers.static import StaticProblem

    _, k = StaticProblem(model).residual_and_tangent(q, 1.0)
    got = reduced_stability(k, red.basis, model.mesh.element_dofs, 4)
    kr = (red.basis.T @ k.tocsr() @ red.basis).toarray()
    values = np.linalg.eigvalsh(0.5 * (kr + kr.T))
    assert got.negative == int(np.sum(values < 0)) >= 2
    near = np.sort(values[np.argsort(np.abs(values))[:4]])
    np.testing.assert_allclose(got.nearest, near, rtol=1e-6, atol=1e-9 * np.abs(values).max())
    band = np.zeros((3, 6))
    band[0] = [1.0, -2.0, 3.0, -4.0, 5.0, 6.0]  # a diagonal matrix: the negative pivots are its negative entries
    assert _negative_pivots(band) == 2
    assert isinstance(k, BlockMatrix)

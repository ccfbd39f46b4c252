"""moved_rigidly (fem/rigid.py): the nodal unknowns of a shape turned and translated rigidly,
checked against the positions and section frames of the moved shape at the nodes."""

from __future__ import annotations

import numpy as np
import pytest
from element_models import CENTERLINES, model_on, random_state
from scipy.spatial.transform import Rotation

from ropekit.fem.assembly import Assembler
from ropekit.fem.element import section_frames
from ropekit.fem.fields import positions
from ropekit.fem.mesh import point_z
from ropekit.fem.rigid import moved_rigidly

TURN = Rotation.from_rotvec([0.4, -0.7, 1.1]).as_matrix()
FROM, TO = np.array([0.3, -0.2, 0.5]), np.array([-1.0, 0.4, 0.2])


def node_frames(model, q):
    """Global section frames (N, 3, 3), rows i1, i2, i3, at the nodes in the reference chart."""
    mesh = model.mesh
    z = point_z(mesh.nodes, q)
    return section_frames(z[:, 0:3], z[:, 6], mesh.reference_chart.node_poles) @ mesh.nodes.frames


@pytest.mark.parametrize("name", sorted(CENTERLINES))
def test_nodes_move_rigidly(name):
    model = model_on(name)
    mesh = model.mesh
    q = random_state(model, 3, amplitude=0.05)
    moved = moved_rigidly(mesh, mesh.reference_chart, q, TURN, FROM, TO)
    want = TO + (positions(mesh.nodes, q) - FROM) @ TURN.T
    np.testing.assert_allclose(positions(mesh.nodes, moved), want, atol=1e-12)
    np.testing.assert_allclose(node_frames(model, moved), node_frames(model, q) @ TURN.T, atol=1e-12)
    # phi stays on the branch nearest the old one
    assert np.all(np.abs(moved[6::7] - q[6::7]) <= np.pi)


def test_strain_energy_unchanged_about_the_pole():
    """Turned about the chart's pole, phi is unchanged and so is the interpolation inside the
    elements: the strain energy is the same to round-off."""
    model = model_on("line")
    mesh = model.mesh
    q = random_state(model, 5, amplitude=0.05)
    pole = mesh.nodes.frames[0, 2]  # the reference iz, global: a straight rod's pole everywhere
    about_pole = Rotation.from_rotvec(0.9 * pole).as_matrix()
    moved = moved_rigidly(mesh, mesh.reference_chart, q, about_pole, FROM, TO)
    energy = Assembler(mesh).energy
    assert energy(moved) == pytest.approx(energy(q), rel=1e-12)

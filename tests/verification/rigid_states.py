"""Nodal unknowns q of prescribed configurations (rigid motions, rotated deformed states).

A configuration is given at the nodes by global positions r, global tangents r' (not normalized)
and the global section axis i2. In the element's unknowns (DESIGN.md section 2) the displacement
components are d = T0 (r - R), the deformed tangent in reference components is a = T0 r', so
d' = a - e1 - k x d, and phi is the roll that turns the chart's î2 = normalize(p x a) onto T0 i2.
Between nodes the element interpolates; only the nodal values are prescribed here.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from ropekit.fem.element import point_strains, roll_angle, section_frames
from ropekit.fem.mesh import point_z


def rotation(angle_deg: float, axis) -> np.ndarray:
    """The rotation matrix of `angle_deg` degrees about `axis` (right-handed)."""
    axis = np.asarray(axis, dtype=float)
    return Rotation.from_rotvec(np.radians(angle_deg) * axis / np.linalg.norm(axis)).as_matrix()


def node_poles(model, rod_index: int = 0, chart=None) -> np.ndarray:
    """The pole (reference components) of each node of a rod in `chart` (default: the
    reference chart)."""
    chart = chart if chart is not None else model.mesh.reference_chart
    first = model.mesh.node_offset[rod_index]
    return chart.node_poles[first: first + model.rods[rod_index].node_count]


def point_poles(model, pts, chart=None):
    """Poles at mesh points in `chart` (default: the reference)."""
    chart = chart if chart is not None else model.mesh.reference_chart
    return chart.at(pts.element)


def state_from_configuration(model, r, rp, i2, rod_index: int = 0, q=None, chart=None) -> np.ndarray:
    """q (ndof,) whose nodes of rod `rod_index` have positions r, tangents rp and axes i2
    (all (n_nodes, 3), global components)."""
    mesh = model.mesh
    rod = model.rods[rod_index]
    ref = rod.centerline.evaluate(rod.node_s)
    t0, k = ref.frames, ref.curvatures
    q = np.zeros(mesh.dof_count) if q is None else q.copy()
    poles = node_poles(model, rod_index, chart)
    for j in range(rod.node_count):
        d = t0[j] @ (r[j] - ref.positions[j])
        a = t0[j] @ rp[j]
        dp = a - np.array([1.0, 0.0, 0.0]) - np.cross(k[j], d)
        axis = t0[j] @ i2[j]
        axis = axis - np.dot(axis, a) / np.dot(a, a) * a
        phi = roll_angle(a[None], (axis / np.linalg.norm(axis))[None], poles[j][None])[0]
        q[mesh.node_dofs(rod_index, j)] = np.concatenate([d, dp, [phi]])
    return q


def rigid_state(model, Q, t, center=None, rod_index: int = 0) -> np.ndarray:
    """q of the rigid motion r = c + Q (R - c) + t of a rod's reference configuration."""
    rod = model.rods[rod_index]
    ref = rod.centerline.evaluate(rod.node_s)
    c = ref.positions[0] if center is None else np.asarray(center, dtype=float)
    r = c + (ref.positions - c) @ Q.T + t
    rp = ref.frames[:, 0] @ Q.T
    i2 = ref.frames[:, 1] @ Q.T
    return state_from_configuration(model, r, rp, i2, rod_index)


def nodal_configuration(model, q, rod_index: int = 0, chart=None):
    """Global positions, tangents r' and section axes i2 at the nodes of a rod, from q."""
    mesh = model.mesh
    rod = model.rods[rod_index]
    pts = mesh.rod_points(rod_index, rod.node_s)
    z = point_z(pts, q)
    d = np.einsum("nij,nj->ni", pts.H, q[pts.dofs])
    r = pts.positions + np.einsum("nji,nj->ni", pts.frames, d)
    rp = np.einsum("nji,nj->ni", pts.frames, z[:, 0:3])
    local = section_frames(z[:, 0:3], z[:, 6], point_poles(model, pts, chart))
    i2 = np.einsum("nji,nj->ni", pts.frames, local[:, 1])
    return r, rp, i2


def rotated_state(model, q, Q, center, rod_index: int = 0) -> np.ndarray:
    """q of the configuration of q rotated rigidly by Q about `center` (node by node)."""
    r, rp, i2 = nodal_configuration(model, q, rod_index)
    c = np.asarray(center, dtype=float)
    return state_from_configuration(model, c + (r - c) @ Q.T, rp @ Q.T, i2 @ Q.T, rod_index, q)


def sample_points(model, s, rod_index: int = 0):
    """The mesh's operators at arc lengths s of a rod."""
    return model.mesh.rod_points(rod_index, np.atleast_1d(np.asarray(s, dtype=float)))


def sample_strains(model, q, s, rod_index: int = 0, chart=None) -> np.ndarray:
    """Strains minus their reference values (n, 4): e, rho1 - k1, rho2 - k2, rho3 - k3."""
    pts = sample_points(model, s, rod_index)
    z = point_z(pts, q)
    eps, _ = point_strains(z, pts.curvatures, point_poles(model, pts, chart))
    return eps - np.concatenate([np.zeros((len(z), 1)), pts.curvatures], axis=1)


def sample_positions(model, q, s, rod_index: int = 0) -> np.ndarray:
    """Deformed centerline positions (n, 3), global: r = R + T0^T d."""
    pts = sample_points(model, s, rod_index)
    d = np.einsum("nij,nj->ni", pts.H, q[pts.dofs])
    return pts.positions + np.einsum("nji,nj->ni", pts.frames, d)


def sample_frames(model, q, s, rod_index: int = 0, chart=None) -> np.ndarray:
    """Deformed section frames (n, 3, 3), rows i1, i2, i3 in global components."""
    pts = sample_points(model, s, rod_index)
    z = point_z(pts, q)
    return section_frames(z[:, 0:3], z[:, 6], point_poles(model, pts, chart)) @ pts.frames

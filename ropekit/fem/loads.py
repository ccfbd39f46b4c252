"""External loads: dead forces (constant vector) and point moments (configuration-dependent).

Gravity is the dead load rho A g per unit length, in reference components T0(s) g at each
quadrature point (DESIGN.md); a point force P at s adds H(s)^T T0(s) P. Point moments are
conjugate to the virtual rotations of Eq. 9 and depend on the deformed frame, so they bring a
load stiffness (not symmetric in general).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..model.model import DistributedForce, PointForce, PointMoment
from ._kernels import moment_dead_jet, moment_follower_jet
from .mesh import point_z

_ROTATION_ROWS = [0, 1, 2, 6]  # (a1, a2, a3, phi) inside z


def distributed_per_length(model) -> np.ndarray:
    """Dead force per unit reference length of each element (E, 3) [N/m], global: rho A g plus
    the distributed forces of its rod (both constant along a rod)."""
    mesh = model.mesh
    per_length = np.outer(mesh.mass_per_length, model.gravity)
    for load in model.loads:
        if isinstance(load, DistributedForce):
            per_length[mesh.element_rod == model.rod_index(load.rod)] += load.force
    return per_length


def point_forces(model) -> list[tuple[int, float, np.ndarray]]:
    """(element, arc length [m], force [N] global) of every point force."""
    out = []
    for load in model.loads:
        if isinstance(load, PointForce):
            i = model.rod_index(load.rod)
            s = model.rods[i].arc_length(load.at)
            out.append((int(model.mesh.element_at(i, s)[0][0]), s, load.force))
    return out


def element_dead_loads(model, gravity_only: bool = False) -> np.ndarray:
    """Consistent element vectors (E, 14) [N, N m] of gravity, distributed and point forces (of
    gravity alone with `gravity_only`)."""
    mesh = model.mesh
    qp = mesh.quadrature
    nq = mesh.quadrature_weights.shape[1]
    per_length = np.outer(mesh.mass_per_length, model.gravity) if gravity_only else distributed_per_length(model)
    local = np.einsum("nij,nj->ni", qp.frames, np.repeat(per_length, nq, axis=0))  # reference components
    contrib = np.einsum("nci,nc->ni", qp.H, local) * mesh.quadrature_weights.reshape(-1, 1)
    fe = contrib.reshape(mesh.element_count, nq, 14).sum(axis=1)
    for element, s, force in () if gravity_only else point_forces(model):
        i = int(mesh.element_rod[element])
        pts = mesh.points([element], mesh.element_at(i, s)[1])
        fe[element] += pts.H[0].T @ (pts.frames[0] @ force)
    return fe


def dead_load_vector(model) -> np.ndarray:
    """Gravity, distributed and point forces at full load (ndof,) [N]."""
    return model.mesh.scatter(element_dead_loads(model))


class MomentLoads:
    """The point moments of a model at full load: generalized forces and their Jacobian."""

    def __init__(self, model) -> None:
        mesh = model.mesh
        self.mesh = mesh
        self.items = []
        for load in model.loads:
            if isinstance(load, PointMoment):
                i = model.rod_index(load.rod)
                pts = mesh.rod_points(i, model.rods[i].arc_length(load.at))
                # global components -> reference components at s (= section components at rest)
                m = pts.frames[0] @ load.moment
                self.items.append((pts, m, load.follower))

    def __bool__(self) -> bool:
        return bool(self.items)

    def element_forces(self, q: np.ndarray, chart=None) -> np.ndarray:
        """Generalized moment forces per element (E, 14) at full load."""
        fe = np.zeros((self.mesh.element_count, 14))
        gen, dgen = np.empty(4), np.empty((4, 4))
        for pts, m, follower in self.items:
            self._jet(pts, q, m, follower, gen, dgen, chart)
            fe[pts.element[0]] += pts.G[0, _ROTATION_ROWS].T @ gen
        return fe

    def _jet(self, pts, q, m, follower, gen, dgen, chart) -> None:
        y = point_z(pts, q)[0, _ROTATION_ROWS]
        chart = chart if chart is not None else self.mesh.reference_chart
        pole = chart.at(pts.element)[0]
        (moment_follower_jet if follower else moment_dead_jet)(y, pole, m, gen, dgen)

    def evaluate(self, q: np.ndarray, with_jacobian: bool = True, chart=None):
        """Generalized moment forces (ndof,) and d/dq (CSR or None) at full load in `chart`
        (default: the reference chart)."""
        n = self.mesh.dof_count
        f = np.zeros(n)
        rows, cols, vals = [], [], []
        gen, dgen = np.empty(4), np.empty((4, 4))
        for pts, m, follower in self.items:
            self._jet(pts, q, m, follower, gen, dgen, chart)
            g = pts.G[0, _ROTATION_ROWS]  # (4, 14)
            dofs = pts.dofs[0]
            np.add.at(f, dofs, g.T @ gen)
            if with_jacobian:
                block = g.T @ dgen @ g
                rows.append(np.repeat(dofs, 14))
                cols.append(np.tile(dofs, 14))
                vals.append(block.ravel())
        if not with_jacobian:
            return f, None
        if not rows:
            return f, sp.csr_matrix((n, n))
        jac = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
        return f, jac


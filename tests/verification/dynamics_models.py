"""Models and state construction shared by the dynamics verification tests.

The linear tests use a steel cantilever of rectangular section vibrating in its weak plane
(x, z); the large-motion tests a soft rope pinned at one end and swinging under gravity in the
(x, z) plane, with the reference `up` along y, normal to the plane of motion, so that the frame
chart stays regular (its pole is the reference iz = y and the tangent stays in the x-z plane).

A State built here is consistent: its acceleration solves the balance M a = -(F_int(q) - R)
- C v on the free unknowns (constraints eliminated by their null-space basis Z) and its
`reaction` is the balance residual at that acceleration, as DynamicSolver.initial_state makes
them.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

import ropekit as rk
from ropekit.constraints import reduce
from ropekit.fem.assembly import Assembler
from ropekit.solvers.dynamic import DynamicSettings, DynamicSolver, State

# ----------------------------------------------------------------------------- cantilever
LENGTH = 1.0  # m
SECTION = rk.rectangle(0.02, 0.01)  # width 20 mm along iy, height 10 mm along iz (weak axis)
STEEL = rk.Material.from_moduli(2.1e11, poisson_ratio=0.3, density=7850.0)
EI = STEEL.youngs_modulus * SECTION.i2  # bending in the x-z plane [N m^2]
MASS_PER_LENGTH = STEEL.density * SECTION.area  # [kg/m]

# ----------------------------------------------------------------------------- rope
ROPE_LENGTH = 1.0  # m
ROPE_SECTION = rk.circle(0.01)
ROPE_MATERIAL = rk.Material.from_moduli(1e8, poisson_ratio=0.4, density=1000.0)
G = 9.81


def dense(matrix) -> np.ndarray:
    """A dense copy of a sparse or element-block matrix."""
    if hasattr(matrix, "toarray"):
        return matrix.toarray()
    return matrix.tocsr().toarray()


def cantilever(elements: int, gravity=(0.0, 0.0, 0.0), damping=None) -> rk.Model:
    """The steel cantilever along x, clamped at x = 0."""
    rod = rk.Rod("beam", rk.Line([0, 0, 0], [LENGTH, 0, 0], up=[0, 0, 1]), SECTION, STEEL, elements)
    return rk.Model([rod], [rk.Clamp("beam", "start")], gravity=gravity, damping=damping or rk.Damping())


def pendulum_rope(elements: int = 10) -> rk.Model:
    """The rope along +x from the origin, pinned there, released horizontally under gravity -z."""
    rod = rk.Rod("rope", rk.Line([0, 0, 0], [ROPE_LENGTH, 0, 0], up=[0, 1, 0]), ROPE_SECTION,
                 ROPE_MATERIAL, elements)
    return rk.Model([rod], [rk.Pin("rope", "start")], gravity=[0.0, 0.0, -G])


def tip_dof(model, component: int = 2) -> int:
    """The DOF of the last node's displacement component (0: u, 1: v, 2: w)."""
    rod = model.rods[0]
    return int(model.mesh.node_dofs(0, rod.node_count - 1)[component])


class LinearModes:
    """Natural modes of the linearization at q = 0 on the constraint null space: Z^T K Z phi =
    w^2 Z^T M Z phi (scipy eigh, M-orthonormal phi); `shapes` are the modes in the full unknowns."""

    def __init__(self, model, solver: DynamicSolver) -> None:
        n = model.mesh.dof_count
        self.basis = dense(reduce(model, 1.0, 0.0).basis)
        k = dense(Assembler(model.mesh).force_and_tangent(np.zeros(n))[1])
        self.mass = self.basis.T @ dense(solver.mass) @ self.basis
        stiffness = self.basis.T @ k @ self.basis
        w2, self.vectors = sla.eigh(0.5 * (stiffness + stiffness.T), self.mass)
        self.omega = np.sqrt(np.maximum(w2, 0.0))
        self.shapes = self.basis @ self.vectors

    def in_plane(self, model, component: int = 2) -> np.ndarray:
        """Indices of the modes that move the nodes along `component` (bending in that plane)."""
        rod = model.rods[0]
        dofs = [model.mesh.node_dofs(0, j)[component] for j in range(rod.node_count)]
        size = np.abs(self.shapes).max(axis=0)
        return np.flatnonzero(np.linalg.norm(self.shapes[dofs], axis=0) > 1e-3 * size)

    def coordinates(self, q: np.ndarray, which) -> np.ndarray:
        """Modal coordinates eta = phi^T (Z^T M Z) Z^T q of the modes `which`."""
        return self.vectors[:, which].T @ (self.mass @ (self.basis.T @ q))


def consistent_state(solver: DynamicSolver, q: np.ndarray, v: np.ndarray | None = None, t: float = 0.0) -> State:
    """A State at (q, v) whose acceleration satisfies the balance on the free unknowns."""
    model = solver.model
    z = dense(reduce(model, 1.0, t, near=q).basis)
    v = np.zeros_like(q) if v is None else v
    m = dense(solver.mass)
    force = solver.problem.residual(q, 1.0)
    chart = model.mesh.reference_chart
    damping = solver.damping_matrix(q, chart)
    if damping is not None:
        force = force + damping @ v
    a = -z @ np.linalg.solve(z.T @ m @ z, z.T @ force)
    return State(q.copy(), v.copy(), a, t, chart, force + m @ a)


def fixed_step_solver(model, dt: float, **settings) -> DynamicSolver:
    """A DynamicSolver for stepping by hand with a constant dt."""
    return DynamicSolver(model, DynamicSettings(duration=1.0, dt=dt, adaptive=False, **settings))

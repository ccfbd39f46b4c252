"""The discretization of a Model: DOF layout, element connectivity and quadrature-point data.

Nodes of all rods are numbered rod after rod; node n owns DOFs 7 n .. 7 n + 6 (DOF_NAMES).
Everything here is computed once per model and then only read.
"""

from __future__ import annotations

from functools import cached_property
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..model.curves import evaluate_centerlines
from .blocks import PARALLEL_BLOCKS
from .shape import G0, gauss, point_operator

QUADRATURE_ORDER = 5
"""Gauss points per element: exact for the mass matrix, and what the prototype measured h^4 with."""


class Points(NamedTuple):
    """Operators at points along the rods (quadrature points, sample points, load points)."""

    element: np.ndarray  # (n,) global element index
    xi: np.ndarray  # (n,) local coordinate in [0, 1]
    s: np.ndarray  # (n,) arc length [m]
    G: np.ndarray  # (n, 8, 14) z = G q_e + g0
    H: np.ndarray  # (n, 3, 14) displacement components d = H q_e
    positions: np.ndarray  # (n, 3) reference positions R [m]
    frames: np.ndarray  # (n, 3, 3) reference frames T0 (rows ix, iy, iz)
    curvatures: np.ndarray  # (n, 3) k [1/m]
    dofs: np.ndarray  # (n, 14) global DOF indices of the element


class Mesh:
    """DOF layout and quadrature data of a Model."""

    def __init__(self, model) -> None:
        self.model = model
        node_offset, elem_offset = [], []
        n_nodes = n_elems = 0
        conn, lengths, s0, rod_of = [], [], [], []
        for i, rod in enumerate(model.rods):
            node_offset.append(n_nodes)
            elem_offset.append(n_elems)
            e = np.arange(rod.elements)
            conn.append(np.stack([n_nodes + e, n_nodes + (e + 1) % rod.node_count], 1))
            lengths.append(np.full(rod.elements, rod.length / rod.elements))
            s0.append(rod.node_s[0] + e * rod.length / rod.elements)
            rod_of.append(np.full(rod.elements, i))
            n_nodes += rod.node_count
            n_elems += rod.elements
        self.node_offset = np.array(node_offset)
        self.element_offset = np.array(elem_offset + [n_elems])
        self.node_count = n_nodes
        self.element_count = n_elems
        self.dof_count = 7 * n_nodes
        self.connectivity = np.concatenate(conn)  # (E, 2)
        self.element_length = np.concatenate(lengths)  # (E,)
        self.element_s0 = np.concatenate(s0)
        self.element_rod = np.concatenate(rod_of)
        # elements whose rod rests straight (Rod.rest_shape): no natural bending curvature
        straight = np.array([rod.rest_shape == "straight" for rod in model.rods], dtype=bool)
        self.element_straight = straight[self.element_rod]
        self.element_dofs = (7 * self.connectivity[:, :, None] + np.arange(7)).reshape(-1, 14)

        # material and section stiffness per element: (EA, GJ, EI2, EI3) of Eq. 13b, EA times the
        # rod's stretch_scale
        stiff, mass, spin = [], [], []
        for rod in model.rods:
            m, sec = rod.material, rod.section
            row = [m.youngs_modulus * sec.area * rod.stretch_scale, m.shear_modulus * sec.torsion_constant,
                   m.youngs_modulus * sec.i2, m.youngs_modulus * sec.i3]
            stiff.append(np.tile(row, (rod.elements, 1)))
            mass.append(np.full(rod.elements, m.density * sec.area))
            spin.append(np.full(rod.elements, m.density * (sec.i2 + sec.i3)))
        self.stiffness = np.concatenate(stiff)  # (E, 4)
        self.mass_per_length = np.concatenate(mass)  # (E,) [kg/m]
        self.torsional_inertia = np.concatenate(spin)  # (E,) [kg m]

        xg, wg = gauss(QUADRATURE_ORDER)
        nq = len(xg)
        # every node's operators, taken in the element that starts there (an open rod's last
        # node in its last element)
        node_element, node_xi = [], []
        for i, rod in enumerate(model.rods):
            first = self.element_offset[i]
            local = np.minimum(np.arange(rod.node_count), rod.elements - 1)
            node_element.append(first + local)
            node_xi.append((np.arange(rod.node_count) > local).astype(float))
        # quadrature points, nodes and element ends in one evaluation of the centerlines
        self.quadrature, self.nodes, ends = self.points_in_parts(
            (np.repeat(np.arange(n_elems), nq), np.tile(xg, n_elems)),
            (np.concatenate(node_element), np.concatenate(node_xi)),
            (np.arange(n_elems), np.ones(n_elems)))
        self.quadrature_weights = (wg[None, :] * self.element_length[:, None])  # (E, Q) [m]
        self.G = self.quadrature.G.reshape(n_elems, nq, 8, 14)
        self.kq = self.quadrature.curvatures.reshape(n_elems, nq, 3)
        self.kn = self.natural_curvatures(self.quadrature).reshape(n_elems, nq, 3)
        # frame charts (chart.py): a node's phi lives in its home element's chart
        self.node_home = self.nodes.element  # (N,)
        self.end_home = self.node_home[self.connectivity[:, 1]]  # (E,) home of each element's end node
        self.end_tangent = np.ascontiguousarray(ends.G[:, 0:3])  # (E, 3, 14): a = end_tangent q_e + e1
        # twist closed into rings: the closing element reads its end phi 2 pi turns higher
        self.end_offset = np.zeros(n_elems)
        for i, rod in enumerate(model.rods):
            if rod.closed:
                self.end_offset[self.element_offset[i + 1] - 1] = 2.0 * np.pi * rod.twist_turns

    @cached_property
    def rest_state(self) -> np.ndarray:
        """q (ndof,) of the reference shape at rest: zero, except that a ring with twist_turns
        carries its turns spread evenly, phi = 2 pi turns s / L (a planar ring twisted
        uniformly is in equilibrium, so statics and dynamics start there)."""
        q = np.zeros(self.dof_count)
        for i, rod in enumerate(self.model.rods):
            if rod.twist_turns:
                nodes = self.node_offset[i] + np.arange(rod.node_count)
                q[7 * nodes + 6] = 2.0 * np.pi * rod.twist_turns * rod.node_s / rod.length
        q.setflags(write=False)
        return q

    @cached_property
    def reference_chart(self):
        """The paper's frame chart (pole = reference iz in every element): the chart of q = 0."""
        from .chart import reference_chart

        return reference_chart(self)

    def natural_curvatures(self, points: Points) -> np.ndarray:
        """The curvatures (n, 3) [1/m] at which the points' sections are free of moment (the
        k_i of Eq. 13): the reference's own, or for rods with a straight rest shape its twist
        k1 alone (Rod.rest_shape)."""
        natural = points.curvatures.copy()
        natural[self.element_straight[points.element], 1:3] = 0.0
        return natural

    def scatter(self, element_vectors: np.ndarray) -> np.ndarray:
        """Sum element vectors (E, 14) into a global vector (ndof,)."""
        out = np.zeros(self.dof_count)
        values = np.ascontiguousarray(element_vectors, dtype=float)
        if self.parts is None:
            _scatter_add(self.element_dofs, values, out)
        else:
            _scatter_add_parts(self.element_dofs, values, out, self.parts)
        return out

    @cached_property
    def parts(self) -> np.ndarray | None:
        """disjoint_parts of the elements: where sums over them run on every core."""
        return disjoint_parts(self.element_dofs)

    def element_at(self, rod_index: int, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Global element index and xi in [0, 1] of arc lengths s on a rod."""
        rod = self.model.rods[rod_index]
        s = np.atleast_1d(np.asarray(s, dtype=float))
        h = rod.length / rod.elements
        local = np.clip(np.floor(s / h).astype(int), 0, rod.elements - 1)
        xi = np.clip(s / h - local, 0.0, 1.0)
        return self.element_offset[rod_index] + local, xi

    def points(self, element: np.ndarray, xi: np.ndarray) -> Points:
        """Operators and reference geometry at (element, xi) pairs."""
        element = np.asarray(element, dtype=int)
        xi = np.asarray(xi, dtype=float)
        s = self.element_s0[element] + xi * self.element_length[element]
        n = len(element)
        positions, frames = np.empty((n, 3)), np.empty((n, 3, 3))
        k, dk = np.empty((n, 3)), np.empty((n, 3))
        rod_of = self.element_rod[element]
        order = np.argsort(rod_of, kind="stable")
        selections = np.split(order, np.flatnonzero(np.diff(rod_of[order])) + 1) if n else []
        centerlines = [self.model.rods[rod_of[sel[0]]].centerline for sel in selections]
        for sel, c in zip(selections, evaluate_centerlines(centerlines, [s[sel] for sel in selections])):
            positions[sel], frames[sel], k[sel], dk[sel] = c
        g, h = point_operator(xi, self.element_length[element], k, dk)
        return Points(element, xi, s, g, h, positions, frames, k, self.element_dofs[element])

    def points_in_parts(self, *parts: tuple[np.ndarray, np.ndarray]) -> list[Points]:
        """points() of several (element, xi) lists from one evaluation, split back."""
        if not parts:
            return []
        whole = self.points(np.concatenate([e for e, _ in parts]), np.concatenate([xi for _, xi in parts]))
        bounds = np.cumsum([0] + [len(e) for e, _ in parts])
        return [Points(*(field[a:b] for field in whole)) for a, b in zip(bounds[:-1], bounds[1:])]

    def rod_points(self, rod_index: int, s) -> Points:
        """Operators at arc lengths s [m] of one rod."""
        return self.points(*self.element_at(rod_index, s))

    def node_dofs(self, rod_index: int, node: int) -> np.ndarray:
        """The 7 global DOFs of a rod's local node."""
        return 7 * (self.node_offset[rod_index] + node) + np.arange(7)

    def rod_dofs(self, rod_index: int) -> slice:
        rod = self.model.rods[rod_index]
        start = 7 * self.node_offset[rod_index]
        return slice(start, start + 7 * rod.node_count)


def point_z(points: Points, q: np.ndarray) -> np.ndarray:
    """z = G q_e + g0 at points, (n, 8)."""
    return np.einsum("nij,nj->ni", points.G, q[points.dofs]) + G0


PARTS = 64
"""Runs of elements that sums over the elements share out among the cores (disjoint_parts)."""


def disjoint_parts(element_dofs: np.ndarray, parts: int = PARTS) -> np.ndarray | None:
    """Boundaries (k + 1,) of up to `parts` runs of about equally many elements, cut only where
    no unknown belongs to elements on both sides (between rods), so that a sum over the elements
    into the unknowns runs on every core without two cores adding to one unknown, and each
    unknown's sum keeps the serial order (the same sums to the bit). None below PARALLEL_BLOCKS
    elements, where starting the threads costs more than they save, or where no cut exists."""
    count = element_dofs.shape[0]
    if count < PARALLEL_BLOCKS:
        return None
    below = np.maximum.accumulate(element_dofs.max(axis=1))
    above = np.minimum.accumulate(element_dofs.min(axis=1)[::-1])[::-1]
    safe = np.flatnonzero(below[:-1] < above[1:]) + 1  # a cut before these elements
    if safe.size == 0:
        return None
    wanted = np.linspace(0, count, parts + 1)[1:-1]
    cuts = np.unique(safe[np.minimum(np.searchsorted(safe, wanted), safe.size - 1)])
    return np.concatenate([[0], cuts, [count]]).astype(np.int64)


@njit(cache=True, nogil=True, inline="always")
def _scatter_element(dofs, values, out, e):
    for a in range(dofs.shape[1]):
        out[dofs[e, a]] += values[e, a]


@njit(cache=True, nogil=True)
def _scatter_add(dofs, values, out):
    """out[dofs[e, a]] += values[e, a], element by element (np.bincount's order: the same sums;
    a quarter of its time, which a Newton iteration pays for every force)."""
    for e in range(dofs.shape[0]):
        _scatter_element(dofs, values, out, e)


@njit(cache=True, parallel=True)
def _scatter_add_parts(dofs, values, out, parts):
    """_scatter_add with the runs of elements between `parts` (disjoint_parts) on every core."""
    for p in prange(parts.size - 1):
        for e in range(parts[p], parts[p + 1]):
            _scatter_element(dofs, values, out, e)

"""Global assembly: internal force vector and sparse tangent stiffness over all elements.

The sparsity pattern is fixed by the mesh, so the scatter of element blocks into CSR storage is
computed once (blocks.csr_pattern) and each assembly is a single pass over the (E, 14, 14) block
array.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp

from .blocks import BlockMatrix, blocks_to_csr
from .element import element_forces, lane_operators


_NO_TANGENT = np.zeros((1, 14, 14))
"""Placeholder tangent array for force-only evaluations (the kernel does not touch it)."""

MIXED_NEWTON = True
"""Whether Newton's iterates weight the Hessian of the axial strain by the axial force of the
strain linearized at the previous iterate (the mixed integration-point Newton of Magisano,
Leonetti & Garcea, CMAME 2017, for the axial stress alone). Residuals, solutions and the
asymptotic rate are those of plain Newton; only the tangents of the second and later iterates
change, where a slender rod's linearized step has stretched it and EA (|a| - 1) holds a spurious
axial force, stiffening or softening the tangent against bending."""


class Assembler:
    """Internal energy, force (ndof,) and tangent (CSR, ndof x ndof) of a mesh at q.

    `natural` (E, Q, 3) [1/m] overrides the mesh's natural curvatures (the static solver's
    laying of straight-resting rods, static.py)."""

    def __init__(self, mesh, natural: np.ndarray | None = None) -> None:
        self.mesh = mesh
        self.natural = mesh.kn if natural is None else np.ascontiguousarray(natural)
        self._fe = np.zeros((mesh.element_count, 14))
        self._ke = None  # (E, 14, 14), allocated on the first tangent
        # the energy of the last evaluation: a solver asks for the energy of the state its
        # Newton iteration has just evaluated (the dynamic energy check), which then costs nothing
        self._last = (None, None, 0.0)
        self._tangents = None  # (E, Q, 3): unit tangents at the last mixed iterate
        self._iterating = False  # whether they belong to the current Newton solve
        self._mixed = False  # whether the last tangent was a mixed iterate's, not the exact one

    @cached_property
    def _lanes(self) -> tuple[np.ndarray, np.ndarray]:
        """The mesh's operators G as the element kernel reads them (element.lane_operators)."""
        return lane_operators(self.mesh.G)

    def begin_newton(self) -> bool:
        """Start a Newton solve (or start it over): its next mixed tangent is the exact one.
        Whether the last tangent was not exact, so that an iterate's tangent evaluated again
        would differ."""
        self._iterating = False
        return self._mixed

    def _evaluate(self, q, chart, fe, ke, tangent, mixed=False):
        m = self.mesh
        chart = chart if chart is not None else m.reference_chart
        mode = 0
        if tangent and mixed and MIXED_NEWTON:
            if self._tangents is None:
                self._tangents = np.zeros(m.quadrature_weights.shape + (3,))
            mode = 2 if self._iterating else 1
            self._iterating = True
        if tangent:
            self._mixed = mode == 2
        energy = element_forces(m.G, m.quadrature_weights, m.kq, self.natural, chart.arrays, m.stiffness,
                                m.element_dofs, q, fe, ke, tangent, mode, self._tangents, self._lanes)
        self._last = (np.array(q, dtype=float), chart, energy)
        return energy

    def element_blocks(self, q: np.ndarray, tangent: bool = True, chart=None):
        """Element energies (E,), forces (E, 14) and tangents (E, 14, 14, None without
        `tangent`) at q in the frame chart `chart` (default: the mesh's reference chart)."""
        m = self.mesh
        if tangent and self._ke is None:
            self._ke = np.zeros((m.element_count, 14, 14))
        ke = self._ke if tangent else _NO_TANGENT
        energy = self._evaluate(q, chart, self._fe, ke, tangent)
        return energy, self._fe, ke if tangent else None

    def energy(self, q: np.ndarray, chart=None) -> float:
        """Strain energy [J] (Eq. 13a)."""
        last_q, last_chart, energy = self._last
        chart = chart if chart is not None else self.mesh.reference_chart
        if last_chart is not chart or not np.array_equal(last_q, q):
            energy = self.element_blocks(q, tangent=False, chart=chart)[0]
        return float(energy.sum())

    def force(self, q: np.ndarray, chart=None) -> np.ndarray:
        """Internal force vector dPi/dq (ndof,)."""
        _, fe, _ = self.element_blocks(q, tangent=False, chart=chart)
        return self.mesh.scatter(fe)

    def force_change(self, q_old: np.ndarray, chart_old, q_new: np.ndarray, chart_new) -> np.ndarray:
        """Internal force at q_new in chart_new minus that at q_old in chart_old (ndof,),
        evaluated on the elements whose unknowns or chart differ and no others: re-anchoring
        a groom's chart changes a few dozen of its 12,000 elements (DynamicSolver.reanchor)."""
        m = self.mesh
        dofs = m.element_dofs
        changed = (q_old[dofs] != q_new[dofs]).any(axis=1)
        for a, b in zip(chart_old.arrays, chart_new.arrays):
            if a is not b:
                changed |= (a != b).reshape(len(changed), -1).any(axis=1)
        sub = np.flatnonzero(changed)
        delta = np.zeros(m.dof_count)
        for sign, q, chart in ((-1.0, q_old, chart_old), (1.0, q_new, chart_new)):
            fe = np.zeros((sub.size, 14))
            element_forces(m.G[sub], m.quadrature_weights[sub], m.kq[sub], self.natural[sub],
                           tuple(a[sub] for a in chart.arrays), m.stiffness[sub], dofs[sub], q, fe, _NO_TANGENT,
                           False)
            np.add.at(delta, dofs[sub], sign * fe)
        return delta

    def matrix(self, blocks: np.ndarray) -> sp.csr_matrix:
        """Sum element blocks (E, 14, 14) into a global CSR matrix of the mesh's pattern."""
        return blocks_to_csr(blocks, self.mesh.element_dofs, self.mesh.dof_count)

    def force_and_blocks(self, q: np.ndarray, chart=None, mixed: bool = False) -> tuple[np.ndarray, BlockMatrix]:
        """Internal force (ndof,) and the exact tangent kept as element blocks (fresh arrays);
        with `mixed`, the tangent of a Newton iterate (MIXED_NEWTON; begin_newton first)."""
        fe = np.empty((self.mesh.element_count, 14))
        ke = np.empty((self.mesh.element_count, 14, 14))
        self._evaluate(q, chart, fe, ke, True, mixed)
        return self.mesh.scatter(fe), BlockMatrix(ke, self.mesh.element_dofs, self.mesh.dof_count)

    def force_and_tangent(self, q: np.ndarray, chart=None) -> tuple[np.ndarray, sp.csr_matrix]:
        """Internal force (ndof,) and exact tangent stiffness (CSR)."""
        _, fe, ke = self.element_blocks(q, tangent=True, chart=chart)
        return self.mesh.scatter(fe), self.matrix(ke)

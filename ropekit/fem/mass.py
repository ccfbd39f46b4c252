"""The consistent mass matrix (Eq. 18b) and the kinetic energy.

Translational inertia m = rho A [kg/m] with the Hermite interpolation of the displacement
components: since T0 is orthonormal and fixed in time, |dr/dt|^2 = |H dq/dt|^2 and
M_e = int m H^T H ds, constant. The paper neglects rotary inertia; ropekit keeps the torsional
part, rho (I2 + I3) for phi (linear shape functions), so that M is positive definite and the
roll has a time scale of its own. Bending rotary inertia stays neglected, as in the paper.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .blocks import blocks_to_csr
from .mesh import disjoint_parts
from .shape import gauss


def element_mass(mesh) -> np.ndarray:
    """Element mass matrices (E, 14, 14) [kg, kg m, kg m^2] by 5-point Gauss (exact here)."""
    qp = mesh.quadrature
    nq = mesh.quadrature_weights.shape[1]
    e = mesh.element_count
    h = qp.H.reshape(e, nq, 3, 14)
    w = mesh.quadrature_weights  # (E, Q) [m]
    m = np.einsum("eq,eqci,eqcj->eij", w * mesh.mass_per_length[:, None], h, h)
    xi, _ = gauss(nq)
    lphi = np.zeros((nq, 14))
    lphi[:, 6], lphi[:, 13] = 1.0 - xi, xi
    m += np.einsum("eq,qi,qj->eij", w * mesh.torsional_inertia[:, None], lphi, lphi)
    return m


_POSITIONS = np.array([0, 3, 7, 10])
"""The element unknowns of one displacement component's Hermite values (add the component:
u, v, w at node 0, their slopes, then node 1's), as in shape.displacement_operators."""
_ROLLS = np.array([6, 13])


class MassProducts:
    """Products M x with the consistent mass (ndof,) -> (ndof,), through its structure: on an
    element's positions and slopes M_e is S_e (x) I3, with S_e = int m N^T N (4 x 4) the same
    for the three components, and on its rolls a 2 x 2 block. The products read a tenth of what
    those of the assembled matrix read, which bound their speed (a groom of 12,000 elements:
    2.3 ms a product). Blocks of any other form (none that element_mass makes) are multiplied
    as they are assembled."""

    def __init__(self, blocks: np.ndarray, element_dofs: np.ndarray, dof_count: int) -> None:
        self.dofs = element_dofs
        self.dof_count = dof_count
        self.scalar = np.ascontiguousarray(blocks[:, _POSITIONS][:, :, _POSITIONS])
        self.rolls = np.ascontiguousarray(blocks[:, _ROLLS][:, :, _ROLLS])
        rebuilt = np.zeros_like(blocks)
        for c in range(3):
            rebuilt[:, (_POSITIONS + c)[:, None], _POSITIONS + c] = self.scalar
        rebuilt[:, _ROLLS[:, None], _ROLLS] = self.rolls
        self._assembled = None
        if not np.array_equal(rebuilt, blocks):
            self._assembled = blocks_to_csr(blocks, element_dofs, dof_count)
        self._parts = disjoint_parts(element_dofs)

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        if self._assembled is not None:
            return self._assembled @ x
        out = np.zeros(self.dof_count)
        x = np.ascontiguousarray(x, dtype=float)
        if self._parts is None:
            _apply(self.scalar, self.rolls, self.dofs, x, out)
        else:
            _apply_parts(self.scalar, self.rolls, self.dofs, x, out, self._parts)
        return out


@njit(cache=True, nogil=True, inline="always")
def _apply_element(scalar, rolls, dofs, x, out, e):
    """out += P_e^T M_e P_e x with M_e = scalar[e] (x) I3 + rolls[e] (MassProducts)."""
    d = dofs[e]
    for c in range(3):
        for i in range(4):
            acc = 0.0
            for j in range(4):
                acc += scalar[e, i, j] * x[d[_POSITIONS[j] + c]]
            out[d[_POSITIONS[i] + c]] += acc
    for i in range(2):
        out[d[_ROLLS[i]]] += rolls[e, i, 0] * x[d[6]] + rolls[e, i, 1] * x[d[13]]


@njit(cache=True, nogil=True)
def _apply(scalar, rolls, dofs, x, out):
    """out += sum_e P_e^T M_e P_e x, element by element."""
    for e in range(scalar.shape[0]):
        _apply_element(scalar, rolls, dofs, x, out, e)


@njit(cache=True, parallel=True)
def _apply_parts(scalar, rolls, dofs, x, out, parts):
    """_apply with the runs of elements between `parts` (mesh.disjoint_parts) on every core."""
    for p in prange(parts.size - 1):
        for e in range(parts[p], parts[p + 1]):
            _apply_element(scalar, rolls, dofs, x, out, e)

"""The consistent mass matrix (Eq. 18b) and the kinetic energy.

Translational inertia m = rho A [kg/m] with the Hermite interpolation of the displacement
components: since T0 is orthonormal and fixed in time, |dr/dt|^2 = |H dq/dt|^2 and
M_e = int m H^T H ds, constant. The paper neglects rotary inertia; ropekit keeps the torsional
part, rho (I2 + I3) for phi (linear shape functions), so that M is positive definite and the
roll has a time scale of its own. Bending rotary inertia stays neglected, as in the paper.
"""

from __future__ import annotations

import numpy as np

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

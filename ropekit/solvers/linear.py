"""Linear solves of the reduced tangent: banded LU where the unknowns form a chain.

The unknowns of an open rod, numbered node after node, give a tangent of bandwidth 13, and a
banded LU (LAPACK gbsv) costs O(n) and beats a general sparse LU. Rings, joints and contact
couple far-apart unknowns; a reverse Cuthill-McKee ordering usually restores a narrow band, and
otherwise the general sparse LU takes over.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from ..fem.blocks import MAX_BANDWIDTH, BlockMatrix, ReducedOperator


def _bandwidths(coo: sp.coo_matrix) -> tuple[int, int]:
    offset = coo.col - coo.row
    return int(max(0, -offset.min(initial=0))), int(max(0, offset.max(initial=0)))


def _banded(coo: sp.coo_matrix, rhs: np.ndarray, lower: int, upper: int) -> np.ndarray:
    ab = np.zeros((lower + upper + 1, coo.shape[0]))
    ab[upper + coo.row - coo.col, coo.col] = coo.data  # entries are unique (summed duplicates)
    return solve_banded(ab, lower, upper, rhs)


def solve_banded(ab: np.ndarray, lower: int, upper: int, rhs: np.ndarray) -> np.ndarray:
    """x with A x = rhs for A in LAPACK banded layout (lower + upper + 1, n); LU with partial
    pivoting (LAPACK gbsv, called directly: the scipy wrapper's checks cost more than the solve
    for small rods). Raises np.linalg.LinAlgError when A is singular."""
    n = ab.shape[1]
    work = np.zeros((2 * lower + upper + 1, n), order="F")
    work[lower:] = ab
    _, _, x, info = lapack.dgbsv(lower, upper, work, rhs, overwrite_ab=True, overwrite_b=False)
    if info > 0:
        raise np.linalg.LinAlgError("singular matrix")
    if info < 0:
        raise ValueError(f"illegal value in argument {-info} of gbsv")
    return x


def solve_banded_spd(ab: np.ndarray, upper: int, rhs: np.ndarray) -> np.ndarray | None:
    """x with A x = rhs for a symmetric A in LAPACK banded layout (2 upper + 1, n), by banded
    Cholesky (LAPACK pbsv on the upper band: a quarter of gbsv's work); None when A is not
    positive definite."""
    _, x, info = lapack.dpbsv(ab[: upper + 1], rhs, lower=0, overwrite_ab=False, overwrite_b=False)
    if info < 0:
        raise ValueError(f"illegal value in argument {-info} of pbsv")
    return x if info == 0 else None


def solve(matrix: sp.spmatrix, rhs: np.ndarray) -> np.ndarray:
    """x with matrix @ x = rhs. Raises np.linalg.LinAlgError / RuntimeError when singular."""
    n = matrix.shape[0]
    if n == 0:
        return np.zeros(0)
    csr = sp.csr_matrix(matrix)
    csr.sum_duplicates()
    coo = csr.tocoo()
    lower, upper = _bandwidths(coo)
    if max(lower, upper) <= MAX_BANDWIDTH:
        return _banded(coo, rhs, lower, upper)
    perm = csgraph.reverse_cuthill_mckee(csr, symmetric_mode=False)
    permuted = csr[perm][:, perm].tocoo()
    lower, upper = _bandwidths(permuted)
    if max(lower, upper) <= MAX_BANDWIDTH:
        x = np.empty(n)
        x[perm] = _banded(permuted, rhs[perm], lower, upper)
        return x
    return spla.splu(csr.tocsc()).solve(rhs)


class ReducedSystem:
    """Solves Z^T A Z y = b for one constraint basis Z, with A a BlockMatrix or a sparse matrix:
    straight from the element blocks into a banded LU when the reduced matrix is narrow, through
    scipy.sparse otherwise."""

    def __init__(self, basis: sp.csr_matrix, element_dofs: np.ndarray) -> None:
        self.basis = basis
        self.operator = ReducedOperator(basis, element_dofs)
        self._zt = None

    def project(self, r: np.ndarray) -> np.ndarray:
        """Z^T r."""
        return self.operator.transpose_apply(r)

    def expand(self, y: np.ndarray) -> np.ndarray:
        """Z y."""
        return self.operator.apply(y)

    def solve(self, matrix, rhs: np.ndarray) -> np.ndarray:
        op = self.operator
        if op.m == 0:
            return np.zeros(0)
        if isinstance(matrix, BlockMatrix) and op.banded and op.fits(matrix.extra):
            ab = op.reduce_banded(matrix)
            # element, mass and damping blocks are symmetric; loads and contact that are not come
            # as extra entries. A symmetric tangent is positive definite in most dynamic steps
            # and away from buckling, and then Cholesky solves it; else the LU does.
            if matrix.extra is None and op.lower == op.upper:
                x = solve_banded_spd(ab, op.upper, rhs)
                if x is not None:
                    return x
            return solve_banded(ab, op.lower, op.upper, rhs)
        if self._zt is None:
            self._zt = self.basis.T.tocsr()
        full = matrix.tocsr() if isinstance(matrix, BlockMatrix) else matrix
        return solve(self._zt @ full @ self.basis, rhs)

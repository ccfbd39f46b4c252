"""Linear solves of the reduced tangent: banded LU where the unknowns form a chain.

The unknowns of an open rod, numbered node after node, give a tangent of bandwidth 13, and a
banded LU (LAPACK gbsv) costs O(n) and beats a general sparse LU. Rings, joints and contact
couple far-apart unknowns; a reverse Cuthill-McKee ordering usually restores a narrow band, and
otherwise the general sparse LU takes over.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl
import scipy.sparse as sp
import scipy.sparse.csgraph as csgraph
import scipy.sparse.linalg as spla

MAX_BANDWIDTH = 96
"""Above this half-bandwidth (after reordering) the sparse LU is used."""


def _bandwidths(coo: sp.coo_matrix) -> tuple[int, int]:
    offset = coo.col - coo.row
    return int(max(0, -offset.min(initial=0))), int(max(0, offset.max(initial=0)))


def _banded(coo: sp.coo_matrix, rhs: np.ndarray, lower: int, upper: int) -> np.ndarray:
    ab = np.zeros((lower + upper + 1, coo.shape[0]))
    ab[upper + coo.row - coo.col, coo.col] = coo.data  # entries are unique (summed duplicates)
    return sl.solve_banded((lower, upper), ab, rhs, check_finite=False, overwrite_ab=True, overwrite_b=False)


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

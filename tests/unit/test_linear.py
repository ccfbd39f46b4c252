"""The banded solves of the reduced tangent: Cholesky where the matrix is symmetric positive
definite, the LU otherwise, both against a dense solve (numpy.linalg.solve, tolerance 1e-10
relative: round-off of well-conditioned systems of a few hundred unknowns)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ropekit.fem.blocks import BlockMatrix
from ropekit.solvers.linear import ReducedSystem, solve_banded, solve_banded_spd


def _chain_blocks(elements: int, shift: float, seed: int = 0) -> BlockMatrix:
    """Symmetric 14 x 14 blocks on a chain of elements (7 unknowns per node), plus shift on the
    diagonal: positive definite for a large shift, indefinite for a negative one."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(elements, 14, 14))
    blocks = a @ a.transpose(0, 2, 1) / 14.0 + shift * np.eye(14)
    dofs = (7 * np.arange(elements)[:, None] + np.arange(14)).astype(np.int64)
    return BlockMatrix(blocks, dofs, 7 * (elements + 1))


def _banded(dense: np.ndarray, width: int) -> np.ndarray:
    n = len(dense)
    ab = np.zeros((2 * width + 1, n))
    for i in range(n):
        for j in range(max(0, i - width), min(n, i + width + 1)):
            ab[width + i - j, j] = dense[i, j]
    return ab


def test_cholesky_matches_lu_and_dense_on_a_positive_definite_band():
    dense = _chain_blocks(20, 1.0).tocsr().toarray()
    rhs = np.random.default_rng(1).normal(size=len(dense))
    ab = _banded(dense, 13)
    expected = np.linalg.solve(dense, rhs)
    for x in (solve_banded_spd(ab, 13, rhs), solve_banded(ab, 13, 13, rhs)):
        assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)


def test_cholesky_declines_an_indefinite_band():
    dense = _chain_blocks(20, -1.0).tocsr().toarray()
    assert np.min(np.linalg.eigvalsh(dense)) < 0
    assert solve_banded_spd(_banded(dense, 13), 13, np.ones(len(dense))) is None


def test_reduced_system_solves_definite_and_indefinite_tangents():
    """Z^T K Z y = b through the element blocks, for a basis that drops the first node's unknowns
    (a clamp): the Cholesky path and, for the indefinite matrix, the LU fallback."""
    for shift in (1.0, -1.0):
        k = _chain_blocks(12, shift, seed=2)
        n = k.shape[0]
        basis = sp.identity(n, format="csr")[:, 7:]
        system = ReducedSystem(basis, k.dofs)
        rhs = np.random.default_rng(3).normal(size=n - 7)
        reduced = (basis.T @ k.tocsr() @ basis).toarray()
        expected = np.linalg.solve(reduced, rhs)
        x = system.solve(k, rhs)
        assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)

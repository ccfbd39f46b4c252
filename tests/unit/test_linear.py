"""The solves of the reduced tangent: banded Cholesky where the matrix is symmetric positive
definite (chain by chain), the banded LU otherwise, the sparse LDL^T of far-coupled symmetric
matrices, all against a dense or sparse direct solve (tolerance 1e-10 relative: round-off of
well-conditioned systems of a few hundred unknowns)."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg  # noqa: F401  (sp.linalg)

from ropekit.fem.blocks import BlockMatrix
from ropekit.solvers.linear import (PARALLEL_UNKNOWNS, BandedCholesky, ReducedSystem, Workspace, _ldl_solve,
                                    lane_groups, solve, solve_banded, solve_banded_spd)


def _chain_blocks(elements: int, shift: float, seed: int = 0) -> BlockMatrix:
    """Symmetric 14 x 14 blocks on a chain of elements (7 unknowns per node), plus shift on the
    diagonal: positive definite for a large shift, indefinite for a negative one."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(elements, 14, 14))
    blocks = a @ a.transpose(0, 2, 1) / 14.0 + shift * np.eye(14)
    dofs = (7 * np.arange(elements)[:, None] + np.arange(14)).astype(np.int64)
    return BlockMatrix(blocks, dofs, 7 * (elements + 1))


def _banded(dense: np.ndarray, width: int) -> np.ndarray:
    """LAPACK's general band layout (2 width + 1, n), as the LU reads it."""
    n = len(dense)
    ab = np.zeros((2 * width + 1, n))
    for i in range(n):
        for j in range(max(0, i - width), min(n, i + width + 1)):
            ab[width + i - j, j] = dense[i, j]
    return ab


def _upper_columns(dense: np.ndarray, width: int) -> np.ndarray:
    """The upper band column by column (n, width + 1), as the Cholesky reads it."""
    n = len(dense)
    abt = np.zeros((n, width + 1))
    for j in range(n):
        for i in range(max(0, j - width), j + 1):
            abt[j, width + i - j] = dense[i, j]
    return abt


def test_cholesky_matches_lu_and_dense_on_a_positive_definite_band():
    dense = _chain_blocks(20, 1.0).tocsr().toarray()
    rhs = np.random.default_rng(1).normal(size=len(dense))
    expected = np.linalg.solve(dense, rhs)
    for x in (solve_banded_spd(_upper_columns(dense, 13), 13, rhs), solve_banded(_banded(dense, 13), 13, 13, rhs)):
        assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)


def test_cholesky_solves_independent_chains_apart():
    """Two uncoupled chains given as one band with their column ranges: each solved on its own
    (in parallel) gives the dense solve of the whole; an indefinite second chain is declined."""
    first, second = (_chain_blocks(8, 1.0, seed=s).tocsr().toarray() for s in (4, 5))
    n1 = len(first)
    columns = np.array([0, n1, n1 + len(second)])
    rhs = np.random.default_rng(6).normal(size=columns[-1])
    dense = np.zeros((columns[-1], columns[-1]))
    dense[:n1, :n1], dense[n1:, n1:] = first, second
    x = solve_banded_spd(_upper_columns(dense, 13), 13, rhs, columns)
    expected = np.linalg.solve(dense, rhs)
    assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)
    dense[n1:, n1:] = _chain_blocks(8, -1.0, seed=5).tocsr().toarray()
    assert solve_banded_spd(_upper_columns(dense, 13), 13, rhs, columns) is None


def test_chains_of_one_length_go_lanes_at_a_time_with_the_same_results_to_the_bit():
    """48 chains of 8 elements and 5 of 6, as a groom's strands: lane_groups puts 3 x 16 of the
    first kind in lanes and factors the other 5 alone; every chain's solution is the one it
    has solved alone (the same operations in the same order), and an indefinite chain inside a
    lane group is declined."""
    sizes = [8] * 48 + [6] * 5
    blocks = [_chain_blocks(e, 1.0, seed=s).tocsr().toarray() for s, e in enumerate(sizes)]
    columns = np.concatenate([[0], np.cumsum([len(b) for b in blocks])])
    assert columns[-1] >= PARALLEL_UNKNOWNS  # the parallel path, where the lanes are
    groups, single = lane_groups(columns)
    assert groups.tolist() == [0, 16, 32] and single.tolist() == list(range(48, 53))
    dense = np.zeros((columns[-1], columns[-1]))
    for a, b, block in zip(columns[:-1], columns[1:], blocks):
        dense[a:b, a:b] = block
    rhs = np.random.default_rng(7).normal(size=(columns[-1], 2))
    x = solve_banded_spd(_upper_columns(dense, 13), 13, rhs, columns)
    for a, b, block in zip(columns[:-1], columns[1:], blocks):
        assert np.array_equal(x[a:b], solve_banded_spd(_upper_columns(block, 13), 13, rhs[a:b]))
    dense[columns[20]:columns[21], columns[20]:columns[21]] = _chain_blocks(8, -1.0, seed=3).tocsr().toarray()
    assert solve_banded_spd(_upper_columns(dense, 13), 13, rhs, columns) is None


def test_a_kept_factor_solves_new_right_hand_sides_as_a_new_factorization_does():
    """A chord step's solve: BandedCholesky's second solve reuses its factor and gives, to the
    bit, what factoring again gives, on the lanes of the parallel path (48 chains of 8 elements
    and 5 of 6) and on the serial one; a band found indefinite stays declined."""
    sizes = [8] * 48 + [6] * 5
    blocks = [_chain_blocks(e, 1.0, seed=s).tocsr().toarray() for s, e in enumerate(sizes)]
    columns = np.concatenate([[0], np.cumsum([len(b) for b in blocks])])
    dense = np.zeros((columns[-1], columns[-1]))
    for a, b, block in zip(columns[:-1], columns[1:], blocks):
        dense[a:b, a:b] = block
    rng = np.random.default_rng(10)
    for chains in (columns, None):  # lanes and singles in parallel; one chain, serially
        band = _upper_columns(dense, 13)
        factor = BandedCholesky(band.copy(), 13, chains, Workspace())
        assert factor.parallel == (chains is not None)
        first = factor.solve(rng.normal(size=columns[-1]))
        assert first is not None
        rhs = rng.normal(size=(columns[-1], 2))
        assert np.array_equal(factor.solve(rhs), solve_banded_spd(band.copy(), 13, rhs, chains))
    dense[columns[20]:columns[21], columns[20]:columns[21]] = _chain_blocks(8, -1.0, seed=3).tocsr().toarray()
    factor = BandedCholesky(_upper_columns(dense, 13), 13, columns)
    assert factor.solve(np.ones(columns[-1])) is None and factor.solve(np.ones(columns[-1])) is None


def test_reduced_system_factors_a_matrix_solved_again_once():
    """Newton's chord steps solve with the tangent of the step before: the same BlockMatrix
    object is reduced and factored once, a new one again (counted), and both solves match the
    dense solution."""
    k = _chain_blocks(40, 1.0, seed=11)
    system = ReducedSystem(sp.identity(k.shape[0], format="csr"), k.dofs, Workspace())
    factored = []
    reduce_upper = system.operator.reduce_upper
    system.operator.reduce_upper = lambda m, out=None: factored.append(m) or reduce_upper(m, out)
    rng = np.random.default_rng(12)
    for matrix in (k, k, _chain_blocks(40, 2.0, seed=11), k):
        rhs = rng.normal(size=k.shape[0])
        expected = np.linalg.solve(matrix.tocsr().toarray(), rhs)
        x = system.solve(matrix, rhs)
        assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)
    assert len(factored) == 3 and factored[0] is factored[2] is k


def test_cholesky_declines_an_indefinite_band():
    dense = _chain_blocks(20, -1.0).tocsr().toarray()
    assert np.min(np.linalg.eigvalsh(dense)) < 0
    assert solve_banded_spd(_upper_columns(dense, 13), 13, np.ones(len(dense))) is None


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


def test_reduced_system_splits_strands_into_chains():
    """40 separate 12-element strands, each clamped at its first node (480 elements: the
    parallel reduction): one chain per strand, and the solve matches a sparse direct solve."""
    strands, elements = 40, 12
    nodes = elements + 1
    rng = np.random.default_rng(7)
    a = rng.normal(size=(strands * elements, 14, 14))
    blocks = a @ a.transpose(0, 2, 1) / 14.0 + np.eye(14)
    first = 7 * nodes * np.arange(strands)
    dofs = (first[:, None, None] + 7 * np.arange(elements)[None, :, None] + np.arange(14)).reshape(-1, 14)
    k = BlockMatrix(blocks, dofs.astype(np.int64), 7 * nodes * strands)
    free = np.setdiff1d(np.arange(k.shape[0]), (first[:, None] + np.arange(7)).ravel())
    basis = sp.identity(k.shape[0], format="csr")[:, free]
    system = ReducedSystem(basis, k.dofs)
    assert len(system.operator.chains[0]) - 1 == strands
    rhs = rng.normal(size=len(free))
    expected = sp.linalg.spsolve((basis.T @ k.tocsr() @ basis).tocsc(), rhs)
    x = system.solve(k, rhs)
    assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)


def test_cholesky_takes_several_right_hand_sides():
    dense = _chain_blocks(10, 1.0, seed=8).tocsr().toarray()
    rhs = np.random.default_rng(9).normal(size=(len(dense), 2))
    x = solve_banded_spd(_upper_columns(dense, 13), 13, rhs)
    expected = np.linalg.solve(dense, rhs)
    assert x.shape == rhs.shape
    assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)


def _coupled_chains(shift: float, seed: int) -> sp.csr_matrix:
    """Two 20-element chains (147 unknowns each) plus symmetric couplings between the
    first chain's start and the second's end: a band far wider than the banded solvers take,
    as contact between two ropes makes it."""
    k = _chain_blocks(20, shift, seed=seed).tocsr()
    n = k.shape[0]
    dense = np.zeros((2 * n, 2 * n))
    dense[:n, :n] = dense[n:, n:] = k.toarray()
    rng = np.random.default_rng(seed)
    c = 0.1 * rng.normal(size=(6, 6))
    dense[:6, -6:] += c
    dense[-6:, :6] += c.T
    return sp.csr_matrix(dense)


def test_far_coupled_symmetric_systems_are_solved_by_sparse_ldl():
    """A symmetric matrix of half-bandwidth beyond MAX_BANDWIDTH goes to the sparse LDL^T; a
    non-symmetric one and an indefinite one still come out right (through the LU fallback
    where the LDL^T declines)."""
    for shift, symmetric in ((1.0, True), (-1.0, True), (1.0, False)):
        a = _coupled_chains(shift, seed=10).tolil()
        if not symmetric:
            a[0, a.shape[0] - 1] += 0.5
        a = a.tocsr()
        rhs = np.random.default_rng(11).normal(size=a.shape[0])
        expected = np.linalg.solve(a.toarray(), rhs)
        x = solve(a, rhs)
        assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)
        if shift > 0:
            assert (_ldl_solve(a, rhs) is not None) == symmetric


def test_a_sparse_ldl_of_the_same_pattern_reuses_the_analysis_and_solves_right():
    """Consecutive far-coupled matrices of one pattern (Newton's tangents while the contact
    pairs stay) refactor the last LDL^T's analysis; another pattern makes a new one. Each
    solve matches the dense one."""
    from ropekit.solvers.linear import _LAST_LDL

    rhs = np.random.default_rng(12).normal(size=_coupled_chains(1.0, seed=13).shape[0])
    solvers = []
    for seed, extra in ((13, False), (14, False), (15, True)):
        a = _coupled_chains(1.0, seed=seed).tolil()
        if extra:  # a new far coupling: a new pattern
            a[10, a.shape[0] - 20] = a[a.shape[0] - 20, 10] = 0.05
        a = a.tocsr()
        x = _ldl_solve(a, rhs)
        expected = np.linalg.solve(a.toarray(), rhs)
        assert np.linalg.norm(x - expected) <= 1e-10 * np.linalg.norm(expected)
        solvers.append(_LAST_LDL.solver)
    assert solvers[0] is solvers[1] and solvers[2] is not solvers[1]


def test_the_reduction_of_unit_rows_and_of_general_rows_agree_with_the_dense_product():
    """Z^T K Z in upper columns (ReducedOperator.reduce_upper) for a basis whose first node is
    held by a riding clamp's null space (a column mixing its 7 unknowns, weights not 1) and whose
    other unknowns are free: the first element is reduced through Z's rows, the others straight
    from their blocks (every row a unit entry). Both must give the dense product's entries.

    SOURCE: the dense product. TOLERANCE: 1e-13 of the largest entry (round-off)."""
    k = _chain_blocks(12, 1.0, seed=4)
    n = k.shape[0]
    mix = np.random.default_rng(5).normal(size=7)
    basis = sp.hstack([sp.csr_matrix((mix, (np.arange(7), np.zeros(7, dtype=int))), shape=(n, 1)),
                       sp.identity(n, format="csr")[:, 7:]]).tocsr()
    op = ReducedSystem(basis, k.dofs).operator
    direct, _ = op._direct
    assert not direct[0] and direct[1:].all()
    dense = (basis.T @ k.tocsr() @ basis).toarray()
    expected = _upper_columns(dense, op.upper)
    np.testing.assert_allclose(op.reduce_upper(k), expected, rtol=0, atol=1e-13 * np.abs(dense).max())

"""Linear solves of the reduced tangent: banded Cholesky or LU where the unknowns form chains.

The unknowns of an open rod, numbered node after node, give a tangent of bandwidth 13, and a
banded factorization costs O(n) and beats a general sparse LU. A symmetric positive definite
tangent (most dynamic steps) is factored by a compiled banded Cholesky, each independent chain
of unknowns (a groom's strands, a scene's separate ropes) on its own and the chains in
parallel; any other by LAPACK's banded LU. Rings, joints and contact couple far-apart unknowns:
a symmetric such tangent (contact between ropes) goes to a sparse LDL^T with a fill-reducing
ordering (qdldl); for others a reverse Cuthill-McKee ordering usually restores a narrow band,
and otherwise the general sparse LU takes over.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.sparse as sp
from numba import njit, prange

from ..fem.blocks import MAX_BANDWIDTH, PARALLEL_BLOCKS, BlockMatrix, ReducedOperator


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
    from scipy.linalg import lapack  # on use, like csgraph and spla below: rods' solves need none of them

    n = ab.shape[1]
    work = np.zeros((2 * lower + upper + 1, n), order="F")
    work[lower:] = ab
    _, _, x, info = lapack.dgbsv(lower, upper, work, rhs, overwrite_ab=True, overwrite_b=False)
    if info > 0:
        raise np.linalg.LinAlgError("singular matrix")
    if info < 0:
        raise ValueError(f"illegal value in argument {-info} of gbsv")
    return x


@njit(cache=True, nogil=True)
def _cholesky_factor(abt, u, c0, c1):
    """Factor the block of columns c0 to c1 of A = U^T U in place by banded Cholesky: abt
    (n, u + 1) holds column j's upper band, A[i, j] at abt[j, u + i - j] for j - u <= i <= j,
    and is overwritten by U. False when the block is not positive definite."""
    for j in range(c0, c1):
        i0 = max(c0, j - u)
        for i in range(i0, j + 1):
            s = abt[j, u + i - j]
            for k in range(max(i0, i - u), i):
                s -= abt[i, u + k - i] * abt[j, u + k - j]
            if i < j:
                abt[j, u + i - j] = s / abt[i, u]
            elif s > 0.0:
                abt[j, u] = np.sqrt(s)
            else:
                return False
    return True


@njit(cache=True, nogil=True)
def _triangular_solve(abt, u, c0, c1, b, x):
    """x = A^-1 b on the block of columns c0 to c1 (b, x: (n, k), k right-hand sides) from its
    factor U in abt (_cholesky_factor): U^T y = b, then U x = y."""
    for r in range(b.shape[1]):
        for j in range(c0, c1):  # U^T y = b
            s = b[j, r]
            for k in range(max(c0, j - u), j):
                s -= abt[j, u + k - j] * x[k, r]
            x[j, r] = s / abt[j, u]
        for j in range(c1 - 1, c0 - 1, -1):  # U x = y
            s = x[j, r]
            for k in range(j + 1, min(c1, j + u + 1)):
                s -= abt[k, u + j - k] * x[k, r]
            x[j, r] = s / abt[j, u]


LANES = 16
"""Chains of one length factored together, one per SIMD lane (_cholesky_lanes)."""


@njit(cache=True, nogil=True)
def _cholesky_lanes(abt, u, starts, n, a, s, bad):
    """_cholesky_factor for the LANES chains of n columns starting at starts[0:LANES], the same
    operations in the same order for each (the same factors to the bit), into a (n, u + 1,
    LANES) with the chains innermost, so that every loop over them is one vector loop; bad[lane]
    where that chain is not positive definite (its factor is then undefined)."""
    for j in range(n):
        for t in range(u + 1):
            for lane in range(LANES):
                a[j, t, lane] = abt[starts[lane] + j, t]
    bad[:] = False
    for j in range(n):
        i0 = max(0, j - u)
        for i in range(i0, j + 1):
            for lane in range(LANES):
                s[lane] = a[j, u + i - j, lane]
            for k in range(max(i0, i - u), i):
                for lane in range(LANES):
                    s[lane] -= a[i, u + k - i, lane] * a[j, u + k - j, lane]
            if i < j:
                for lane in range(LANES):
                    a[j, u + i - j, lane] = s[lane] / a[i, u, lane]
            else:
                for lane in range(LANES):
                    if s[lane] > 0.0:
                        a[j, u, lane] = np.sqrt(s[lane])
                    else:  # this chain is not positive definite; the others go on
                        bad[lane] = True
                        a[j, u, lane] = 1.0


@njit(cache=True, nogil=True)
def _triangular_lanes(a, u, starts, n, b, x, y, s):
    """_triangular_solve for the LANES chains of _cholesky_lanes from their factors a, with the
    right-hand sides gathered into y (n, k, LANES)."""
    k_rhs = b.shape[1]
    for j in range(n):
        for r in range(k_rhs):
            for lane in range(LANES):
                y[j, r, lane] = b[starts[lane] + j, r]
    for r in range(k_rhs):
        for j in range(n):  # U^T y = b
            for lane in range(LANES):
                s[lane] = y[j, r, lane]
            for k in range(max(0, j - u), j):
                for lane in range(LANES):
                    s[lane] -= a[j, u + k - j, lane] * y[k, r, lane]
            for lane in range(LANES):
                y[j, r, lane] = s[lane] / a[j, u, lane]
        for j in range(n - 1, -1, -1):  # U x = y
            for lane in range(LANES):
                s[lane] = y[j, r, lane]
            for k in range(j + 1, min(n, j + u + 1)):
                for lane in range(LANES):
                    s[lane] -= a[k, u + j - k, lane] * y[k, r, lane]
            for lane in range(LANES):
                y[j, r, lane] = s[lane] / a[j, u, lane]
    for lane in range(LANES):
        for j in range(n):
            for r in range(k_rhs):
                x[starts[lane] + j, r] = y[j, r, lane]


@njit(cache=True, parallel=True)
def _cholesky_chains(abt, u, column_ptr, groups, single, offsets, factors, b, x, ok, factor):
    """Chains LANES at a time from each of `groups` (the first of LANES consecutive chains of one
    length), their factors in factors[offsets[g]:offsets[g + 1]], then the `single` ones alone,
    their factors in abt, on every core; each factored first where `factor`, then solved."""
    for g in prange(groups.size):
        c = groups[g]
        n = column_ptr[c + 1] - column_ptr[c]
        a = factors[offsets[g]:offsets[g + 1]].reshape((n, u + 1, LANES))
        s = np.empty(LANES)
        if factor:
            bad = np.empty(LANES, dtype=np.bool_)
            _cholesky_lanes(abt, u, column_ptr[c:c + LANES], n, a, s, bad)
            for lane in range(LANES):
                ok[c + lane] = not bad[lane]
        _triangular_lanes(a, u, column_ptr[c:c + LANES], n, b, x, np.empty((n, b.shape[1], LANES)), s)
    for i in prange(single.size):
        c = single[i]
        if factor:
            ok[c] = _cholesky_factor(abt, u, column_ptr[c], column_ptr[c + 1])
        if ok[c]:
            _triangular_solve(abt, u, column_ptr[c], column_ptr[c + 1], b, x)


@njit(cache=True)
def _cholesky_chains_serial(abt, u, column_ptr, b, x, ok, factor):
    for c in range(column_ptr.size - 1):
        if factor:
            ok[c] = _cholesky_factor(abt, u, column_ptr[c], column_ptr[c + 1])
        if ok[c]:
            _triangular_solve(abt, u, column_ptr[c], column_ptr[c + 1], b, x)


def lane_groups(column_ptr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(the first chain of each run of LANES consecutive chains of one length, the chains in no
    such run) for chains starting at column_ptr: a groom's strands of one element count go
    LANES at a time."""
    lengths = np.diff(column_ptr)
    starts = np.flatnonzero(np.concatenate([[True], lengths[1:] != lengths[:-1]]))
    ends = np.append(starts[1:], lengths.size)
    groups = np.concatenate([np.arange(a, e - LANES + 1, LANES) for a, e in zip(starts, ends)] + [np.zeros(0, int)])
    grouped = np.zeros(lengths.size, dtype=bool)
    grouped[(groups[:, None] + np.arange(LANES)).ravel()] = True
    return groups.astype(np.int64), np.flatnonzero(~grouped).astype(np.int64)


PARALLEL_UNKNOWNS = 7 * PARALLEL_BLOCKS
"""From this many unknowns in several chains on, the chains are factored on every core."""


class Workspace:
    """Arrays that a solver's successive solves reuse instead of allocating them: a groom's band
    and its factors are 10 MB each, and allocated anew at every Newton iteration their pages
    were faulted in again (2,800 page faults and 2 ms a step, 1,000 strands). One user at a
    time: a solver passes its own to each step's ReducedSystem."""

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def array(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """The array `name` of this shape (uninitialized; the last one of that name if it fits)."""
        a = self._arrays.get(name)
        if a is None or a.shape != shape:
            a = self._arrays[name] = np.empty(shape)
        return a


class BandedCholesky:
    """A = U^T U for a symmetric A given by its upper band column by column, abt (n, upper + 1)
    with A[i, j] at abt[j, upper + i - j] (overwritten), by banded Cholesky (a quarter of the
    LU's work): the independent diagonal blocks starting at column_ptr (default: one block),
    e.g. a groom's strands, in parallel, those of one size LANES at a time. The first solve
    factors; later ones reuse the factor (Newton's chord steps: two triangular solves instead of
    a reduction and a factorization). The lane groups' factors go into `workspace` if given."""

    def __init__(self, abt: np.ndarray, upper: int, column_ptr: np.ndarray | None = None,
                 workspace: Workspace | None = None) -> None:
        n = abt.shape[0]
        self.abt, self.upper = abt, upper
        self.column_ptr = np.array([0, n], dtype=np.int64) if column_ptr is None else column_ptr
        self.ok = np.empty(self.column_ptr.size - 1, dtype=np.bool_)
        self.factored = False
        self.parallel = self.column_ptr.size > 2 and n >= PARALLEL_UNKNOWNS
        if self.parallel:
            self.groups, self.single = lane_groups(self.column_ptr)
            sizes = (self.column_ptr[self.groups + 1] - self.column_ptr[self.groups]) * (upper + 1) * LANES
            self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
            shape = (int(self.offsets[-1]),)  # the lane groups' factors, chains innermost
            self.factors = np.empty(shape) if workspace is None else workspace.array("lane_factors", shape)

    def solve(self, rhs: np.ndarray) -> np.ndarray | None:
        """x with A x = rhs (n,) or (n, k); None when A is not positive definite."""
        if self.factored and not self.ok.all():
            return None
        b = np.ascontiguousarray(rhs, dtype=float).reshape(self.abt.shape[0], -1)
        x = np.empty_like(b)
        factor, self.factored = not self.factored, True
        if self.parallel:
            _cholesky_chains(self.abt, self.upper, self.column_ptr, self.groups, self.single, self.offsets,
                             self.factors, b, x, self.ok, factor)
        else:
            _cholesky_chains_serial(self.abt, self.upper, self.column_ptr, b, x, self.ok, factor)
        return x.reshape(np.shape(rhs)) if self.ok.all() else None


def solve_banded_spd(abt: np.ndarray, upper: int, rhs: np.ndarray,
                     column_ptr: np.ndarray | None = None) -> np.ndarray | None:
    """x with A x = rhs (n,) or (n, k) by BandedCholesky(abt, upper, column_ptr); None when A is
    not positive definite. abt is overwritten."""
    return BandedCholesky(abt, upper, column_ptr).solve(rhs)


LDL_RESIDUAL = 1e-10
"""Largest residual |A x - b| of an LDL^T solve, relative to |A|_F |x| + |b|, that is kept."""


class _LastFactor:
    """The last sparse LDL^T and the pattern it was made for. Newton's tangents keep their
    pattern while the active contact pairs stay the same, and a factorization of the same
    pattern reuses the fill-reducing ordering and the symbolic analysis (qdldl's update: 0.2 ms
    against 1.2 ms for a new one, 2,870 unknowns); the ordering depends on the pattern only, so
    the factors are the same either way."""

    def __init__(self) -> None:
        self.solver = None
        self.pattern: tuple[np.ndarray, np.ndarray] | None = None

    def factor(self, qdldl, upper: sp.csc_matrix):
        pattern, self.pattern = self.pattern, None  # kept again only once this factorization succeeds
        same = pattern is not None and np.array_equal(pattern[0], upper.indptr) \
            and np.array_equal(pattern[1], upper.indices)
        if same:
            self.solver.update(upper, upper=True)
        else:
            self.solver = qdldl.Solver(upper, upper=True)
            pattern = (upper.indptr.copy(), upper.indices.copy())
        self.pattern = pattern
        return self.solver


_LAST_LDL = _LastFactor()


@lru_cache(maxsize=4)
def _probe_vectors(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Two fixed generic vectors of length n for the symmetry probe of _ldl_solve (read only)."""
    return 1.0 + 0.5 * np.sin(np.arange(n)), 1.0 + 0.5 * np.cos(1.7 * np.arange(n))


def _ldl_solve(csr: sp.csr_matrix, rhs: np.ndarray) -> np.ndarray | None:
    """x with A x = rhs for a symmetric sparse A by a sparse LDL^T with a fill-reducing (AMD)
    ordering (qdldl), or None: A is not symmetric, a pivot vanished, or the residual shows the
    unpivoted factorization lost accuracy (an indefinite A may). Contact couples far-apart
    unknowns of a pile of ropes; this costs a third of the general LU there."""
    scale = float(np.linalg.norm(csr.data))
    # a symmetric A has y.A x = x.A y; two products with fixed generic vectors tell a
    # non-symmetric one (the residual test below is the safeguard) for a third of the cost of
    # forming A - A^T
    n = csr.shape[0]
    u, w = _probe_vectors(n)
    if abs(w @ (csr @ u) - u @ (csr @ w)) > 1e-12 * scale * np.linalg.norm(u) * np.linalg.norm(w):
        return None
    import qdldl  # the one place it is used

    # the CSR arrays of A's lower triangle are the CSC arrays of its upper one, which qdldl reads
    rows = np.repeat(np.arange(n), np.diff(csr.indptr))
    lower = csr.indices <= rows
    indptr = np.concatenate([[0], np.cumsum(np.bincount(rows[lower], minlength=n))])
    upper = sp.csc_matrix((csr.data[lower], csr.indices[lower], indptr), shape=csr.shape)
    try:
        factor = _LAST_LDL.factor(qdldl, upper)
        b = np.asarray(rhs, dtype=float)
        x = factor.solve(b) if b.ndim == 1 else np.column_stack([factor.solve(c) for c in b.T])
    except (ValueError, RuntimeError):
        return None
    if not np.all(np.isfinite(x)):
        return None
    if np.linalg.norm(csr @ x - b) > LDL_RESIDUAL * (scale * np.linalg.norm(x) + np.linalg.norm(b)):
        return None
    return x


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
    x = _ldl_solve(csr, rhs)
    if x is not None:
        return x
    import scipy.sparse.csgraph as csgraph
    import scipy.sparse.linalg as spla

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
    straight from the element blocks into a banded Cholesky or LU when the reduced matrix is
    narrow, through scipy.sparse otherwise. A BlockMatrix solved again (the same object: a
    chord step of Newton's) reuses its Cholesky factor. With a `workspace`, the band and its
    factors are kept in its arrays."""

    def __init__(self, basis: sp.csr_matrix, element_dofs: np.ndarray, workspace: Workspace | None = None) -> None:
        self.basis = basis
        self.operator = ReducedOperator(basis, element_dofs)
        self._zt = None
        self._workspace = workspace
        self._cholesky: tuple[BlockMatrix, BandedCholesky] | None = None  # the last one, and its matrix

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
            # element, mass and damping blocks are symmetric; loads and contact that are not come
            # as extra entries. A symmetric tangent is positive definite in most dynamic steps
            # and away from buckling, and then Cholesky solves it, chain by chain; else the LU does.
            if matrix.extra is None and op.lower == op.upper:
                # the same matrix again (a chord step of Newton's) is solved with its factor
                if self._cholesky is None or self._cholesky[0] is not matrix:
                    ws = self._workspace
                    band = op.reduce_upper(matrix, None if ws is None else ws.array("band", (op.m, op.upper + 1)))
                    self._cholesky = (matrix, BandedCholesky(band, op.upper, op.chains[0], ws))
                x = self._cholesky[1].solve(rhs)
                if x is not None:
                    return x
            return solve_banded(op.reduce_banded(matrix), op.lower, op.upper, rhs)
        full = matrix.tocsr() if isinstance(matrix, BlockMatrix) else matrix
        if op.identity:  # nothing held (a free pile of ropes): Z^T A Z is A
            return solve(full, rhs)
        if self._zt is None:
            self._zt = self.basis.T.tocsr()
        return solve(self._zt @ full @ self.basis, rhs)

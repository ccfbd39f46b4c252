"""Matrices kept as sums of element blocks, and their reduction to the constraints' null space.

A tangent, mass or effective matrix of the rods is sum_e P_e^T B_e P_e over (E, 14, 14) element
blocks plus a few extra entries (point-moment load stiffness). Solvers need Z^T A Z for the
constraint basis Z (mostly identity columns); building it straight from the blocks into banded
storage costs O(E) with no sparse-matrix bookkeeping, which dominates small problems (a hair
strand, the paper's 20-element blade) when done through scipy.sparse.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np
import scipy.sparse as sp
from numba import njit, prange


@njit(cache=True)
def _block_matvec(blocks, dofs, x, out):
    out[:] = 0.0
    for e in range(blocks.shape[0]):
        for a in range(14):
            acc = 0.0
            for b in range(14):
                acc += blocks[e, a, b] * x[dofs[e, b]]
            out[dofs[e, a]] += acc


@njit(cache=True, parallel=True)
def _scaled_sum(a, x, b, y, out):
    """out = a x + b y over (E, 14, 14) blocks, in one pass (numpy makes two temporaries of a
    groom's 20 MB of blocks)."""
    for e in prange(x.shape[0]):
        for i in range(14):
            for j in range(14):
                out[e, i, j] = a * x[e, i, j] + b * y[e, i, j]


@njit(cache=True, nogil=True, inline="always")
def _entry(terms, e, a, b):
    """Entry (a, b) of element e's block of terms = (x, sx, y, sy), sx x + sy y (x itself
    when sy is 0: BlockSum, _terms)."""
    x, sx, y, sy = terms
    return x[e, a, b] if sy == 0.0 else sx * x[e, a, b] + sy * y[e, a, b]


@njit(cache=True, nogil=True)
def _reduce_element(e, terms, dofs, indptr, indices, data, upper, ab, upper_columns):
    """ab += Z^T B_e Z: all of it in LAPACK's band layout (lower + upper + 1, m), or with
    `upper_columns` its upper triangle column by column, (m, upper + 1) with column j's rows
    j - upper to j in ab[j] (contiguous, as the Cholesky of linear.py reads them). B_e from
    `terms` (_entry)."""
    for a in range(14):
        da = dofs[e, a]
        for ka in range(indptr[da], indptr[da + 1]):
            ca, za = indices[ka], data[ka]
            for b in range(14):
                v = za * _entry(terms, e, a, b)
                if v == 0.0:
                    continue
                db = dofs[e, b]
                for kb in range(indptr[db], indptr[db + 1]):
                    cb = indices[kb]
                    if not upper_columns:
                        ab[upper + ca - cb, cb] += v * data[kb]
                    elif ca <= cb:
                        ab[cb, upper + ca - cb] += v * data[kb]


@njit(cache=True)
def _reduce_banded(terms, dofs, indptr, indices, data, upper, ab):
    """ab (banded, LAPACK layout with `upper` superdiagonals) += Z^T (sum of blocks) Z."""
    for e in range(dofs.shape[0]):
        _reduce_element(e, terms, dofs, indptr, indices, data, upper, ab, False)


@njit(cache=True, nogil=True)
def _reduce_direct(e, terms, columns, upper, ab):
    """The upper columns of B_e for an element whose every unknown is a reduced unknown of its
    own (Z's row a unit entry) or held outright (no entry, column -1): a groom strand's
    elements past its root. The same sums as _reduce_element's, without Z's indirection."""
    for a in range(14):
        ca = columns[e, a]
        if ca < 0:
            continue
        for b in range(14):
            cb = columns[e, b]
            if cb >= ca:
                ab[cb, upper + ca - cb] += _entry(terms, e, a, b)


@njit(cache=True, nogil=True)
def _reduce_chain(c, terms, dofs, indptr, indices, data, upper, column_ptr, element_ptr, element_order, direct,
                  columns, ab):
    ab[column_ptr[c]:column_ptr[c + 1]] = 0.0  # here rather than by the caller: in parallel, and in cache
    for i in range(element_ptr[c], element_ptr[c + 1]):
        e = element_order[i]
        if direct[e]:
            _reduce_direct(e, terms, columns, upper, ab)
        else:
            _reduce_element(e, terms, dofs, indptr, indices, data, upper, ab, True)


@njit(cache=True, parallel=True)
def _reduce_chains_parallel(terms, dofs, indptr, indices, data, upper, column_ptr, element_ptr, element_order, direct,
                            columns, ab):
    """ab = the upper columns of Z^T (sum of blocks) Z (_reduce_element, or _reduce_direct for
    the `direct` elements, (E,), with their unknowns' reduced `columns` (E, 14)), the chains in
    parallel: a chain's elements touch only its own columns."""
    for c in prange(element_ptr.size - 1):
        _reduce_chain(c, terms, dofs, indptr, indices, data, upper, column_ptr, element_ptr, element_order, direct,
                      columns, ab)


@njit(cache=True)
def _reduce_chains_serial(terms, dofs, indptr, indices, data, upper, column_ptr, element_ptr, element_order, direct,
                          columns, ab):
    for c in range(element_ptr.size - 1):
        _reduce_chain(c, terms, dofs, indptr, indices, data, upper, column_ptr, element_ptr, element_order, direct,
                      columns, ab)


@njit(cache=True)
def _element_columns(dofs, indptr, indices, lo, hi):
    """The lowest and highest reduced column (lo, hi: (E,)) each element touches; -1 for none."""
    for e in range(dofs.shape[0]):
        lo[e], hi[e] = -1, -1
        for a in range(14):
            d = dofs[e, a]
            for k in range(indptr[d], indptr[d + 1]):
                c = indices[k]
                if lo[e] < 0 or c < lo[e]:
                    lo[e] = c
                hi[e] = max(hi[e], c)


def element_columns(dofs: np.ndarray, indptr: np.ndarray, indices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest column of Z (CSR: indptr, indices) that each element's DOFs
    `dofs` (E, 14) reach, (E,) each; -1 for an element with no free unknown."""
    lo, hi = np.empty(len(dofs), np.int64), np.empty(len(dofs), np.int64)
    _element_columns(dofs, indptr, indices, lo, hi)
    return lo, hi


def chains(lo: np.ndarray, hi: np.ndarray, m: int):
    """The independent diagonal blocks of Z^T (sum of blocks) Z, from each element's reduced
    column range (element_columns; m reduced columns): the strands of a groom, the separate
    ropes of a scene. Returns (column_ptr (C + 1,): chain c owns the reduced columns
    column_ptr[c] to column_ptr[c + 1]; element_ptr (C + 1,) and element_order (E',): chain c's
    elements are element_order[element_ptr[c]:element_ptr[c + 1]]; elements with no free
    unknown are in none)."""
    used = np.flatnonzero(hi >= 0)
    # column c is tied to c - 1 when some element spans both
    ties = np.bincount(lo[used] + 1, minlength=m + 1) - np.bincount(hi[used] + 1, minlength=m + 1)
    starts = np.flatnonzero(np.cumsum(ties)[:m] == 0)
    column_ptr = np.append(starts, m)
    chain = np.searchsorted(starts, lo[used], side="right") - 1
    order = np.argsort(chain, kind="stable")
    element_ptr = np.searchsorted(chain[order], np.arange(len(starts) + 1))
    return column_ptr, element_ptr, used[order]


@njit(cache=True)
def _reduce_entries(rows, cols, vals, indptr, indices, data, upper, ab):
    """ab += Z^T A Z for A given as coordinate entries."""
    for i in range(rows.size):
        r, c, v = rows[i], cols[i], vals[i]
        for ka in range(indptr[r], indptr[r + 1]):
            for kb in range(indptr[c], indptr[c + 1]):
                ab[upper + indices[ka] - indices[kb], indices[kb]] += data[ka] * v * data[kb]


@njit(cache=True)
def _transpose_apply(indptr, indices, data, r, out):
    """out = Z^T r for Z in CSR (rows = full DOFs)."""
    out[:] = 0.0
    for i in range(indptr.size - 1):
        ri = r[i]
        for k in range(indptr[i], indptr[i + 1]):
            out[indices[k]] += data[k] * ri


@njit(cache=True)
def _apply(indptr, indices, data, y, out):
    """out = Z y for Z in CSR."""
    for i in range(indptr.size - 1):
        acc = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            acc += data[k] * y[indices[k]]
        out[i] = acc


@njit(cache=True)
def _scatter(target_index, values, out):
    out[:] = 0.0
    for i in range(values.size):
        out[target_index[i]] += values[i]


_PATTERNS: dict[int, tuple] = {}
"""csr_pattern's results for the last two element DOF arrays (a run has one: its mesh's), by id,
each with its array (which keeps that id from being reused). Two only: a groom's pattern is
tens of MB, and a batch worker runs one scene after another."""


def csr_pattern(dofs: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(target, indices, indptr): the n x n CSR pattern of sum_e P_e^T B_e P_e over the element
    DOFs `dofs` (E, 14) and where each block entry lands in its data. Cached: every tangent of
    a run shares its mesh's element DOFs, which are never changed in place."""
    hit = _PATTERNS.get(id(dofs))
    if hit is not None and hit[0] is dofs and hit[1] == n:
        return hit[2]
    rows = np.repeat(dofs, 14, axis=1).ravel()
    cols = np.tile(dofs, (1, 14)).ravel()
    unique, target = np.unique(rows.astype(np.int64) * n + cols, return_inverse=True)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(unique // n, minlength=n))])
    pattern = (target, unique % n, indptr)
    if len(_PATTERNS) >= 2:
        _PATTERNS.pop(next(iter(_PATTERNS)))
    _PATTERNS[id(dofs)] = (dofs, n, pattern)
    return pattern


def blocks_to_csr(blocks: np.ndarray, dofs: np.ndarray, n: int) -> sp.csr_matrix:
    """sum_e P_e^T blocks[e] P_e as an n x n CSR matrix."""
    target, indices, indptr = csr_pattern(dofs, n)
    data = np.empty(len(indices))
    _scatter(target, np.ascontiguousarray(blocks).ravel(), data)
    return sp.csr_matrix((data, indices, indptr), shape=(n, n))


PARALLEL_BLOCKS = 400
"""From this many blocks on, sums of block matrices run compiled on every core."""


class BlockMatrix:
    """sum_e P_e^T blocks[e] P_e + extra, over the element DOFs `dofs` (E, 14), size n x n."""

    def __init__(self, blocks: np.ndarray, dofs: np.ndarray, n: int, extra: sp.coo_matrix | None = None):
        self.blocks = np.ascontiguousarray(blocks)
        self.dofs = dofs
        self.shape = (n, n)
        self.extra = None if extra is None or extra.nnz == 0 else extra.tocoo()

    def __matmul__(self, x: np.ndarray) -> np.ndarray:
        out = np.empty(self.shape[0])
        _block_matvec(self.blocks, self.dofs, np.ascontiguousarray(x, dtype=float), out)
        if self.extra is not None:
            out += self.extra @ x
        return out

    def combine(self, scale: float, other: "BlockMatrix", other_scale: float = 1.0) -> "BlockMatrix":
        """scale * self + other_scale * other (same element DOFs), summed now (BlockSum sums
        where it is used)."""
        blocks = np.empty_like(self.blocks)
        if len(self.blocks) < PARALLEL_BLOCKS:
            np.add(scale * self.blocks, other_scale * other.blocks, out=blocks)
        else:
            _scaled_sum(float(scale), self.blocks, float(other_scale), np.ascontiguousarray(other.blocks), blocks)
        return BlockMatrix(blocks, self.dofs, self.shape[0], _summed_extra(scale, self, other_scale, other))

    def tocsr(self) -> sp.csr_matrix:
        out = blocks_to_csr(self.blocks, self.dofs, self.shape[0])
        return out + self.extra.tocsr() if self.extra is not None else out


class BlockSum(BlockMatrix):
    """scale * first + other_scale * other (same element DOFs) kept as its two terms: the
    reductions of ReducedOperator add them entry by entry as they go, so a dynamic step's
    effective tangent, mass plus stiffness, is never written out (a groom of 12,000 elements:
    19 MB, 2 ms a sum). `blocks` sums them on first use."""

    def __init__(self, scale: float, first: BlockMatrix, other_scale: float, other: BlockMatrix) -> None:
        self.terms = (first.blocks, float(scale), np.ascontiguousarray(other.blocks), float(other_scale))
        self.dofs = first.dofs
        self.shape = first.shape
        self.extra = _summed_extra(scale, first, other_scale, other)

    @cached_property
    def blocks(self) -> np.ndarray:
        x, sx, y, sy = self.terms
        out = np.empty_like(x)
        _scaled_sum(sx, x, sy, y, out)
        return out


def _summed_extra(scale: float, first: BlockMatrix, other_scale: float, other: BlockMatrix):
    """scale * first.extra + other_scale * other.extra (COO), None when neither has any."""
    total = None
    for part in (s * m.extra for s, m in ((scale, first), (other_scale, other)) if m.extra is not None):
        total = part.tocsr() if total is None else total + part.tocsr()
    return None if total is None else total.tocoo()


def _terms(matrix: BlockMatrix) -> tuple:
    """The element blocks of a BlockMatrix as the reduction kernels read them (_entry)."""
    if isinstance(matrix, BlockSum):
        return matrix.terms
    return (matrix.blocks, 1.0, matrix.blocks, 0.0)


def _direct_columns(indptr: np.ndarray, indices: np.ndarray, data: np.ndarray,
                    element_dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which elements (E,) have every unknown either a reduced unknown of its own (Z's row a
    single unit entry) or held outright (an empty row), and each element unknown's reduced
    column (E, 14), -1 where there is none (_reduce_direct)."""
    direct = np.empty(len(element_dofs), dtype=np.bool_)
    columns = np.empty(element_dofs.shape, dtype=np.int64)
    _direct_rows(indptr, indices, data, element_dofs, direct, columns)
    return direct, columns


@njit(cache=True, nogil=True)
def _direct_rows(indptr, indices, data, element_dofs, direct, columns):
    """_direct_columns, element by element (a new constraint basis every step of a groom's
    riding roots: 0.2 ms for 12,000 elements against 1.9 through numpy)."""
    for e in range(element_dofs.shape[0]):
        direct[e] = True
        for a in range(element_dofs.shape[1]):
            d = element_dofs[e, a]
            count = indptr[d + 1] - indptr[d]
            if count == 1 and data[indptr[d]] == 1.0:
                columns[e, a] = indices[indptr[d]]
            else:
                columns[e, a] = -1
                direct[e] = direct[e] and count == 0


MAX_BANDWIDTH = 96
"""Above this half-bandwidth of a reduced matrix the solvers use a general sparse LU."""


class ReducedOperator:
    """Z and Z^T as fast products, and Z^T A Z of a BlockMatrix in banded storage, for one
    constraint basis Z (CSR). `banded` is False when Z^T A Z is not narrow (rings, joints)."""

    def __init__(self, basis: sp.csr_matrix, element_dofs: np.ndarray) -> None:
        z = sp.csr_matrix(basis)
        z.sort_indices()
        self.indptr, self.indices, self.data = z.indptr, z.indices, z.data
        self.n, self.m = z.shape
        self._element_dofs = element_dofs
        self._columns = element_columns(element_dofs, self.indptr, self.indices)
        self.identity = bool(self.n == self.m and np.array_equal(self.indptr, np.arange(self.n + 1))
                             and np.array_equal(self.indices, np.arange(self.n)) and np.all(self.data == 1.0))
        """Whether Z is the identity: nothing is held."""
        lo, hi = self._columns
        used = hi >= 0
        # (lower, upper) bandwidth of Z^T (sum of blocks) Z from the structure alone
        self.lower = self.upper = int(np.max(hi[used] - lo[used], initial=0))
        self.banded = max(self.lower, self.upper) <= MAX_BANDWIDTH

    def transpose_apply(self, r: np.ndarray) -> np.ndarray:
        out = np.empty(self.m)
        _transpose_apply(self.indptr, self.indices, self.data, r, out)
        return out

    def apply(self, y: np.ndarray) -> np.ndarray:
        out = np.empty(self.n)
        _apply(self.indptr, self.indices, self.data, y, out)
        return out

    def fits(self, extra: sp.coo_matrix | None) -> bool:
        """Whether Z^T extra Z stays inside the band of the element blocks (point-moment
        stiffness does; contact between far-apart parts of the rods does not)."""
        if extra is None:
            return True
        if not hasattr(self, "_reach"):
            counts = np.diff(self.indptr)
            lo = np.full(self.n, np.iinfo(np.int64).max)
            hi = np.full(self.n, -1)
            rows = np.repeat(np.arange(self.n), counts)
            np.minimum.at(lo, rows, self.indices)
            np.maximum.at(hi, rows, self.indices)
            self._reach = (lo, hi, counts > 0)
        lo, hi, used = self._reach
        keep = used[extra.row] & used[extra.col]
        r, c = extra.row[keep], extra.col[keep]
        return bool(np.all(hi[r] - lo[c] <= self.upper) and np.all(lo[r] - hi[c] >= -self.lower))

    @cached_property
    def _direct(self) -> tuple[np.ndarray, np.ndarray]:
        """_direct_columns of this basis and mesh (for reduce_upper)."""
        return _direct_columns(self.indptr, self.indices, self.data, self._element_dofs)

    @cached_property
    def chains(self):
        """(column_ptr, element_ptr, element_order) of `chains` for this basis and mesh."""
        return chains(*self._columns, self.m)

    def reduce_upper(self, matrix: BlockMatrix, out: np.ndarray | None = None) -> np.ndarray:
        """The upper band of a symmetric Z^T A Z of element blocks only (no extra entries),
        column by column: (m, upper + 1), column j's rows j - upper to j in row j; into `out`
        if given."""
        ab = np.empty((self.m, self.upper + 1)) if out is None else out  # every chain's columns zeroed by the kernel
        column_ptr, element_ptr, order = self.chains
        kernel = _reduce_chains_parallel if len(order) >= PARALLEL_BLOCKS else _reduce_chains_serial
        kernel(_terms(matrix), matrix.dofs, self.indptr, self.indices, self.data, self.upper, column_ptr, element_ptr,
               order, *self._direct, ab)
        return ab

    def reduce_banded(self, matrix: BlockMatrix) -> np.ndarray:
        """Z^T A Z in LAPACK banded layout, (lower + upper + 1, m); extra entries must stay in
        the band (`fits`)."""
        ab = np.zeros((self.lower + self.upper + 1, self.m))
        _reduce_banded(_terms(matrix), matrix.dofs, self.indptr, self.indices, self.data, self.upper, ab)
        if matrix.extra is not None:
            e = matrix.extra
            _reduce_entries(e.row.astype(np.int64), e.col.astype(np.int64), e.data, self.indptr,
                            self.indices, self.data, self.upper, ab)
        return ab

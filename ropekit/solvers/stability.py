"""Stability of static equilibria from the reduced tangent Z^T K Z (its symmetric part).

An equilibrium is stable where the reduced tangent is positive definite. Along a path the count
of its negative eigenvalues (its inertia) changes only at critical points: limit points, where
the load factor turns back, and bifurcations. The count comes from the pivots of an LDL^T
factorization of the banded matrix (Sylvester's law of inertia), O(n b^2); the eigenvalues
nearest zero, which cross it there, from shift-invert Lanczos (ARPACK) on the banded LU. Rings
and joints that are not banded take a dense eigensolver.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..constraints import reduce
from ..fem.blocks import BlockMatrix
from .linear import ReducedSystem


class Stability(NamedTuple):
    negative: int  # negative eigenvalues of the symmetric reduced tangent
    nearest: np.ndarray  # (count,) its eigenvalues nearest zero, ascending


@njit(cache=True)
def _negative_pivots(low: np.ndarray) -> int:
    """Negative pivots of the LDL^T factorization (no pivoting) of a symmetric band matrix in
    lower band storage low[i - j, j] = A[i, j]; -1 where a pivot vanishes."""
    b = low.shape[0] - 1
    n = low.shape[1]
    f = low.copy()  # f[i - j, j] becomes L[i, j]; f[0, j] the pivot d_j
    negative = 0
    for j in range(n):
        d = f[0, j]
        for k in range(max(0, j - b), j):
            d -= f[j - k, k] * f[j - k, k] * f[0, k]
        if d == 0.0:
            return -1
        f[0, j] = d
        if d < 0.0:
            negative += 1
        for i in range(j + 1, min(n, j + b + 1)):
            v = f[i - j, j]
            for k in range(max(0, i - b), j):
                v -= f[i - k, k] * f[j - k, k] * f[0, k]
            f[i - j, j] = v / d
    return negative


def _symmetric_band(ab: np.ndarray, b: int) -> np.ndarray:
    """The symmetric part of A (LAPACK general band layout ab[b + i - j, j], b sub- and
    superdiagonals) in the same layout."""
    m = ab.shape[1]
    out = np.zeros_like(ab)
    out[b] = ab[b]
    for d in range(1, b + 1):  # A[j + d, j] at ab[b + d, j], A[j, j + d] at ab[b - d, j + d]
        half = 0.5 * (ab[b + d, : m - d] + ab[b - d, d:])
        out[b + d, : m - d] = half
        out[b - d, d:] = half
    return out


def _nearest_banded(sym: np.ndarray, b: int, count: int) -> np.ndarray | None:
    """The `count` eigenvalues nearest zero of the banded symmetric matrix, by shift-invert
    Lanczos; None where it is exactly singular or Lanczos fails."""
    import scipy.sparse.linalg as spla  # on use: an analysis that asks for no eigenvalues needs none
    from scipy.linalg import lapack

    m = sym.shape[1]
    work = np.zeros((3 * b + 1, m), order="F")
    work[b:] = sym
    lu, piv, info = lapack.dgbtrf(work, b, b)
    if info != 0:
        return None

    def inverse(x):
        return lapack.dgbtrs(lu, b, b, x, piv)[0]

    op = spla.LinearOperator((m, m), matvec=inverse, dtype=float)
    dummy = spla.LinearOperator((m, m), matvec=lambda x: x, dtype=float)  # unused with OPinv
    # a few more than asked, from a generic start (a symmetric one would miss one of a pair of
    # equal eigenvalues, as a round rod's two bending planes give)
    extra = min(count + 2, m - 2)
    try:
        values = spla.eigsh(dummy, k=extra, sigma=0.0, OPinv=op, which="LM", return_eigenvectors=False,
                            tol=1e-10, v0=np.random.default_rng(0).standard_normal(m))
    except (np.linalg.LinAlgError, spla.ArpackError, spla.ArpackNoConvergence):
        return None
    return np.sort(values[np.argsort(np.abs(values))[:count]])


def reduced_stability(k: BlockMatrix, basis, element_dofs: np.ndarray, count: int = 3) -> Stability:
    """Inertia and the `count` eigenvalues nearest zero of the symmetric part of Z^T K Z."""
    op = ReducedSystem(basis, element_dofs).operator
    m = op.m
    if m == 0:
        return Stability(0, np.zeros(0))
    if op.banded and op.lower == op.upper and m > 3 * count + 8:
        b = op.upper
        sym = _symmetric_band(op.reduce_banded(k), b)
        negative = int(_negative_pivots(np.ascontiguousarray(sym[b:])))
        if negative >= 0:
            if count == 0:
                return Stability(negative, np.zeros(0))
            nearest = _nearest_banded(sym, b, count)
            if nearest is not None:
                return Stability(negative, nearest)
            # exactly singular, or Lanczos failed: the dense path below
    kr = (basis.T @ k.tocsr() @ basis).toarray()
    values = np.linalg.eigvalsh(0.5 * (kr + kr.T))
    nearest = values[np.sort(np.argsort(np.abs(values))[: min(count, m)])]
    return Stability(int(np.sum(values < 0)), nearest)


def limit_point_hint(problem, load_factors, states, charts, failed: float) -> str:
    """A sentence for the error of a load-controlled solve that stopped short of load factor
    `failed`: where the reduced tangent's eigenvalue nearest zero, falling like
    sqrt(lam_c - lam) as a limit point lam_c nears, extrapolates to zero within the failed step
    (or is already negative), the limit point's load factor and the remedy; else ''."""
    model = problem.model
    if len(states) < 3:
        return ""

    def nearest(i):
        red = reduce(model, load_factors[i], near=states[i], chart=charts[i])
        _, k = problem.residual_and_tangent(states[i], load_factors[i], charts[i])
        return reduced_stability(k, red.basis, model.mesh.element_dofs, 1)

    first, before, last = nearest(0), nearest(-2), nearest(-1)
    if not (first.nearest.size and before.nearest.size and last.nearest.size):
        return ""
    l0, l1 = load_factors[-2], load_factors[-1]
    e0, e1 = before.nearest[0] ** 2, last.nearest[0] ** 2
    if last.negative > first.negative:
        estimate = l1
    elif e1 < e0 and l1 > l0:
        estimate = l1 + e1 * (l1 - l0) / (e0 - e1)  # where the squared eigenvalue reaches zero
        if estimate > l1 + 2.0 * (failed - l1):
            return ""
    else:
        return ""
    return (f"; the load path has a limit point near load factor {estimate:.6g} (the tangent's eigenvalue "
            f"nearest zero fell from {first.nearest[0]:.3g} at load factor {load_factors[0]:g} to "
            f"{last.nearest[0]:.3g}): load control cannot pass it; follow the path with [analysis] "
            'kind = "arclength" (ropekit.solve_arclength)')

"""Eigenvalues of the reduced tangent stiffness: stability along a static path, buckling loads."""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from ..constraints import reduce
from .static import StaticProblem


def tangent_eigenvalues(model, q: np.ndarray, load_factor: float = 1.0, count: int = 6,
                        problem: StaticProblem | None = None) -> np.ndarray:
    """The `count` lowest eigenvalues (ascending) of the symmetric part of Z^T K_T(q) Z.

    K_T includes the load stiffness of point moments; Z is the constraint null space at
    `load_factor`, so a zero crossing marks a limit or bifurcation point (Euler buckling).
    """
    problem = problem or StaticProblem(model)
    _, k = problem.residual_and_tangent(q, load_factor)
    k = k.tocsr()
    z = reduce(model, load_factor).basis
    kr = (z.T @ k @ z).tocsc()
    sym = 0.5 * (kr + kr.T)
    n = sym.shape[0]
    count = min(count, n)
    if n <= 1500:
        return np.linalg.eigvalsh(sym.toarray())[:count]
    values = spla.eigsh(sym, k=count, sigma=0.0, which="LM", return_eigenvectors=False)
    return np.sort(values)

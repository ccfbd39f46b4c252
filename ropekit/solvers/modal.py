"""Eigenvalues of the reduced tangent: stability along a static path, buckling loads, and the
small-vibration frequencies of a state."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl
import scipy.sparse.linalg as spla

from ..constraints import reduce
from ..fem.blocks import BlockMatrix
from ..fem.chart import Chart
from ..fem.mass import element_mass
from .static import StaticProblem


def tangent_eigenvalues(model, q: np.ndarray, load_factor: float = 1.0, count: int = 6,
                        problem: StaticProblem | None = None, chart: Chart | None = None) -> np.ndarray:
    """The `count` lowest eigenvalues (ascending) of the symmetric part of Z^T K_T(q) Z.

    K_T includes the load stiffness of point moments; Z is the constraint null space at
    `load_factor`, so a zero crossing marks a limit or bifurcation point (Euler buckling).
    `chart` is the frame chart of q (a Trajectory's `chart(frame)`; default: the reference).
    """
    problem = problem or StaticProblem(model)
    _, k = problem.residual_and_tangent(q, load_factor, chart)
    k = k.tocsr()
    z = reduce(model, load_factor, chart=chart).basis
    kr = (z.T @ k @ z).tocsc()
    sym = 0.5 * (kr + kr.T)
    n = sym.shape[0]
    count = min(count, n)
    if n <= 1500:
        return np.linalg.eigvalsh(sym.toarray())[:count]
    values = spla.eigsh(sym, k=count, sigma=0.0, which="LM", return_eigenvectors=False)
    return np.sort(values)


def natural_frequencies(model, q: np.ndarray, count: int = 6, time: float = 0.0,
                        load_factor: float = 1.0, chart: Chart | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Small-vibration frequencies [Hz] and mode shapes (ndof, count) about the state q.

    Solves (Z^T K_T Z) phi = omega^2 (Z^T M Z) phi with K_T the tangent at q (it carries the
    geometric stiffness of the internal forces there, such as a rotor's centrifugal tension)
    and M the consistent mass, on the constraints' null space at `time`. Modes are mass
    normalized; frequencies ascending. `chart` as for tangent_eigenvalues.
    """
    problem = StaticProblem(model)
    _, k = problem.residual_and_tangent(q, load_factor, chart)
    mesh = model.mesh
    mass = BlockMatrix(element_mass(mesh), mesh.element_dofs, mesh.dof_count).tocsr()
    z = reduce(model, load_factor, time, near=q, chart=chart).basis
    kr = (z.T @ k.tocsr() @ z).toarray()
    mr = (z.T @ mass @ z).toarray()
    count = min(count, kr.shape[0])
    # the full solve: a subset of the spectrum goes through a LAPACK driver that loses digits on
    # this badly conditioned pencil (EA / EI), and the answer then depends on `count`
    values, vectors = sl.eigh(0.5 * (kr + kr.T), mr)
    freq = np.sqrt(np.maximum(values[:count], 0.0)) / (2.0 * np.pi)
    return freq, z @ vectors[:, :count]

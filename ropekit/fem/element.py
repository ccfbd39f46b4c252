"""The paper's element: strain energy, internal force and exact tangent (Eq. 13-23).

At each quadrature point z = G q_e + g0 (8 numbers, linear in the element's 14 unknowns), the
strains (e, rho1, rho2, rho3) and their derivatives come in closed form from `_kernels`, and

    psi = 1/2 (EA e^2 + GJ (rho1 - k1)^2 + EI2 (rho2 - k2)^2 + EI3 (rho3 - k3)^2)     (Eq. 13)
    f_e = sum_q w_q l G^T dpsi/dz,    K_e = sum_q w_q l G^T d2psi/dz2 G.

The paper differentiated part of the tangent by finite differences; here it is exact.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._kernels import strain_jet


@njit(cache=True, nogil=True, error_model="numpy")
def _point_energy_jet(z, k, p, stiff, grad, hess, eps, jac, h4):
    """psi, dpsi/dz (8,) and d2psi/dz2 (8, 8) at one point; eps (4,), jac (4, 8) and h4
    (4, 8, 8) are scratch for the strain jet (only its upper triangles are read)."""
    strain_jet(z, k, p, eps, jac, h4)
    r0 = eps[0]
    r1, r2, r3 = eps[1] - k[0], eps[2] - k[1], eps[3] - k[2]
    res = (r0, r1, r2, r3)
    psi = 0.5 * (stiff[0] * r0 * r0 + stiff[1] * r1 * r1 + stiff[2] * r2 * r2 + stiff[3] * r3 * r3)
    for j in range(8):
        acc = 0.0
        for i in range(4):
            acc += stiff[i] * res[i] * jac[i, j]
        grad[j] = acc
    for j in range(8):
        for m in range(j, 8):
            acc = 0.0
            for i in range(4):
                acc += stiff[i] * (jac[i, j] * jac[i, m] + res[i] * h4[i, j, m])
            hess[j, m] = acc
            hess[m, j] = acc
    return psi


@njit(cache=True, nogil=True)
def _scratch():
    """Work arrays of one element evaluation, allocated once per thread of work."""
    return (np.empty(14), np.empty(8), np.empty(8), np.empty((8, 8)), np.empty((8, 14)),
            np.empty(14), np.empty((14, 14)), np.empty(4), np.empty((4, 8)), np.empty((4, 8, 8)))


@njit(cache=True, nogil=True, error_model="numpy")
def _element(e, G, weights, kq, poles, stiffness, element_dofs, q, fe, ke, with_tangent, scratch):
    """Energy of element e; its force and (optionally) tangent written into fe[e], ke[e]."""
    qe, z, grad, hess, hg, f, kk, eps, jac, h4 = scratch
    n_q = weights.shape[1]
    for j in range(14):
        qe[j] = q[element_dofs[e, j]]
    f[:] = 0.0
    if with_tangent:
        kk[:, :] = 0.0
    en = 0.0
    for iq in range(n_q):
        g = G[e, iq]
        for i in range(8):
            acc = 0.0
            for j in range(14):
                acc += g[i, j] * qe[j]
            z[i] = acc
        z[0] += 1.0
        w = weights[e, iq]
        en += w * _point_energy_jet(z, kq[e, iq], poles[e], stiffness[e], grad, hess, eps, jac, h4)
        for j in range(14):
            acc = 0.0
            for i in range(8):
                acc += g[i, j] * grad[i]
            f[j] += w * acc
        if with_tangent:
            # G^T H G, skipping the zeros of G (a straight element's G has 28 of 112 nonzero)
            hg[:, :] = 0.0
            for b in range(14):
                for m in range(8):
                    gmb = g[m, b]
                    if gmb != 0.0:
                        for i in range(8):
                            hg[i, b] += hess[i, m] * gmb
            for a in range(14):
                for i in range(8):
                    gia = w * g[i, a]
                    if gia != 0.0:
                        for b in range(a, 14):
                            kk[a, b] += gia * hg[i, b]
    fe[e] = f
    if with_tangent:
        for a in range(14):
            for b in range(a, 14):
                ke[e, a, b] = kk[a, b]
                ke[e, b, a] = kk[a, b]
    return en


@njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def _elements_parallel(G, weights, kq, poles, stiffness, element_dofs, q, fe, ke, with_tangent):
    energy = np.zeros(weights.shape[0])
    for e in prange(weights.shape[0]):
        energy[e] = _element(e, G, weights, kq, poles, stiffness, element_dofs, q, fe, ke, with_tangent,
                             _scratch())
    return energy


@njit(cache=True, nogil=True, error_model="numpy")
def _elements_serial(G, weights, kq, poles, stiffness, element_dofs, q, fe, ke, with_tangent):
    energy = np.zeros(weights.shape[0])
    scratch = _scratch()
    for e in range(weights.shape[0]):
        energy[e] = _element(e, G, weights, kq, poles, stiffness, element_dofs, q, fe, ke, with_tangent, scratch)
    return energy


PARALLEL_ELEMENTS = 400
"""Below this many elements the thread start-up costs more than it saves."""


def element_forces(G, weights, kq, poles, stiffness, element_dofs, q, fe, ke, with_tangent):
    """Element energies (E,), forces fe (E, 14) and tangents ke (E, 14, 14), in place.

    G (E, Q, 8, 14), weights (E, Q) = Gauss weight times element length [m], kq (E, Q, 3),
    poles (E, 3) in reference components, stiffness (E, 4) = (EA, GJ, EI2, EI3).
    """
    kernel = _elements_parallel if weights.shape[0] >= PARALLEL_ELEMENTS else _elements_serial
    return kernel(G, weights, kq, poles, stiffness, element_dofs, q, fe, ke, with_tangent)


@njit(cache=True, nogil=True, error_model="numpy")
def point_strains(z, k, p):
    """Strains (n, 4) = (e, rho1, rho2, rho3) and their z-gradients (n, 4, 8) at points."""
    n = z.shape[0]
    eps = np.empty((n, 4))
    jac = np.empty((n, 4, 8))
    h4 = np.zeros((4, 8, 8))
    for i in range(n):
        strain_jet(z[i], k[i], p[i], eps[i], jac[i], h4)
    return eps, jac


def section_frames(a: np.ndarray, phi: np.ndarray, pole: np.ndarray) -> np.ndarray:
    """Deformed frames (n, 3, 3), rows (i1, i2, i3) in reference components (Eq. 4).

    i1 = a/|a|; î2 = normalize(p x i1); î3 = i1 x î2; (i2, i3) = (î2, î3) turned by phi about i1.
    """
    i1 = a / np.linalg.norm(a, axis=1)[:, None]
    c2 = np.cross(pole, i1)
    c2 /= np.linalg.norm(c2, axis=1)[:, None]
    c3 = np.cross(i1, c2)
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    return np.stack([i1, c * c2 + s * c3, -s * c2 + c * c3], axis=1)


def roll_angle(a: np.ndarray, i2: np.ndarray, pole: np.ndarray) -> np.ndarray:
    """The phi (n,) that turns î2 = normalize(p x a) onto the unit vector i2 (normal to a)."""
    i1 = a / np.linalg.norm(a, axis=1)[:, None]
    c2 = np.cross(pole, i1)
    c2 /= np.linalg.norm(c2, axis=1)[:, None]
    c3 = np.cross(i1, c2)
    return np.arctan2(np.einsum("ij,ij->i", i2, c3), np.einsum("ij,ij->i", i2, c2))

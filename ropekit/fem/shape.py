"""Shape functions of the element (Eq. 14): cubic Hermite for u, v, w, linear for phi.

Element unknowns q_e (14,) = node 0 (u, v, w, u', v', w', phi), node 1 (same), with u, v, w the
displacement COMPONENTS along the local reference frame (ix, iy, iz)(s) and primes d/ds.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def hermite(xi: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Hermite cubics and their s-derivatives 0..3 at xi in [0, 1]: (4, n, 4) for element
    lengths `length` (n,) [m]; last axis = (f0, f0', f1, f1') coefficients."""
    xi = np.asarray(xi, dtype=float)
    l = np.broadcast_to(np.asarray(length, dtype=float), xi.shape)
    x2, x3 = xi * xi, xi * xi * xi
    n0 = np.stack([1 - 3 * x2 + 2 * x3, l * (xi - 2 * x2 + x3), 3 * x2 - 2 * x3, l * (x3 - x2)], -1)
    n1 = np.stack([(-6 * xi + 6 * x2) / l, 1 - 4 * xi + 3 * x2, (6 * xi - 6 * x2) / l, 3 * x2 - 2 * xi], -1)
    n2 = np.stack([(-6 + 12 * xi) / l**2, (-4 + 6 * xi) / l, (6 - 12 * xi) / l**2, (6 * xi - 2) / l], -1)
    n3 = np.stack([12 / l**3 + 0 * xi, 6 / l**2 + 0 * xi, -12 / l**3 + 0 * xi, 6 / l**2 + 0 * xi], -1)
    return np.stack([n0, n1, n2, n3])


def skew(v: np.ndarray) -> np.ndarray:
    """(n, 3) -> (n, 3, 3) with skew(v) @ x = v x x."""
    z = np.zeros(v.shape[:-1])
    return np.stack(
        [np.stack([z, -v[..., 2], v[..., 1]], -1),
         np.stack([v[..., 2], z, -v[..., 0]], -1),
         np.stack([-v[..., 1], v[..., 0], z], -1)], -2,
    )


def displacement_operators(xi: np.ndarray, length: np.ndarray) -> np.ndarray:
    """(4, n, 3, 14): d^j/ds^j of the displacement components (u, v, w) = H_j q_e, j = 0..3."""
    n = hermite(xi, length)
    out = np.zeros((4, len(xi), 3, 14))
    for c in range(3):
        for j, col in enumerate((c, 3 + c, 7 + c, 10 + c)):
            out[:, :, c, col] = n[..., j]
    return out


def point_operator(xi: np.ndarray, length: np.ndarray, k: np.ndarray, dk: np.ndarray):
    """The linear map z = G q_e + g0 at points of elements (DESIGN.md, section 2).

    z = (a1, a2, a3, a1', a2', a3', phi, phi') with a = e1 + d' + k x d (Eq. 3) and
    a' = d'' + k' x d + k x d'. Returns G (n, 8, 14) and H0 (n, 3, 14) (d = H0 q_e).
    """
    h = displacement_operators(xi, length)
    kx, dkx = skew(k), skew(dk)
    g = np.zeros((len(xi), 8, 14))
    g[:, 0:3] = h[1] + kx @ h[0]
    g[:, 3:6] = h[2] + dkx @ h[0] + kx @ h[1]
    g[:, 6, 6], g[:, 6, 13] = 1.0 - xi, xi
    g[:, 7, 6], g[:, 7, 13] = -1.0 / length, 1.0 / length
    return g, h[0]


G0 = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
"""The constant part g0 of z = G q_e + g0: the undeformed tangent a = e1."""


@lru_cache(maxsize=16)
def gauss(order: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [0, 1] (read-only: shared by every caller)."""
    x, w = np.polynomial.legendre.leggauss(order)
    points, weights = 0.5 * (x + 1.0), 0.5 * w
    points.setflags(write=False)
    weights.setflags(write=False)
    return points, weights

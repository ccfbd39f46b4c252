"""Signal analysis of sampled histories: exponential fits by the matrix pencil method, peaks.

Nothing here calls ropekit. A linear system integrated with a constant step gives a history
that is exactly a sum of (damped) complex exponentials z_k^n of the step index n, so the matrix
pencil method (Hua & Sarkar 1990) recovers z_k to round-off from a short record, with no
spectral-leakage bias.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lstsq, svd


def matrix_pencil(samples, order: int, pencil: int | None = None):
    """Roots z_k (order,) and complex amplitudes c_k of samples[n] ~ sum_k c_k z_k^n.

    `order` is the number of exponentials kept (twice the number of real modes); `pencil` the
    pencil parameter (default a third of the record, within the method's optimal range).
    """
    y = np.asarray(samples, dtype=float)
    n = len(y)
    lp = pencil or n // 3
    hankel = np.lib.stride_tricks.sliding_window_view(y, lp + 1)  # (n - lp, lp + 1)
    _, _, vh = svd(hankel, full_matrices=False)
    v = vh[:order].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])
    vander = z[None, :] ** np.arange(n)[:, None]
    c = lstsq(vander, y.astype(complex))[0]
    return z, c


def modes(samples, dt: float, order: int, threshold: float = 1e-6):
    """The oscillatory components of a history sampled every dt: (frequencies [rad/s],
    decay rates sigma [1/s] with |z| = exp(-sigma dt), amplitudes), sorted by frequency; pairs
    of conjugate roots are merged and components below `threshold` times the largest amplitude
    dropped."""
    z, c = matrix_pencil(samples, order)
    keep = z.imag > 0
    z, c = z[keep], 2.0 * np.abs(c[keep])
    keep = c >= threshold * c.max()
    z, c = z[keep], c[keep]
    omega = np.angle(z) / dt
    order_ = np.argsort(omega)
    return omega[order_], -np.log(np.abs(z[order_])) / dt, c[order_]


def peaks(samples, dt: float):
    """Times and values of the local maxima of a sampled history, refined by the parabola
    through each maximum and its two neighbours."""
    y = np.asarray(samples, dtype=float)
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:])) + 1
    a, b, c = y[i - 1], y[i], y[i + 1]
    denom = a - 2.0 * b + c
    shift = 0.5 * (a - c) / denom
    return (i + shift) * dt, b - 0.25 * (a - c) * shift

"""Knot type of a closed polygon from one of its projections, independent of ropekit.

The knot determinant |Delta(-1)| (the Alexander polynomial at -1) from Fox's colouring
matrix (Livingston, Knot Theory, 1993, ch. 3; Lickorish, An Introduction to Knot Theory,
1997, ch. 6): project the polygon onto a plane, find its crossings, cut the diagram into arcs
at the under-passes, and write for each crossing 2 x_over - x_in - x_out = 0. Any minor of
that matrix with one row and one column struck out has |det| = the knot determinant: 1 for
the unknot, 3 for the trefoil (the overhand knot closed), 5 for the figure-eight. It is a knot
invariant, so a rope that passed through itself would show it.
"""

from __future__ import annotations

import numpy as np


def _crossings(xy: np.ndarray, height: np.ndarray):
    """Crossings of the closed 2D polygon xy (n, 2): (position along the curve of the strand
    below, position of the strand above), positions as edge index + fraction."""
    n = len(xy)
    a, b = xy, np.roll(xy, -1, axis=0)
    za, zb = height, np.roll(height, -1)
    out = []
    for i in range(n):
        j = np.arange(i + 2, n if i > 0 else n - 1)  # edges that share no vertex with edge i
        if j.size == 0:
            continue
        d1, d2 = b[i] - a[i], b[j] - a[j]
        den = d1[0] * d2[:, 1] - d1[1] * d2[:, 0]
        r = a[j] - a[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (r[:, 0] * d2[:, 1] - r[:, 1] * d2[:, 0]) / den
            u = (r[:, 0] * d1[1] - r[:, 1] * d1[0]) / den
        hit = (np.abs(den) > 1e-300) & (s > 0) & (s < 1) & (u > 0) & (u < 1)
        for k in np.flatnonzero(hit):
            zi = za[i] + s[k] * (zb[i] - za[i])
            zj = za[j[k]] + u[k] * (zb[j[k]] - za[j[k]])
            pi, pj = i + s[k], j[k] + u[k]
            out.append((pi, pj) if zi < zj else (pj, pi))
    return out


def crossings(points: np.ndarray, seed: int = 0) -> list[tuple[float, float]]:
    """The crossings of the closed polygon through `points` (n, 3) seen from a random direction
    (fixed seed, so that no two crossings or vertices coincide): (position of the strand below,
    position of the strand above), positions as edge index + fraction (edge n - 1 closes it)."""
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    p = np.asarray(points, dtype=float) @ q
    return _crossings(p[:, :2], p[:, 2])


def knot_determinant(points: np.ndarray, seed: int = 0) -> int:
    """|Delta(-1)| of the closed polygon through `points` (n, 3), the last joined to the first,
    seen from a random direction (fixed seed)."""
    found = crossings(points, seed)
    m = len(found)
    if m < 2:  # no crossing, or a single kink: the unknot
        return 1
    under = np.sort([c[0] for c in found])

    def arc(position: float) -> int:
        """Arcs run from one under-pass to the next; arc k starts at under[k]."""
        return int((np.searchsorted(under, position, side="right") - 1) % m)

    matrix = np.zeros((m, m))
    for row, (below, above) in enumerate(found):
        k = int(np.searchsorted(under, below))
        matrix[row, arc(above)] += 2.0
        matrix[row, (k - 1) % m] -= 1.0  # the arc that runs into the under-pass
        matrix[row, k] -= 1.0  # the arc that leaves it
    return int(round(abs(np.linalg.det(matrix[1:, 1:]))))

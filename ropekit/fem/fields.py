"""Fields along the rods from the unknowns q: positions, frames, strains, stress resultants.

Everything is evaluated from the element's own interpolation at any arc length, vectorized over
points. Stress resultants (Eq. 25c) are in the deformed frame (i1, i2, i3): F1 = EA e,
M1 = GJ (rho1 - k1), M2 = EI2 (rho2 - k2), M3 = EI3 (rho3 - k3); the shear forces follow from
moment balance (Eq. 26a, no distributed moments): (1 + e) F2 = rho2 M1 - rho1 M2 - M3',
(1 + e) F3 = M2' + rho3 M1 - rho1 M3.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .element import point_strains, section_frames
from .mesh import Points, point_z


class Fields(NamedTuple):
    s: np.ndarray  # (n,) [m]
    positions: np.ndarray  # (n, 3) [m], global
    frames: np.ndarray  # (n, 3, 3) rows i1, i2, i3, global components
    strains: np.ndarray  # (n, 4) e, rho1 - k1, rho2 - k2, rho3 - k3  [-, 1/m]
    forces: np.ndarray  # (n, 3) F1, F2, F3 [N], deformed frame
    moments: np.ndarray  # (n, 3) M1, M2, M3 [N m], deformed frame


def positions(points: Points, q: np.ndarray) -> np.ndarray:
    """Deformed centerline r = R + T0^T d at points (n, 3) [m]."""
    d = np.einsum("nij,nj->ni", points.H, q[points.dofs])
    return points.positions + np.einsum("nji,nj->ni", points.frames, d)


def frames(points: Points, q: np.ndarray, poles: np.ndarray) -> np.ndarray:
    """Deformed section frames (n, 3, 3), rows (i1, i2, i3) in global components (Eq. 4)."""
    z = point_z(points, q)
    local = section_frames(z[:, 0:3], z[:, 6], poles[points.element])
    return local @ points.frames


def fields(mesh, rod_index: int, s: np.ndarray, q: np.ndarray) -> Fields:
    """All fields of one rod at arc lengths s [m]."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    pts = mesh.rod_points(rod_index, s)
    z = point_z(pts, q)
    poles = mesh.poles[pts.element]
    eps, jac = point_strains(z, pts.curvatures, poles)
    strains = eps - np.concatenate([np.zeros((len(s), 1)), pts.curvatures], axis=1)
    stiff = mesh.stiffness[pts.element]
    resultant = stiff * strains  # (F1, M1, M2, M3)
    # M' = stiffness * J dz/ds; z is smooth inside an element, so a central difference in xi
    # (one-sided at element ends) gives dz/ds to round-off level for the cubic interpolation
    delta = 1e-4
    lo, hi = np.clip(pts.xi - delta, 0, 1), np.clip(pts.xi + delta, 0, 1)
    z_lo = point_z(mesh.points(pts.element, lo), q)
    z_hi = point_z(mesh.points(pts.element, hi), q)
    dz = (z_hi - z_lo) / ((hi - lo) * mesh.element_length[pts.element])[:, None]
    rate = stiff * np.einsum("nij,nj->ni", jac, dz)  # d/ds of (F1, M1, M2, M3)
    rho = eps[:, 1:4]
    m1, m2, m3 = resultant[:, 1], resultant[:, 2], resultant[:, 3]
    stretch = 1.0 + eps[:, 0]
    f2 = (rho[:, 1] * m1 - rho[:, 0] * m2 - rate[:, 3]) / stretch
    f3 = (rate[:, 2] + rho[:, 2] * m1 - rho[:, 0] * m3) / stretch
    return Fields(
        s,
        positions(pts, q),
        section_frames(z[:, 0:3], z[:, 6], poles) @ pts.frames,
        strains,
        np.stack([resultant[:, 0], f2, f3], axis=1),
        resultant[:, 1:4],
    )

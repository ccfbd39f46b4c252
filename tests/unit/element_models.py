"""Small rods on every kind of reference centerline, random states and central differences:
what the element and chart derivative tests share."""

from __future__ import annotations

import numpy as np

import ropekit as rk

MATERIAL = rk.Material.from_moduli(1e7, poisson_ratio=0.3, density=0.0)
SECTION = rk.rectangle(0.02, 0.01)

CENTERLINES = {
    "line": rk.Line([0.2, -0.1, 0.3], [1.2, 0.5, 0.1], up=[0.0, 0.0, 1.0]),
    "arc": rk.Arc([0, 0, 0], [1, 0, 0], [0, 0, 1], 1.0, np.pi / 2),
    "helix": rk.Helix([0, 0, 0], [0, 0, 1], 0.5, 0.4, 1.0),
    "ring": rk.Circle([0, 0, 0], 1.0, [0, 0, 1], [1, 0, 0]),
}


def model_on(name: str, loads=(), elements: int = 5) -> rk.Model:
    """One rod "r" on the centerline `name`, free, with `loads`."""
    return rk.Model([rk.Rod("r", CENTERLINES[name], SECTION, MATERIAL, elements)], [], list(loads))


def random_state(model, seed: int, amplitude: float = 0.15) -> np.ndarray:
    return amplitude * np.random.default_rng(seed).standard_normal(model.mesh.dof_count)


def central_jacobian(fun, q: np.ndarray, h: float) -> np.ndarray:
    """d fun / dq by central differences of step h, column by column."""
    cols = []
    for j in range(len(q)):
        e = np.zeros(len(q))
        e[j] = h
        cols.append((fun(q + e) - fun(q - e)) / (2.0 * h))
    return np.stack(cols, axis=1)

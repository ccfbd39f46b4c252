"""Prescribed states of small rods for the bake unit tests: nodal unknowns set directly, no solve."""

from __future__ import annotations

import numpy as np

import ropekit as rk


def straight_state_trajectory(frames: int = 5, elements: int = 6) -> rk.Trajectory:
    """A rod along x (reference frame = global axes) moved through prescribed, smoothly varying
    nodal unknowns: a sideways wave, stretch and a growing twist. No solve."""
    mat = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
    rod = rk.Rod("rope", rk.Line([0, 0, 0], [1.0, 0, 0], up=[0, 0, 1]), rk.ellipse(0.03, 0.02), mat, elements)
    model = rk.Model([rod])
    s = rod.node_s
    t = np.linspace(0.0, 1.0, frames)[:, None]
    q = np.zeros((frames, rod.node_count, 7))
    q[..., 0] = 0.05 * s * t  # u: 5 % stretch at t = 1
    q[..., 3] = 0.05 * t
    q[..., 1] = 0.2 * t * np.sin(2 * s)  # v, dv
    q[..., 4] = 0.4 * t * np.cos(2 * s)
    q[..., 2] = 0.1 * t * s**2  # w, dw
    q[..., 5] = 0.2 * t * s
    q[..., 6] = 2.0 * t * s  # phi: 2 rad of twist at t = 1
    return rk.Trajectory(model, t[:, 0], q.reshape(frames, -1))


def ring_state_trajectory(frames: int = 3, elements: int = 12) -> rk.Trajectory:
    """A closed ring (curved reference) in the x-y plane, wobbling out of plane and twisting."""
    mat = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
    rod = rk.Rod("ring", rk.Circle([0, 0, 0], 0.5, normal=[0, 0, 1], start_direction=[1, 0, 0]), rk.circle(0.02),
                 mat, elements)
    model = rk.Model([rod])
    theta = rod.node_s / 0.5
    t = np.linspace(0.0, 1.0, frames)[:, None]
    q = np.zeros((frames, rod.node_count, 7))
    q[..., 2] = 0.05 * t * np.sin(2 * theta)  # w along the ring's normal iz, dw = dw/ds
    q[..., 5] = 0.05 * t * 2 * np.cos(2 * theta) / 0.5
    q[..., 6] = 0.3 * t * np.cos(theta)  # phi
    return rk.Trajectory(model, t[:, 0], q.reshape(frames, -1))

"""A rope moving in a known way, for the benchmarks that only read trajectories (bake, preview)."""

from __future__ import annotations

import numpy as np

import ropekit as rk


def moving_rope(frames: int, nodes: int, fps: float = 60.0) -> rk.Trajectory:
    """A 1 m rope along x whose nodes follow a travelling helical wave (amplitude 5 cm, 8 rad/m,
    0.37 Hz) with 1.5 % stretch and a twist of up to 3 rad/m at 0.23 Hz."""
    material = rk.Material.from_moduli(20e6, poisson_ratio=0.45, density=1200.0)
    rod = rk.Rod("rope", rk.Line([0, 0, 0], [1.0, 0, 0], up=[0, 0, 1]), rk.circle(0.01), material, nodes - 1)
    s = rod.node_s[None, :]
    t = (np.arange(frames) / fps)[:, None]
    phase = 8.0 * s - 2 * np.pi * 0.37 * t
    q = np.zeros((frames, nodes, 7))
    q[..., 0], q[..., 3] = 0.015 * s + 0 * t, 0.015
    q[..., 1], q[..., 4] = 0.05 * np.sin(phase), 0.4 * np.cos(phase)
    q[..., 2], q[..., 5] = 0.05 * np.cos(phase), -0.4 * np.sin(phase)
    q[..., 6] = 3.0 * s * np.sin(2 * np.pi * 0.23 * t)
    return rk.Trajectory(rk.Model([rod]), t[:, 0], q.reshape(frames, -1), load_factor=np.ones(frames),
                         qdot=np.zeros((frames, 7 * nodes)))

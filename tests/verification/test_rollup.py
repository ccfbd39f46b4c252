"""Roll-up of a straight cantilever by an end moment into arcs and a full circle."""

from __future__ import annotations

import math

import numpy as np
import pytest
from convergence import fitted_rate, print_table
from rigid_states import sample_frames, sample_positions

import ropekit as rk

L = 1.0
E = 1e7
SECTION = rk.rectangle(0.01, 0.01)
EI3 = E * SECTION.i3
SETTINGS = rk.StaticSettings(load_steps=8)


def _solve(elements, turn, follower=False):
    """Cantilever along x (up z) with an end moment about global z = the section's iz giving
    the end rotation `turn` = M L / EI3; returns (model, q)."""
    moment = turn * EI3 / L
    model = rk.Model(
        [rk.Rod("r", rk.Line([0, 0, 0], [L, 0, 0], up=[0, 0, 1]), SECTION,
                rk.Material.from_moduli(E, poisson_ratio=0.3), elements)],
        [rk.Clamp("r", "start")],
        [rk.PointMoment("r", "end", [0.0, 0.0, moment], follower=follower)],
    )
    result = rk.solve_static(model, SETTINGS)
    return model, result.q[-1]


def _arc(s, turn):
    """Closed form: constant curvature kappa = M / EI3 = turn / L (pure bending, no axial
    force, so no stretch): x = sin(kappa s)/kappa, y = (1 - cos(kappa s))/kappa, z = 0, and the
    section turned by kappa s about z."""
    kappa = turn / L
    return np.stack([np.sin(kappa * s) / kappa, (1 - np.cos(kappa * s)) / kappa, 0 * s], axis=1)


@pytest.mark.parametrize("turn, follower", [(0.5 * math.pi, False), (math.pi, False), (1.5 * math.pi, False),
                                            (2.0 * math.pi, False), (2.0 * math.pi, True)])
def test_rollup_follows_the_exact_arc(turn, follower):
    """An end moment M about the section's z axis bends the cantilever into the exact arc
    x = (L/t) sin(t s/L), y = (L/t)(1 - cos(t s/L)), t = M L / EI; M = 2 pi EI/L closes it into a
    full circle (the tip returns to the clamp with its tangent along +x). In this planar
    motion the section's z axis stays the global z, so a follower moment acts the same.

    SOURCE: closed form (Euler-Bernoulli pure bending: the moment is constant along the rod,
    so the curvature is M/EI everywhere; the axial force is zero, so e = 0).
    TOLERANCE (20 elements): positions along the whole rod (4 points per element) within
    1e-4 L, an accuracy goal of 0.01% of L for the full circle (the hardest case: each element
    turns by 2 pi/20). Frames within 1e-3: the tangent is the derivative of a cubic, and even
    the cubic Hermite interpolant of the exact circle has a tangent error up to
    h^3 kappa^3 / (72 sqrt 3) = 2.5e-4 at t = 2 pi, so 1e-3 is four times that bound.
    The rates are checked separately.
    """
    model, q = _solve(20, turn, follower)
    s = np.linspace(0.0, L, 81)
    r = sample_positions(model, q, s)
    err = np.abs(r - _arc(s, turn)).max() / L
    kappa = turn / L
    c, sn = np.cos(kappa * s), np.sin(kappa * s)
    expected_frames = np.stack([np.stack([c, sn, 0 * s], 1), np.stack([-sn, c, 0 * s], 1),
                                np.tile([0.0, 0.0, 1.0], (len(s), 1))], axis=1)
    frame_err = np.abs(sample_frames(model, q, s) - expected_frames).max()
    print(f"\nroll-up t = {turn / math.pi:.2f} pi (follower={follower}), 20 elements: "
          f"max position error {err:.2e} L, "
          f"max frame error {frame_err:.2e}, tip {r[-1]}")
    assert err < 1e-4
    assert frame_err < 1e-3


def test_rollup_converges_at_the_rates_of_cubic_elements():
    """Full-circle roll-up (t = 2 pi) against elements 5..80: tip position error, and the
    largest frame error along the rod (8 points per element).

    SOURCE: closed form, the tip of the full circle is back at the clamp (0, 0, 0) and the
    frame at s is turned by 2 pi s / L about z.
    TOLERANCE: fitted log-log rates over 10..80 elements at least 4 - 0.3 for the tip (cubic
    Hermite displacements; the design notes' prototype measured h^4) and 3 - 0.3 for the
    frames (the tangent inside an element is the derivative of a cubic); 5 elements are
    printed but left out of the fits (each element turns by 72 degrees, pre-asymptotic).
    """
    elements = [5, 10, 20, 40, 80]
    tip, frame = [], []
    for n in elements:
        model, q = _solve(n, 2.0 * math.pi)
        tip.append(np.linalg.norm(sample_positions(model, q, [L])[0]) / L)
        s = np.linspace(0.0, L, 8 * n + 1)
        c, sn = np.cos(2 * math.pi * s / L), np.sin(2 * math.pi * s / L)
        exact = np.stack([np.stack([c, sn, 0 * s], 1), np.stack([-sn, c, 0 * s], 1)], axis=1)
        frame.append(np.abs(sample_frames(model, q, s)[:, 0:2] - exact).max())
    print_table("roll-up to a full circle", elements, {"tip error/L": tip, "frame error": frame})
    tip_rate, frame_rate = fitted_rate(elements[1:], tip[1:]), fitted_rate(elements[1:], frame[1:])
    print(f"fitted rates over 10..80 elements: tip {tip_rate:.2f}, frames {frame_rate:.2f}")
    assert tip_rate >= 4.0 - 0.3
    assert frame_rate >= 3.0 - 0.3

"""Second-order accuracy in time of Newmark and generalized-alpha on a nonlinear swing."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from convergence import fitted_rate, local_rates
from dynamics_models import ROPE_LENGTH, pendulum_rope
from rigid_states import sample_positions

import ropekit as rk

DURATION = 0.5  # s: the rope falls from horizontal to 5 degrees short of vertical
STEPS = [100, 200, 400]
REFERENCE_STEPS = 3200
STATIONS = [0.5 * ROPE_LENGTH, ROPE_LENGTH]


def _positions(integrator: str, steps: int, rho_inf: float = 1.0) -> np.ndarray:
    model = pendulum_rope(10)
    settings = rk.DynamicSettings(duration=DURATION, dt=DURATION / steps, fps=1.0 / DURATION, adaptive=False,
                                  integrator=integrator, rho_inf=rho_inf, residual_tolerance=1e-10)
    traj = rk.solve_dynamic(model, settings)
    assert len(traj.steps) == steps  # constant steps, none cut back
    assert traj.time[-1] == DURATION
    return sample_positions(model, traj.q[-1], STATIONS)


@functools.lru_cache(maxsize=1)
def _reference() -> np.ndarray:
    return _positions("newmark", REFERENCE_STEPS)


@pytest.mark.parametrize("integrator, rho_inf", [("newmark", 1.0), ("generalized_alpha", 0.5)])
def test_halving_the_step_quarters_the_error(integrator, rho_inf):
    """The pinned soft rope (10 elements) released horizontally under gravity, 0.5 s of a large,
    nonlinear swing (the tip falls 1 m and the rope bends and stretches), with constant steps
    T/100, T/200, T/400; error = |r - r_ref| at mid-length and tip at t = T.

    SOURCE: independent computation: a fine-step solution (Newmark, T/3200, 8x finer than the
    finest step tested) of the same semi-discrete model, the limit both integrators converge to
    (generalized-alpha with Chung & Hulbert's parameters is second-order accurate for every
    rho_inf, Chung & Hulbert 1993). Its own error is ~1/64 of the finest tested one.
    TOLERANCE: the least-squares log-log rate over the three steps in [2 - 0.3, 2 + 0.5]: the
    reference's error lifts the observed rate by up to ~0.05, and the upper bound would catch an
    error that is accidentally small at one step.
    """
    reference = _reference()
    errors = [float(np.linalg.norm(_positions(integrator, n, rho_inf) - reference)) for n in STEPS]
    label = integrator if integrator == "newmark" else f"{integrator}, rho_inf = {rho_inf}"
    rate = fitted_rate(STEPS, errors)
    local = local_rates(STEPS, errors)
    print(f"\nswinging rope, {label}: error at t = {DURATION} s against the T/{REFERENCE_STEPS} reference")
    print(f"{'steps':>7}{'dt [s]':>11}{'|r - r_ref| [m]':>18}{'rate':>7}")
    for i, n in enumerate(STEPS):
        print(f"{n:>7d}{DURATION / n:>11.2e}{errors[i]:>18.3e}" + (f"{local[i - 1]:>7.2f}" if i else ""))
    print(f"{'fitted':>36}{rate:>7.2f}")
    assert 2.0 - 0.3 <= rate <= 2.0 + 0.5, f"observed rate {rate:.2f}"
    assert np.all(np.diff(errors) < 0)

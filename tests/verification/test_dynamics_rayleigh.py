"""Rayleigh damping: the coefficients of Damping.from_ratios, and the decay of a damped free
vibration of the first mode."""

from __future__ import annotations

import numpy as np
import pytest
from dynamics_models import (
    EI,
    LENGTH,
    MASS_PER_LENGTH,
    LinearModes,
    cantilever,
    consistent_state,
    fixed_step_solver,
    tip_dof,
)
from references import (
    alpha_method_amplification,
    cantilever_roots,
    principal_roots,
    rayleigh_coefficients,
)
from signals import modes, peaks

import ropekit as rk

EB = cantilever_roots(3) ** 2 * np.sqrt(EI / (MASS_PER_LENGTH * LENGTH**4))  # rad/s
RATIOS = (0.02, 0.05)


@pytest.mark.parametrize("ratios, frequencies", [
    (RATIOS, (EB[0] / (2 * np.pi), EB[2] / (2 * np.pi))),
    ((0.01, 0.01), (1.0, 10.0)),
    ((0.05, 0.03), (0.5, 2.0)),
])
def test_from_ratios_gives_the_requested_ratios(ratios, frequencies):
    """Damping.from_ratios(ratios, frequencies) returns the Rayleigh alpha, beta whose modal
    damping ratio zeta(w) = alpha / (2 w) + beta w / 2 equals the requested ratio at both
    frequencies.

    SOURCE: closed form: the 2x2 system solved symbolically, beta = 2 (z2 w2 - z1 w1) /
    (w2^2 - w1^2), alpha = 2 w1 w2 (z1 w2 - z2 w1) / (w2^2 - w1^2), w = 2 pi f
    (references.rayleigh_coefficients), and zeta evaluated from its definition.
    TOLERANCE: 1e-12 relative (a 2x2 solve of O(1) numbers).
    """
    damping = rk.Damping.from_ratios(ratios, frequencies)
    w = 2.0 * np.pi * np.asarray(frequencies)
    alpha, beta = rayleigh_coefficients(ratios, w)
    zeta = damping.alpha / (2.0 * w) + damping.beta * w / 2.0
    print(f"\nratios {ratios} at {np.round(frequencies, 4)} Hz: alpha = {damping.alpha:.6e} 1/s "
          f"(closed form {alpha:.6e}), beta = {damping.beta:.6e} s (closed form {beta:.6e}); "
          f"zeta = {zeta}")
    np.testing.assert_allclose([damping.alpha, damping.beta], [alpha, beta], rtol=1e-12, atol=1e-300)
    np.testing.assert_allclose(zeta, ratios, rtol=1e-12)


def test_from_ratios_refuses_a_negative_coefficient():
    """Ratios 5% at 0.5 Hz and 0.2% at 2 Hz need beta < 0 (closed form: beta = 2 (0.002 * 4 pi
    - 0.05 pi) / (15 pi^2) < 0), which would make C indefinite: Damping.from_ratios refuses them.

    SOURCE: closed form (references.rayleigh_coefficients). TOLERANCE: exact (an error is raised).
    """
    alpha, beta = rayleigh_coefficients((0.05, 0.002), 2.0 * np.pi * np.array([0.5, 2.0]))
    assert beta < 0 < alpha
    with pytest.raises(rk.ModelError, match="negative Rayleigh coefficient"):
        rk.Damping.from_ratios((0.05, 0.002), (0.5, 2.0))


def test_damped_first_mode_decays_at_the_predicted_log_decrement():
    """The steel cantilever (12 elements) with Rayleigh damping of 2% at f1 and 5% at f3
    (Euler-Bernoulli frequencies) starts from rest in its first bending mode (the undamped mode
    of the linearization, 1e-5 m at the tip; Rayleigh damping is classical, so the mode stays
    uncoupled) and vibrates freely for 5 periods, Newmark, dt = 1 ms (omega_1 dt = 0.052).

    SOURCE: closed form: a mode with damping ratio zeta = alpha / (2 w1) + beta w1 / 2 decays with
    the logarithmic decrement delta = ln(x_i / x_{i+1}) = 2 pi zeta / sqrt(1 - zeta^2) between
    successive peaks (w1 from the model's own linearization, 4e-7 from Euler-Bernoulli); and
    the decay per step of Newmark's amplification matrix for the damped oscillator with that
    zeta (built from the scheme's defining equations, references.alpha_method_amplification).
    TOLERANCE: the decrement of the tip's successive peaks (parabola-refined) within 2% of delta
    ("within a few percent"; the integrator's damping error is O((w dt)^2) ~ 3e-3 here), and the
    decay rate of a matrix-pencil fit of the tip history within 0.1% of the amplification
    matrix's (the same discrete algorithm; nonlinearity and Newton tolerance ~1e-6).
    """
    damping = rk.Damping.from_ratios(RATIOS, (EB[0] / (2 * np.pi), EB[2] / (2 * np.pi)))
    model = cantilever(12, damping=damping)
    dt = 1e-3
    solver = fixed_step_solver(model, dt)
    modal = LinearModes(model, solver)
    first = modal.in_plane(model)[0]
    w1 = modal.omega[first]
    tip = tip_dof(model)
    state = consistent_state(solver, 1e-5 / modal.shapes[tip, first] * modal.shapes[:, first])
    periods = 5
    steps = round(periods * 2.0 * np.pi / (w1 * dt))
    history = [state.q[tip]]
    for _ in range(steps):
        state, _ = solver.step(state, dt)
        history.append(state.q[tip])
    history = np.array(history)

    zeta = damping.alpha / (2.0 * w1) + damping.beta * w1 / 2.0
    delta = 2.0 * np.pi * zeta / np.sqrt(1.0 - zeta**2)
    _, values = peaks(history, dt)
    decrements = np.log(values[:-1] / values[1:])
    measured = float(np.mean(decrements))
    # pencil fit and the discrete algorithm's decay per step
    omega, sigma, _ = modes(history, dt, order=2)
    radius = principal_roots(alpha_method_amplification(w1 * dt, 0.0, 0.0, 0.25, 0.5, zeta=zeta))[0]
    print(f"\ndamped first mode: zeta(w1) = {zeta:.6f} (requested {RATIOS[0]}), predicted log decrement "
          f"{delta:.5f}; measured from {len(values)} peaks: {measured:.5f} (rel err {measured / delta - 1:+.2e}), "
          f"per cycle {np.array2string(decrements, precision=5)}")
    print(f"  decay per step: fitted {np.exp(-sigma[0] * dt):.9f}, Newmark closed form {radius:.9f}; "
          f"fitted frequency {omega[0]:.4f} rad/s (w1 {w1:.4f})")
    assert abs(zeta - RATIOS[0]) < 1e-6
    assert len(values) >= periods - 1
    assert abs(measured - delta) <= 0.02 * delta
    assert abs(sigma[0] * dt + np.log(radius)) <= 1e-3 * abs(np.log(radius))

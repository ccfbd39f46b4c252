"""Algorithmic damping of generalized-alpha (rho_inf = 0) against Chung & Hulbert's amplification
matrix: a high mode is annihilated in a few steps while the first mode keeps its amplitude."""

from __future__ import annotations

import numpy as np
import pytest
from dynamics_models import LinearModes, cantilever, consistent_state, fixed_step_solver
from references import (
    alpha_method_amplification,
    generalized_alpha_parameters,
    principal_roots,
)
from signals import modes

DT = 1e-3  # s: omega_1 dt = 0.052
HIGH = 50.0  # target omega dt of the high mode
AMPLITUDE = 1e-5  # m, tip deflection of the first mode
HIGH_RATIO = 1e-3  # modal amplitude of the high mode relative to the first


def _run(integrator: str, rho_inf: float):
    """Modal histories (steps + 1, 2) of the first and the high bending mode, scaled by their
    initial values, the two modes' omega dt, and the number of steps per period of mode 1."""
    model = cantilever(12)
    solver = fixed_step_solver(model, DT, integrator=integrator, rho_inf=rho_inf)
    modal = LinearModes(model, solver)
    bending = modal.in_plane(model)
    first = bending[0]
    high = bending[np.argmin(np.abs(modal.omega[bending] * DT - HIGH))]
    tip = model.mesh.node_dofs(0, model.rods[0].node_count - 1)[2]
    scale = AMPLITUDE / abs(modal.shapes[tip, first])
    q0 = scale * (modal.shapes[:, first] + HIGH_RATIO * modal.shapes[:, high])
    state = consistent_state(solver, q0)
    period = round(2.0 * np.pi / (modal.omega[first] * DT))
    history = [modal.coordinates(state.q, [first, high])]
    for _ in range(period):
        state, _ = solver.step(state, DT)
        history.append(modal.coordinates(state.q, [first, high]))
    history = np.array(history) / history[0]
    return history, modal.omega[[first, high]] * DT, period


def _closed_form(omega_dt: float, steps: int, coefficients) -> np.ndarray:
    """x_n / x_0 of the oscillator started at (x0, 0, -w^2 x0), by powers of the amplification
    matrix (references.alpha_method_amplification)."""
    amp = alpha_method_amplification(omega_dt, *coefficients)
    x = np.array([1.0, 0.0, -omega_dt**2])
    out = [x[0]]
    for _ in range(steps):
        x = amp @ x
        out.append(x[0])
    return np.array(out)


@pytest.mark.parametrize("integrator", ["generalized_alpha", "newmark"])
def test_high_mode_annihilated_low_mode_kept(integrator):
    """The steel cantilever (12 elements) starts from rest in a mix of its first bending mode
    (omega dt = 0.052) and the bending mode nearest omega dt = 50 (0.1% of its modal amplitude),
    both of the linearization at q = 0 (scipy eigh of the reduced K, M); modal coordinates
    eta_j = phi_j^T M q are followed for one period of mode 1 (120 steps of 1 ms).

    SOURCE: closed form: for a linear system each mode evolves as the single-degree-of-freedom
    oscillator under the same algorithm, (x, dt v, dt^2 a)_{n+1} = A(omega dt) (x, dt v,
    dt^2 a)_n, with A the amplification matrix of Chung & Hulbert 1993 (section 3, built in
    references.py from the three defining equations and their rho_inf parameters). For
    rho_inf = 0 its spectral radius tends to 0 as omega dt -> infinity (0.080 at omega dt = 48)
    and is 1 - 4e-6 per step at omega dt = 0.052; Newmark (alpha_m = alpha_f = 0) has radius 1.
    TOLERANCE: (1) each modal history within 1e-6 (of its initial value) of the closed form:
    the nonlinear coupling at 1e-5 L and the Newton tolerance are ~1e-9; (2) generalized-alpha,
    rho_inf = 0: the high mode below 1% of its initial amplitude from the third step on (more
    than 99% removed; started with its consistent acceleration, the closed form gives 8.7e-4
    after one step, 0.50 after two, and at most 8.7e-4 from the third), mode 1 losing less than
    1% per period
    (measured by a matrix-pencil fit of its history; the closed form loss is 4.5e-4) and that
    loss within 2% of the closed form's; (3) Newmark: mode 1 loses less than 1e-6 per period and
    the high mode (aliased to a slow beat) returns to more than 99% of its amplitude.
    """
    rho_inf = 0.0
    history, omega_dt, period = _run(integrator, rho_inf)
    coefficients = generalized_alpha_parameters(rho_inf) if integrator == "generalized_alpha" else (0.0, 0.0, 0.25, 0.5)
    predicted = np.stack([_closed_form(w, period, coefficients) for w in omega_dt], axis=1)
    deviation = np.abs(history - predicted).max(axis=0)

    omega, decay, _ = modes(history[:, 0], DT, order=2)
    loss = 1.0 - np.exp(-decay[0] * 2.0 * np.pi / omega[0])
    radius = principal_roots(alpha_method_amplification(omega_dt[0], *coefficients))[0]
    loss_closed = 1.0 - radius ** (2.0 * np.pi / (omega[0] * DT))
    print(f"\n{integrator}{', rho_inf = 0' if integrator != 'newmark' else ''}: omega dt = {omega_dt[0]:.4f} "
          f"(mode 1), {omega_dt[1]:.2f} (high mode)")
    print(f"  high mode |eta_n / eta_0|, n = 1..5: {np.array2string(np.abs(history[1:6, 1]), precision=2)} "
          f"(closed form {np.array2string(np.abs(predicted[1:6, 1]), precision=2)})")
    print(f"  mode 1 amplitude loss per period: {loss:.3e} (closed form {loss_closed:.3e})")
    print(f"  max deviation from the closed-form histories: mode 1 {deviation[0]:.1e}, high mode {deviation[1]:.1e}")
    assert omega_dt[1] > 40.0
    assert np.all(deviation < 1e-6)
    if integrator == "generalized_alpha":
        assert np.abs(history[3:, 1]).max() < 1e-2
        assert loss < 1e-2
        assert abs(loss - loss_closed) <= 2e-2 * loss_closed
    else:
        assert abs(loss) < 1e-6 and abs(loss_closed) < 1e-12
        # the high mode aliases to a slow beat cos(n (pi - 0.08)) at unit amplitude
        assert np.abs(history[period // 2:, 1]).max() > 0.99

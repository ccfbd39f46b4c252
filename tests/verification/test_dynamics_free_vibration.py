"""Linear free vibration of a cantilever: bending frequencies against Euler-Bernoulli."""

from __future__ import annotations

import numpy as np
from dynamics_models import EI, LENGTH, MASS_PER_LENGTH, cantilever, tip_dof
from references import cantilever_roots, trapezoidal_true_frequency
from signals import modes

from ropekit.solvers.dynamic import DynamicSettings, DynamicSolver

ELEMENTS = 12
DT = 2e-4  # s; omega_3 dt = 0.18
STEPS = 800  # 0.16 s, 1.3 periods of the first mode
SPEED = 1e-3  # m/s, initial velocity along z (tip amplitude ~2e-5 m = 2e-5 L)


def test_cantilever_first_three_bending_frequencies():
    """First three bending frequencies of a steel cantilever (1 m, 20 x 10 mm, bending about the
    weak axis), measured from a small-amplitude Newmark simulation, 12 elements.

    The beam starts straight with a uniform velocity of 1 mm/s along z (start = "velocity"), which
    excites every bending mode in the x-z plane; the tip deflection is recorded at every step
    (dt = 0.2 ms, 800 steps) and its frequencies are extracted by the matrix pencil method
    (signals.modes: a constant-step linear history is exactly a sum of exponentials, so the fit
    has no leakage bias). Newmark average acceleration has no amplitude error and a known period
    elongation, tan(W dt / 2) = w dt / 2, which is inverted in closed form
    (references.trapezoidal_true_frequency) to obtain the frequencies of the semi-discrete model.
    SOURCE: closed form, Euler-Bernoulli cantilever f_n = (beta_n L)^2 sqrt(EI / (m L^4)) / (2 pi),
    beta_n L the roots of cos x cosh x = -1 (1.8751, 4.6941, 7.8548); m = rho A only, the
    element neglects bending rotary inertia (as the paper and Euler-Bernoulli do), and the axial
    and torsional motions decouple from bending at this amplitude (geometric nonlinearity shifts
    frequencies by ~(2e-5)^2).
    TOLERANCE: 0.5% for each of the three corrected frequencies, and for the raw (uncorrected)
    ones too (the period elongation of mode 3 is (w dt)^2 / 12 = 0.28%). The spatial error of 12
    cubic Hermite elements is ~1e-4 for mode 3, far below this. Conforming elements with a
    consistent mass give Rayleigh-Ritz upper bounds, so the corrected frequencies may not fall
    below the continuum ones (beyond 1e-6, the accuracy of the fit).
    """
    model = cantilever(ELEMENTS)
    solver = DynamicSolver(model, DynamicSettings(duration=1.0, dt=DT, adaptive=False, start="velocity",
                                                  initial_velocity=np.array([0.0, 0.0, SPEED])))
    state = solver.initial_state()
    tip = tip_dof(model)
    history = [state.q[tip]]
    for _ in range(STEPS):
        state, _ = solver.step(state, DT)
        history.append(state.q[tip])
    history = np.array(history)
    assert 1e-6 < np.abs(history).max() < 1e-4  # small amplitude, as intended

    # 2 exponentials per bending mode of the x-z plane (12 nodes x (w, w'))
    apparent, decay, _amplitude = modes(history, DT, order=4 * ELEMENTS)
    apparent = apparent[:3]
    corrected = trapezoidal_true_frequency(apparent, DT)
    reference = cantilever_roots(3) ** 2 * np.sqrt(EI / (MASS_PER_LENGTH * LENGTH**4))
    print("\ncantilever bending frequencies (12 elements, Newmark dt = 0.2 ms)")
    print(f"{'mode':>5}{'Euler-Bernoulli [Hz]':>22}{'raw [Hz]':>14}{'raw err':>10}{'corrected [Hz]':>16}{'err':>10}")
    for k in range(3):
        print(f"{k + 1:>5}{reference[k] / (2 * np.pi):>22.5f}{apparent[k] / (2 * np.pi):>14.5f}"
              f"{apparent[k] / reference[k] - 1:>10.2e}{corrected[k] / (2 * np.pi):>16.5f}"
              f"{corrected[k] / reference[k] - 1:>10.2e}")
    print(f"decay rates of the fitted modes [1/s]: {np.array2string(decay[:3], precision=2)} (undamped)")
    np.testing.assert_allclose(corrected, reference, rtol=5e-3)
    np.testing.assert_allclose(apparent, reference, rtol=5e-3)
    assert np.all(corrected >= reference * (1.0 - 1e-6))
    assert np.all(np.abs(decay[:3]) * STEPS * DT < 1e-3)  # Newmark: no amplitude decay

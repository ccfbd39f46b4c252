"""Newton's bookkeeping on a problem whose answer is known: q^3 + q = b elementwise, with its
exact tangent. The iterates converge quadratically; the last one is evaluated without a tangent
(nothing would use it), and a prediction that fails costs one tangent evaluation, never a wrong
answer. Where chord steps are allowed, a late iterate whose step one chord step would finish
takes it with the tangent it has."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import scipy.sparse as sp

from ropekit.constraints import Reduction
from ropekit.errors import ConvergenceError
from ropekit.solvers.newton import solve_reduced

N = 30
B = np.linspace(0.5, 3.0, N)
MAX_ITERATIONS = 20


def _solve(calls: dict, tolerance: float = 1e-11, line_search: bool = True, rates: list | None = None,
           chords: bool = False):
    """Newton from q = 0; counts the evaluations with and without a tangent in `calls`."""
    calls.update(tangent=0, residual=0)

    def residual(q):
        calls["residual"] += 1
        return q ** 3 + q - B

    def residual_and_tangent(q):
        calls["tangent"] += 1
        return q ** 3 + q - B, sp.diags(3.0 * q ** 2 + 1.0, format="csr")

    settings = SimpleNamespace(max_iterations=MAX_ITERATIONS, residual_tolerance=tolerance, increment_tolerance=0.0,
                               line_search=line_search)
    reduction = Reduction(sp.identity(N, format="csr"), np.zeros(N))
    return solve_reduced(residual_and_tangent, residual, reduction, np.zeros(N), settings,
                         lambda q: float(np.linalg.norm(B)), where="the test",
                         element_dofs=np.zeros((0, 14), dtype=np.int64), rates=rates, chords=chords)


def test_the_converged_iterate_is_evaluated_without_its_tangent():
    for line_search in (True, False):
        calls = {}
        q, info = _solve(calls, line_search=line_search)
        assert np.abs(q ** 3 + q - B).max() <= 1e-12 * np.linalg.norm(B)
        r = np.array(info["residuals"])
        # quadratic convergence over the last iterations: r_(k+1) / r_k^2 stays bounded
        assert np.all(r[-3:] / r[-4:-1] ** 2 < 1.0), r
        # one tangent per solve; the last evaluation (the converged iterate) had none
        assert calls["tangent"] == info["iterations"]
        assert calls["residual"] == 1


def test_a_failed_prediction_costs_one_tangent_and_never_a_wrong_answer():
    """A tolerance below round-off (1e-17 of the load): the quadratic model predicts convergence
    that the residual cannot reach. Each such iterate then gets its tangent, so every one of
    the max_iterations solves has one, and Newton fails with a ConvergenceError."""
    calls = {}
    with pytest.raises(ConvergenceError):
        _solve(calls, tolerance=1e-17)
    assert calls["residual"] >= 1  # predictions were made (and failed)
    assert calls["tangent"] >= MAX_ITERATIONS  # yet every solve had its point's own tangent


def test_chord_steps_finish_a_solve_that_allows_them():
    """Where the caller allows chord steps (as the dynamic solver does without contact) and
    Newton's contractions predict that one step with the current tangent meets the tolerance
    (newton.CHORD), the next iterate is evaluated without its own tangent and its step is taken
    with the current one; otherwise Newton evaluates every tangent.

    SOURCE: the exact root of q^3 + q = b (Cardano), against which both solves are checked.
    TOLERANCE: the solver's own, 1e-9 of |b| (the sixth iterate's predicted residual is below
    it by more than CHORD, and above CONFIDENT's share of it): the root's error is at most the
    residual, as dr/dq = 3 q^2 + 1 >= 1. The chord solve may take one more iteration than the
    Newton one (a chord step that falls short)."""
    calls = {}
    q_newton, newton = _solve(calls, tolerance=1e-9, rates=[])
    assert calls["tangent"] == newton["iterations"]  # Newton throughout
    q_chord, chord = _solve(calls, tolerance=1e-9, rates=[], chords=True)
    exact = np.cbrt(B / 2 + np.sqrt(B ** 2 / 4 + 1 / 27)) + np.cbrt(B / 2 - np.sqrt(B ** 2 / 4 + 1 / 27))
    for q in (q_newton, q_chord):
        assert np.abs(q - exact).max() <= 1e-9 * np.linalg.norm(B)
    assert calls["tangent"] < chord["iterations"]  # some steps were chord steps
    assert chord["iterations"] <= newton["iterations"] + 1

"""Newton's method on the affine space of the constraints, q = q_p + Z y, with an exact tangent.

Shared by the static and dynamic solvers: they supply the residual and its tangent in the full
unknowns, and this module iterates on the reduced unknowns y.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..constraints import Reduction
from ..errors import ConvergenceError
from . import linear

GROWTH_LIMIT = 1e8
"""Residual growth over one Newton step beyond which the line search backtracks."""

DIVERGENCE_LIMIT = 1e6
"""From the fourth iterate on, a residual this many times the first one stops Newton early."""

CONFIDENT = 0.1
"""Newton evaluates the next iterate without its tangent when its residual is predicted below
this share of the tolerance: the tangent of the converged iterate is never used (it is most of
an element evaluation, and all of a contact Hessian). A prediction that fails costs one tangent
evaluation at that point. The prediction is C r_k^2, with C the contraction r_(k+1) / r_k^2
that the previous solve saw after the same iteration, when the caller keeps one (`rates`: a
run's time steps converge alike), and else the quadratic rate of the last two residuals,
r_k (r_k / r_(k-1))^2. A slender rod's second iterate contracts little and its third by many
orders (1,000 groom strands: 3e-5, 5e-6, 1e-12 N), which only the former foresees."""


CHORD = 1e-3
"""Newton takes the next iterate's step with the current tangent (a chord step: the iterate
needs only its forces) when its Newton residual, predicted as for CONFIDENT from the
contractions the caller keeps (`rates`), times CHORD, a chord step's expected contraction, is
below the tolerance: one chord step then converges too. The tangent of a late iterate
changes little, and its evaluation costs four times the forces alone. Used where the caller asks
for it (`chords`: the dynamic solver without contact, whose barrier Hessian changes fast and
whose Newton is verified quadratic) and from the second iterate on, never twice in a row, and
only while the last residual came out as predicted (_foreseen): in an erratic step a chord
stalled Newton, and the validation study's groom cut a step at 1/120 s that it had not cut
before. A chord step that falls short is followed by Newton steps with tangents again. On a
groom of 200 strands over 1.5 s: 1,033 tangent evaluations instead of 1,169, with 1,109
iterations instead of 1,106 (a chord step contracts by 3e-4 to 2e-3 there; with CHORD = 3e-4,
more chord steps fall short)."""


def line_search(residual_and_tangent: Callable, residual: Callable, system, q: np.ndarray,
                dq: np.ndarray, norm: float):
    """A safeguarding backtrack: the full Newton step unless it blows the residual up.

    Slender rods legitimately raise the residual by orders of magnitude on the first step of a
    load increment (the axial term spikes after a bending step) and then converge
    quadratically, so a descent condition would throttle them; only non-finite residuals or a
    growth beyond GROWTH_LIMIT are backtracked, by halving. Returns (alpha, (r, K) at the accepted
    point, or None when it backtracked, the accepted point q + alpha dq) so the full step costs no
    extra assembly.
    """
    x = q + dq
    r, k = residual_and_tangent(x)
    trial = float(np.linalg.norm(system.project(r)))
    if np.isfinite(trial) and trial <= GROWTH_LIMIT * max(norm, 1e-300):
        return 1.0, (r, k), x
    alpha = 0.5
    for _ in range(7):
        x = q + alpha * dq
        trial = float(np.linalg.norm(system.project(residual(x))))
        if np.isfinite(trial) and trial <= GROWTH_LIMIT * max(norm, 1e-300):
            return alpha, None, x
        alpha *= 0.5
    return alpha, None, q + alpha * dq


def _predicted(history: list[float], rates: list[float] | None) -> float:
    """The next residual as CONFIDENT predicts it."""
    k = len(history) - 1
    if rates is not None and k < len(rates):
        return rates[k] * history[-1] ** 2
    if len(history) >= 2 and history[-2] > 0.0:
        return history[-1] * (history[-1] / history[-2]) ** 2
    return np.inf


def _forces_only(residual: Callable, tangent=None) -> Callable:
    """An iterate's evaluation without its own tangent: (residual, `tangent`), where None means
    that it is evaluated only if Newton needs it after all."""
    return lambda x: (residual(x), tangent)


def _foreseen(history: list[float], rates: list[float] | None) -> bool:
    """Whether the last residual came within a factor of ten of its prediction (_predicted):
    where it did not (an erratic step), no prediction of convergence is trusted for a chord."""
    expected = _predicted(history[:-1], rates)
    return bool(np.isfinite(expected) and 0.1 * expected <= history[-1] <= 10.0 * expected)


def _converged(q, history, r, rates):
    """solve_reduced's result; keeps the contractions of this solve in `rates`."""
    if rates is not None:
        rates[:] = [b / a**2 if a > 0.0 else np.inf for a, b in zip(history[:-1], history[1:])]
    return q, {"iterations": len(history) - 1, "residuals": history, "residual_vector": r}


def residual_floor(mesh) -> float:
    """Round-off level of the internal force [N]: e = |a| - 1 carries an absolute error of a
    few machine epsilons, which the axial stiffness EA / l turns into force, summed over the
    elements. Slender rods are stiff enough axially for this to exceed a relative tolerance."""
    axial = mesh.stiffness[:, 0] / mesh.element_length
    return float(4.0 * np.finfo(float).eps * axial.max() * np.sqrt(mesh.element_count))


def _guarded(evaluate: Callable, where: str) -> Callable:
    """Turn the arithmetic errors of a degenerate configuration into a ConvergenceError: the
    compiled strain kernels raise ZeroDivisionError (0 ** -n) where the deformed tangent is
    parallel to the frame chart's pole (Eq. 4-5, 1 - T13^2 = 0) or vanishes."""
    def guarded(q):
        try:
            return evaluate(q)
        except (ZeroDivisionError, FloatingPointError) as exc:
            raise ConvergenceError(
                f"degenerate frame at {where}: a deformed tangent is parallel to its chart's pole "
                f"or of zero length ({exc})") from exc
    return guarded


def solve_reduced(residual_and_tangent: Callable, residual: Callable, reduction: Reduction,
                  q: np.ndarray, settings, load_norm: Callable, where: str, element_dofs: np.ndarray,
                  floor: float = 0.0, step_limit: Callable | None = None, arrived: Callable | None = None,
                  rates: list[float] | None = None, restart: Callable | None = None, chords: bool = False,
                  workspace: linear.Workspace | None = None):
    """Newton from q (projected onto the constraints) until the reduced residual is below
    `settings.residual_tolerance` times the load scale, or the increment is at round-off.

    `settings` provides max_iterations, residual_tolerance, increment_tolerance, line_search;
    `element_dofs` (E, 14) lets tangents given as element blocks be reduced without assembly.
    `floor` is the residual's round-off level (see `residual_floor`): a tolerance below it would
    never be met. `step_limit(q, dq)` (contact) gives a collision-free fraction of a step;
    every step is cut to it before the line search. `arrived()` (moving colliders, which travel
    with the steps) must hold before Newton may stop. `rates`: see CONFIDENT. `restart()` makes
    the next tangent exact where a mixed one is asked for and tells whether the last one was
    mixed (Assembler.begin_newton): Newton calls it when an iterate after the first has a
    residual above the first one's (the first may legitimately spike, see line_search), and
    then evaluates that iterate's tangent again. `chords`: allow chord steps (CHORD; they
    need `rates` to foresee convergence reliably). `workspace`: the caller's arrays for the
    linear solves (linear.Workspace).
    Returns (q, {"iterations", "residuals", "residual_vector"}) — the last is the full residual
    at q, nonzero only where supports act — or raises ConvergenceError naming `where`.
    """
    residual_and_tangent = _guarded(residual_and_tangent, where)
    residual = _guarded(residual, where)
    system = linear.ReducedSystem(reduction.basis, element_dofs, workspace)
    q = reduction.particular + system.expand(system.project(q - reduction.particular))
    history: list[float] = []
    scale = None
    evaluated = None
    chord = False  # whether the step just taken was a chord step: never two in a row
    for it in range(settings.max_iterations + 1):
        r, k = evaluated if evaluated is not None else residual_and_tangent(q)
        rr = system.project(r)
        norm = float(np.linalg.norm(rr))
        if not np.isfinite(norm):
            break
        if scale is None:
            # loads set the scale; a problem driven only by prescribed motion uses its first residual
            scale = load_norm(q) or max(norm, 1e-300)
        history.append(norm)
        if it >= 3 and norm > DIVERGENCE_LIMIT * history[0]:
            break  # diverging: fail now so the caller can cut its step
        if restart is not None and len(history) >= 3 and norm > history[0] and restart():
            k = None  # diverging from a mixed iterate: this one's tangent exact
        there = arrived is None or arrived()
        target = max(settings.residual_tolerance * scale, floor)
        if there and norm <= target:
            return _converged(q, history, r, rates)
        if it == settings.max_iterations:
            break
        if k is None:  # evaluated without its tangent (a prediction of convergence that failed) or restarted
            r, k = residual_and_tangent(q)
        try:
            dy = system.solve(k, -rr)
        except (RuntimeError, np.linalg.LinAlgError) as exc:  # singular factor
            raise ConvergenceError(f"singular tangent at {where}: {exc}") from exc
        if not np.all(np.isfinite(dy)):
            raise ConvergenceError(f"singular tangent at {where}")
        dq = system.expand(dy)
        if step_limit is not None:
            free = step_limit(q, dq)
            if free < 1.0:
                dq = free * dq
        predicted = _predicted(history, rates)
        converging = arrived is None and predicted < CONFIDENT * target
        chord = (not converging and chords and len(history) >= 2 and not chord
                 and CHORD * predicted < target and _foreseen(history, rates))
        if converging:
            evaluate = _forces_only(residual)  # the next iterate converges: no tangent there
        elif chord:
            evaluate = _forces_only(residual, k)  # a chord step from the next iterate
        else:
            evaluate = residual_and_tangent
        if settings.line_search:
            alpha, evaluated, q = line_search(evaluate, residual, system, q, dq, norm)
        else:
            q = q + dq
            alpha, evaluated = 1.0, evaluate(q)
        # alpha is a power of two: alpha |dq| is |alpha dq| to the bit
        if alpha * np.linalg.norm(dq) <= settings.increment_tolerance * (1.0 + np.linalg.norm(q)) and \
                norm <= 1e3 * settings.residual_tolerance * scale and (arrived is None or arrived()):
            r_final = evaluated[0] if evaluated is not None else residual(q)
            history.append(float(np.linalg.norm(system.project(r_final))))
            return _converged(q, history, r_final, rates)
    last = f"{history[-1]:.3e}" if history else "non-finite"
    raise ConvergenceError(
        f"Newton did not converge at {where} in {settings.max_iterations} iterations "
        f"(residual {last}, scale {scale if scale is not None else float('nan'):.3e})"
    )

"""Newton's mixed iterates (fem/assembly.MIXED_NEWTON) find plain Newton's solutions, in fewer
iterations on slender rods, and keep its quadratic rate.

SOURCE: Magisano, Leonetti & Garcea, "How to improve efficiency and robustness of the Newton
method in geometrically nonlinear structural problems discretized via displacement-based finite
elements", CMAME 313 (2017) 986-1005: the mixed integration-point iteration changes only the
iteration matrix (the stresses of its geometric stiffness are those of the linearized strains
of the previous iterate), so its solutions are the displacement-based ones and, being Newton's
method on the mixed form, it converges quadratically; on slender structures it needs fewer
iterations. ropekit applies it to the axial force, the stress that slenderness makes spurious.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import ropekit as rk
from ropekit.fem import assembly
from ropekit.solvers.dynamic import DynamicSolver

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts" / "bench"))
from groom import groom_scene  # noqa: E402

from test_newton_convergence import CASES, _case  # noqa: E402

KERATIN = rk.Material.from_moduli(3e9, poisson_ratio=0.35, density=1300)


def _hair(stretch_scale: float) -> rk.Model:
    """A 10 cm hair (100 um, L/h = 1000) clamped horizontally, sagging under its weight to a
    tip slope of about 60 degrees."""
    rod = rk.Rod("h", rk.Line([0, 0, 0], [0.1, 0, 0], up=[0, 0, 1]), rk.circle(5e-5), KERATIN, 12,
                 stretch_scale=stretch_scale)
    return rk.Model([rod], [rk.Clamp("h", "start")], [], gravity=[0, 0, -9.81])


MODELS = {**{name: (lambda name=name: _case(name)) for name in CASES},
          "hair": lambda: _hair(1.0), "hair, stretch scaled": lambda: _hair(0.01)}


@pytest.mark.parametrize("name", MODELS)
def test_static_solutions_are_plain_newtons_in_fewer_iterations(name, monkeypatch):
    """The large-deflection cases of test_newton_convergence and a hanging hair, solved with the
    default 10 load steps.

    TOLERANCE: the two solutions agree to 1e-9 of the largest unknown (each is converged to the
    solver's residual tolerance, 1e-7 of the load); the mixed iterates take fewer Newton
    iterations in all (measured: 40 to 44 against 49 to 54 on the four cases, 56 and 53 against
    62 and 59 on the hair, where some load steps restart from the exact tangent).
    """
    results = {}
    for mixed in (False, True):
        monkeypatch.setattr(assembly, "MIXED_NEWTON", mixed)
        results[mixed] = rk.solve_static(MODELS[name]())
    plain, mixed = results[False], results[True]
    assert plain.status == mixed.status == "completed"
    its = {k: sum(s["iterations"] for s in r.steps[1:]) for k, r in results.items()}
    print(f"\n{name}: {its[False]} iterations plain, {its[True]} mixed")
    scale = np.abs(plain.q[-1]).max()
    assert np.abs(mixed.q[-1] - plain.q[-1]).max() <= 1e-9 * scale
    assert its[True] < its[False]


def test_groom_steps_take_fewer_iterations_and_stay_quadratic(monkeypatch):
    """20 strands of the groom benchmark (12 elements, curly, on a turning head) for 0.1 s of
    fixed steps of 1/240 s.

    TOLERANCE: the strands' unknowns agree with plain Newton's to 1e-7 of the largest (both runs
    converge every step to the residual tolerance; measured 1.8e-9 of it); at least 15% fewer
    iterations (measured 60 against 76: the third iterate meets the tolerance); and of the
    iterations from residuals below 1e-2 of a step's first (to 1e-9, above round-off), every one
    satisfies r_{k+1} <= 1e3 r_k^2 (normalized by r_0), as in the contact pile's rate test.
    """
    scene = groom_scene(20, 0.1)
    runs = {}
    for mixed in (False, True):
        monkeypatch.setattr(assembly, "MIXED_NEWTON", mixed)
        histories = []
        traj = DynamicSolver(scene.model, scene.analysis.settings).run(
            on_step=lambda state, info, h=histories: h.append(np.asarray(info["residuals"]) / info["residuals"][0]))
        runs[mixed] = (traj, histories)
    plain, (mixed, mixed_h) = runs[False][0], runs[True]
    its = {k: sum(len(r) - 1 for r in h) for k, (_, h) in runs.items()}
    final = [(a, b) for r in mixed_h for a, b in zip(r, r[1:]) if 1e-9 < a <= 1e-2]
    print(f"\n{its[False]} iterations plain, {its[True]} mixed; {len(final)} final-phase iterations")
    assert plain.failed_steps == mixed.failed_steps == 0
    assert np.abs(mixed.q - plain.q).max() <= 1e-7 * np.abs(plain.q).max()
    assert its[True] <= 0.85 * its[False]
    assert len(final) >= len(mixed_h)
    assert all(b <= 1e3 * a * a for a, b in final)

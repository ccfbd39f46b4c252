"""Newton's method with the exact tangent converges quadratically on large-deflection cases."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import scipy.sparse.linalg as spla

import ropekit as rk
from ropekit.constraints import reduce
from ropekit.fem.assembly import Assembler
from ropekit.fem.loads import MomentLoads, dead_load_vector

E = 1e7
MATERIAL = rk.Material.from_moduli(E, poisson_ratio=0.3)
LINE = rk.Line([0, 0, 0], [1, 0, 0], up=[0, 0, 1])
HELIX = rk.Helix([0, 0, 0], [0, 0, 1], 0.2, 0.1, 1.0)


def _case(name):
    sec = rk.circle(0.05)
    ei, gj = E * sec.i2, MATERIAL.shear_modulus * sec.torsion_constant
    if name == "3D elastica":  # tip load of 7 EI/L^2 along (0, -1, -1): tip turns ~80 degrees
        rod, loads = rk.Rod("r", LINE, sec, MATERIAL, 20), [rk.PointForce("r", "end", [0, -7 * ei, -7 * ei])]
    elif name in ("dead moment", "follower moment"):  # bending + torsion, ~1.5 rad each
        rod = rk.Rod("r", LINE, sec, MATERIAL, 20)
        loads = [rk.PointMoment("r", "end", [0.8 * gj, 0.0, 1.5 * ei], follower=name == "follower moment")]
    else:  # curved reference: a helix of one turn pulled down by its tip
        thin = rk.circle(0.01)
        rod = rk.Rod("r", HELIX, thin, MATERIAL, 20)
        loads = [rk.PointForce("r", "end", [0, 0, -3 * E * thin.i2 / HELIX.length**2])]
    return rk.Model([rod], [rk.Clamp("r", "start")], loads)


CASES = ["3D elastica", "dead moment", "follower moment", "helix"]


@pytest.mark.parametrize("name", CASES)
def test_static_solver_residual_histories(name):
    """The static solver's residual history per load step (two load steps), with the ratios
    r_{k+1} / r_k^2 printed; every step converges in a handful of iterations.

    SOURCE: Newton's theorem (quadratic convergence with an exact tangent).
    TOLERANCE: at most 10 iterations per load step (a linearly converging Newton, e.g. with a
    tangent missing the geometric terms, needs tens on these ~80-degree deflections), and the
    final residual of every step below the solver's tolerance. The residual norm mixes
    forces and moments and alternates between bending and axial dominated iterates, so the
    rate itself is checked on the affine-invariant Newton decrement below.
    """
    model = _case(name)
    result = rk.solve_static(model, rk.StaticSettings(load_steps=2))
    print(f"\n{name}:")
    for step in result.steps[1:]:
        r = np.array(step["residuals"])
        print(f"  load {step['load_factor']:.2f}, {step['iterations']} iterations, r/r0: "
              + " ".join(f"{x:.1e}" for x in r / r[0]))
        print("    r_{k+1}/r_k^2 [1/N]: " + " ".join(f"{x:.1e}" for x in r[1:] / r[:-1] ** 2))
        assert step["iterations"] <= 10
    assert result.status == "completed"


def _newton_decrements(model, q_start, iterations=9, chart=None):
    """Plain Newton (full steps, no line search) at full load from q_start, on the reduced
    unknowns q = q_p + Z y, in `chart`; returns the Newton decrements sqrt(|r . K^-1 r|) per
    iteration."""
    red = reduce(model, 1.0, chart=chart)
    z = red.basis
    zt = z.T.tocsr()
    assembler, dead, moments = Assembler(model.mesh), dead_load_vector(model), MomentLoads(model)
    q = red.particular + z @ (zt @ (q_start - red.particular))
    out = []
    for _ in range(iterations):
        f, k = assembler.force_and_tangent(q, chart)
        r = f - dead
        if moments:
            fm, km = moments.evaluate(q, chart=chart)
            r, k = r - fm, k - km
        rr = zt @ r
        dy = spla.spsolve((zt @ k @ z).tocsc(), -rr)
        out.append(np.sqrt(abs(rr @ dy)))
        q = q + z @ dy
    return np.array(out)


def _converting_chart(model, q):
    """q re-expressed in a chart with a different pole in every element (all but the last
    then convert their end phi), each far from the element's tangents at q."""
    from ropekit.fem.chart import Anchoring, Chart

    n = model.mesh.element_count
    angle = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    raw = np.stack([0.5 * np.cos(angle), 0.5 * np.sin(angle), np.ones(n)], axis=1)
    anchoring = Anchoring(model)
    t = anchoring.tangents(q)[:, 1]
    chart = Chart(model.mesh, raw - 0.5 * t * np.sum(t * raw, axis=1)[:, None])
    return chart, anchoring.reexpress(model.mesh.reference_chart, chart, q)[0]


@pytest.mark.parametrize("chart", ["paper", "converting"])
@pytest.mark.parametrize("name", CASES)
def test_newton_decrement_converges_quadratically(name, chart):
    """Plain Newton from the converged half-load state to full load: the Newton decrement
    lambda_k = sqrt(r_k . K_k^-1 r_k) (the energy norm of the step, invariant to the units and
    scaling of the unknowns) falls quadratically once it is small. In the paper's chart, and in
    one where every element has its own pole, so the chain rule through every conversion
    (fem/chart.py) is part of the tangent.

    SOURCE: Newton's theorem: with an exact tangent lambda_{k+1} <= C lambda_k^2 near the
    solution; with an approximate tangent only lambda_{k+1} <= rho lambda_k.
    TOLERANCE: normalized by lambda_0, every iterate of the final phase (from lambda <= 1e-2
    until the round-off floor 1e-12) satisfies lambda_{k+1} <= 1e3 lambda_k^2, over at least
    two iterations. A linear rate rho would break this as soon as lambda_k < rho / 1e3, well
    above the floor. C = 1e3 in units of lambda_0 is generous for these O(1)-rotation cases.
    """
    model = _case(name)
    half = rk.solve_static(model, rk.StaticSettings(load_steps=2, chart="euler321")).q[1]
    frames = None
    if chart == "converting":
        frames, half = _converting_chart(model, half)
    lam = _newton_decrements(model, half, chart=frames)
    lam = lam / lam[0]
    print(f"\n{name}, {chart} chart: lambda_k / lambda_0 = " + " ".join(f"{x:.1e}" for x in lam))
    print("   lambda_{k+1} / lambda_k^2 = " + " ".join(f"{x:.1e}" for x in lam[1:] / lam[:-1] ** 2))
    final = [(a, b) for a, b in itertools.pairwise(lam) if a <= 1e-2 and b >= 1e-12]
    assert len(final) >= 2, "too few iterations above round-off to judge the rate"
    for a, b in final:
        assert b <= 1e3 * a * a, f"lambda {a:.2e} -> {b:.2e}: not quadratic"
    assert lam[-1] < 1e-11

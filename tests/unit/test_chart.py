"""Frame charts (ropekit/fem/chart.py): exact derivatives through the phi conversions between
element charts, and re-expression of a state in another chart that leaves the physics unchanged.

References are finite differences and the kinematics of the node frames, never ropekit's own
numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

from element_models import CENTERLINES, central_jacobian, model_on

from ropekit.fem.assembly import Assembler
from ropekit.fem.chart import Anchoring, Chart
from ropekit.fem.fields import FieldSampler

def _scrambled_chart(model, q, seed):
    """A chart with a different pole in every element, each far from the element's tangents."""
    rng = np.random.default_rng(seed)
    t = Anchoring(model).tangents(q)
    poles = []
    for e in range(model.mesh.element_count):
        while True:
            p = np.array([0.0, 0.0, 1.0]) + 0.9 * rng.standard_normal(3)
            p /= np.linalg.norm(p)
            if np.abs(t[e] @ p).max() < 0.8:
                break
        poles.append(p)
    return Chart(model.mesh, np.array(poles))


@pytest.mark.parametrize("name", list(CENTERLINES))
def test_tangent_is_exact_through_the_chart_conversions(name):
    """With a different pole in every element (so every element converts its end phi), the
    tangent equals central differences of the force, and the force those of the energy.

    SOURCE: central finite differences, step 1e-6 on O(0.1) unknowns.
    TOLERANCE: 1e-6 of max |K| (truncation 1e-12, round-off 1e-10; a missing chain-rule term
    of the conversion is an O(1) relative error), as for the single-chart tangent test.
    """
    model = model_on(name)
    q = 0.15 * np.random.default_rng(3).standard_normal(model.mesh.dof_count)
    chart = _scrambled_chart(model, q, seed=4)
    assert chart.converts.sum() >= model.mesh.element_count - 1
    assembler = Assembler(model.mesh)
    f, k = assembler.force_and_tangent(q, chart)
    k = k.toarray()
    k_fd = central_jacobian(lambda x: assembler.force(x, chart), q, 1e-6)
    err = np.abs(k - k_fd).max() / np.abs(k).max()
    f_fd = central_jacobian(lambda x: np.array([assembler.energy(x, chart)]), q, 1e-6)[0]
    err_f = np.abs(f - f_fd).max() / np.abs(f).max()
    print(f"\n{name}: |K - K_fd| / |K| = {err:.1e}, |f - f_fd| / |f| = {err_f:.1e}")
    assert err < 1e-6
    assert err_f < 1e-6
    assert np.abs(k - k.T).max() <= 1e-12 * np.abs(k).max()


def _node_frames(model, q, chart):
    return FieldSampler(model).fields(0, model.rods[0].node_s, q, chart=chart).frames


@pytest.mark.parametrize("name", ["line", "helix", "ring"])
def test_reexpressed_state_has_the_same_node_frames_and_motion(name):
    """Re-expressing a moving state (q, v, a) in another chart keeps the node frames, their
    angular velocities and their angular accelerations.

    SOURCE: kinematics: along the path q(t) = q + t v + t^2 a / 2 in the old chart and
    q'(t) = q' + t v' + t^2 a' / 2 in the new one the node frames agree to O(t^3) exactly when
    their first and second time derivatives agree. Then the differences of their first and
    second central differences (step h) vanish like h^2; a wrong rate or acceleration leaves a
    difference that does not shrink.
    TOLERANCE: frames 1e-12 (round-off; the conversion is an angle in closed form); the
    differences must fall with h at an observed order above 1.8 between h = 4e-3 and 1e-3.
    """
    model = model_on(name, elements=6)
    rng = np.random.default_rng(5)
    n = model.mesh.dof_count
    q, v, a = 0.15 * rng.standard_normal(n), rng.standard_normal(n), rng.standard_normal(n)
    old = model.mesh.reference_chart
    new = _scrambled_chart(model, q, seed=6)
    q2, v2, a2 = Anchoring(model).reexpress(old, new, q, v, a)
    np.testing.assert_allclose(_node_frames(model, q2, new), _node_frames(model, q, old), rtol=0, atol=1e-12)

    def differences(h):
        out = []
        for x, dx, ddx, c in ((q, v, a, old), (q2, v2, a2, new)):
            f = [_node_frames(model, x + t * dx + 0.5 * t * t * ddx, c) for t in (-h, 0.0, h)]
            out.append(((f[2] - f[0]) / (2 * h), (f[2] - 2 * f[1] + f[0]) / h**2))
        return [np.abs(out[0][k] - out[1][k]).max() for k in range(2)]

    coarse, fine = differences(4e-3), differences(1e-3)
    rates = np.log(np.array(coarse) / np.array(fine)) / np.log(4.0)
    print(f"\n{name}: rate differences {coarse[0]:.1e} -> {fine[0]:.1e} (order {rates[0]:.2f}), "
          f"acceleration differences {coarse[1]:.1e} -> {fine[1]:.1e} (order {rates[1]:.2f})")
    assert np.all(rates > 1.8)


@pytest.mark.parametrize("name", ["line", "helix", "ring"])
@pytest.mark.parametrize("moved", ["two elements", "every element"])
def test_force_change_of_a_reanchoring_is_the_force_evaluated_anew(name, moved):
    """Assembler.force_change, which evaluates only the elements whose unknowns or chart differ,
    gives the force of the re-expressed state in its new chart (the dynamics keep a step's
    force across a re-anchoring this way).

    SOURCE: the full evaluation of both forces.
    TOLERANCE: 1e-12 of the largest force entry (round-off: the same elements summed in
    another order)."""
    model = model_on(name, elements=6)
    rng = np.random.default_rng(7)
    q = 0.15 * rng.standard_normal(model.mesh.dof_count)
    old = model.mesh.reference_chart
    poles = _scrambled_chart(model, q, seed=8).poles
    if moved == "two elements":
        poles = np.where(np.isin(np.arange(len(poles)), [1, 4])[:, None], poles, old.poles)
    new = Chart(model.mesh, poles)
    q2, _, _ = Anchoring(model).reexpress(old, new, q, q, q)
    assembler = Assembler(model.mesh)
    before, after = assembler.force(q, old), assembler.force(q2, new)
    updated = before + assembler.force_change(q, old, q2, new)
    assert np.abs(after - before).max() > 1e-6 * np.abs(after).max()  # the charts' forces differ
    np.testing.assert_allclose(updated, after, rtol=0, atol=1e-12 * np.abs(after).max())


@pytest.mark.parametrize("name", sorted(CENTERLINES))
def test_the_reanchoring_checks_are_the_tangent_operators_at_the_ends_and_middles(name):
    """Anchoring takes the operators at xi = 0 and 1 from the mesh (its nodes, its element
    ends): the same as evaluating them at those points, to the bit."""
    model = model_on(name)
    count = model.mesh.element_count
    direct = model.mesh.points(np.repeat(np.arange(count), 3), np.tile([0.0, 0.5, 1.0], count)).G[:, 0:3]
    assert np.array_equal(Anchoring(model)._checks, direct.reshape(count, 3, 3, 14))


"""ConstraintSystem.consistent_rates: the rates and accelerations it sets move the unknowns along
with the supports (riding clamps on a turning head), whether its pseudo-inverses come from numpy
or from the SVD of the reduction made at the same time."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts" / "bench"))
from groom import groom_scene  # noqa: E402


def _violation(system, q, v, a, t, h):
    """Largest |C(t + h) q(t + h) - c(t + h)| along q(t + h) = q + h v + h^2 a / 2."""
    path = q + h * v + 0.5 * h * h * a
    return max(np.abs((st.matrix @ path[st.dofs][:, :, None])[:, :, 0] - st.values).max()
               for st in system.stacks(1.0, t + h, path))


def test_consistent_rates_follow_the_supports_to_third_order():
    """Five groom strands whose roots ride a head turning at 3 rad/s (t = 0.6 s).

    SOURCE: kinematics. With q on the constraints at t and (v, a) consistent, C(t + h) q(t + h)
    = c(t + h) holds to O(h^3) along the path; random (v, a) leave O(h).
    TOLERANCE: the observed order between h = 4e-3 and 1e-3 s is above 2.7 (3 expected); the
    rates from the reduction's SVD equal numpy's to 1e-12 of their largest entry."""
    model = groom_scene(5, 0.05).model
    system = model.constraint_system
    t = 0.6
    rng = np.random.default_rng(3)
    n = model.mesh.dof_count
    reduction = system.reduce(1.0, t, near=model.mesh.rest_state)
    q = reduction.particular + reduction.basis @ (0.01 * rng.standard_normal(reduction.basis.shape[1]))
    v, a = rng.standard_normal(n), rng.standard_normal(n)
    cached = system.consistent_rates(q, v, a, t)  # after a reduction at t: its SVD
    fresh = type(system)(model).consistent_rates(q, v, a, t)  # no reduction yet: numpy's pinv
    for x, y in zip(cached, fresh):
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-12 * np.abs(y).max())
    v1, a1 = fresh
    coarse, fine = (_violation(system, q, v1, a1, t, h) for h in (4e-3, 1e-3))
    order = np.log(coarse / fine) / np.log(4.0)
    raw = np.log(_violation(system, q, v, a, t, 4e-3) / _violation(system, q, v, a, t, 1e-3)) / np.log(4.0)
    print(f"\nviolation {coarse:.2e} -> {fine:.2e}: order {order:.2f} (random rates: {raw:.2f})")
    assert order > 2.7
    assert raw < 1.5


def test_reduction_by_qr_equals_the_svds(monkeypatch):
    """The riding clamps' blocks (6 rows, 7 DOFs, full rank) are reduced through the QR of C^T;
    SOURCE: linear algebra: the minimum-norm particular solution and the null space's projector
    are unique, so the SVD's (every block through it when QR_ROWS = 0) must match.
    TOLERANCE: 1e-12 of the largest entry (round-off of two factorizations of 6 x 7 blocks)."""
    from ropekit import constraints

    model = groom_scene(5, 0.05).model
    near = model.mesh.rest_state
    by_qr = type(model.constraint_system)(model)._reduce(model.constraint_system.stacks(1.0, 0.6, near))
    monkeypatch.setattr(constraints, "QR_ROWS", 0)
    by_svd = type(model.constraint_system)(model)._reduce(model.constraint_system.stacks(1.0, 0.6, near))
    np.testing.assert_allclose(by_qr.particular, by_svd.particular, rtol=0,
                               atol=1e-12 * np.abs(by_svd.particular).max())
    zq, zs = by_qr.basis.toarray(), by_svd.basis.toarray()
    np.testing.assert_allclose(zq @ zq.T, zs @ zs.T, rtol=0, atol=1e-12)


def test_a_rank_deficient_block_is_left_to_the_svd():
    """Two equal rows: unpivoted QR cannot rank the block, so the SVD must (and finds rank 1)."""
    from ropekit.constraints import ConstraintSystem

    c = np.array([[[1.0, 2.0, 0.0], [1.0, 2.0, 0.0]]])
    factors, null = ConstraintSystem._factor(c)
    assert factors[0] == "svd" and null is None
    factors, null = ConstraintSystem._factor(c[:, :1])
    assert factors[0] == "qr" and null.shape == (1, 2, 3)
    np.testing.assert_allclose(null[0] @ c[0, 0], 0.0, atol=1e-15)

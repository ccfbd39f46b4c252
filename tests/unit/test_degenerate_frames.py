"""A configuration where the paper's chart is singular ends in a ConvergenceError, not a crash."""

import pytest

import ropekit as rk


def test_rope_hanging_straight_down_is_a_convergence_error_with_the_steps_kept():
    """A horizontal rope pinned at one end hangs straight down under gravity, where its tangent
    is parallel to the pole iz of the 3-2-1 chart (1 - T13^2 = 0 in Eq. 4-5). Until the charts
    land this must fail cleanly: ConvergenceError naming the cause, converged steps kept."""
    material = rk.Material.from_moduli(1e6, poisson_ratio=0.3, density=1000.0)
    rod = rk.Rod("rope", rk.Line([0, 0, 0], [1, 0, 0]), rk.circle(0.01), material, 10)
    model = rk.Model([rod], [rk.Pin("rope", "start"), rk.Fix("rope", "start", {"phi": 0.0})],
                     gravity=[0, 0, -9.81])
    with pytest.raises(rk.ConvergenceError, match="degenerate frame") as info:
        rk.solve_static(model)
    assert info.value.result is not None and len(info.value.result) >= 1
    assert info.value.result.status == "failed"

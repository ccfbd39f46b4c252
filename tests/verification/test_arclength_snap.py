"""Snap-through of a shallow arch: the arc-length path passes the limit point where the load
reverses; load control stops there and says so."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import ropekit as rk
from ropekit.solvers.arclength import critical_points

HALF = math.radians(20.0)
RADIUS = 1.0
LOAD = 2100.0  # N at the crown at full load; the limit load is about 1758 N


def _arch(elements=20):
    """A clamped circular arch (radius 1 m, 40 degrees, rise 60 mm, 5 mm thick in its plane)
    under a dead load at its crown, pointing down."""
    arc = rk.Arc([0, 0, 0], [math.cos(HALF), math.sin(HALF), 0], [0, 0, -1], RADIUS, 2 * HALF)
    rod = rk.Rod("arch", arc, rk.rectangle(0.005, 0.02), rk.Material.from_moduli(200e9, poisson_ratio=0.3), elements)
    return rk.Model([rod], [rk.Clamp("arch", "start"), rk.Clamp("arch", "end")],
                    [rk.PointForce("arch", arc.length / 2, [0, -LOAD, 0])])


@pytest.fixture(scope="module")
def path():
    model = _arch()
    result = rk.solve_arclength(model, rk.ArcLengthSettings(initial_step=0.05, max_step=0.1))
    crown = np.array([result.sample("arch", [RADIUS * HALF], frame=i).positions[0, 1] for i in range(len(result))])
    return model, result, crown


def test_arc_length_passes_the_limit_point_and_the_load_reverses(path):
    """The crown load rises to a maximum, falls while the arch snaps through its chord, and
    rises again on the inverted branch to the full load.

    SOURCE: the defining property of a limit point (the load factor turns back along the path)
    and the inertia of the tangent there (one eigenvalue turns negative at the maximum and
    positive again at the minimum).
    TOLERANCE: exact events: the load factor along the path rises, turns, falls by more than a
    third, turns again and reaches 1; the crown goes from 60 mm above the chord to below it; the
    first critical point is a limit point at the maximum load, where one tangent eigenvalue
    crosses zero; no step needed more than 12 Newton iterations.
    """
    model, result, crown = path
    lam = result.time
    top = int(np.flatnonzero(np.diff(lam) < 0)[0])  # the first maximum of the load
    bottom = top + int(np.flatnonzero(np.diff(lam[top:]) > 0)[0])  # the minimum after it
    print(f"\n{len(lam)} points: limit load {LOAD * lam[top]:.1f} N, then down to {LOAD * lam[bottom]:.1f} N; "
          f"crown {crown[0]:.4f} m -> {crown[-1]:.4f} m; critical points {critical_points(result)}")
    assert result.status == "completed" and lam[-1] == 1.0
    assert 0 < top < bottom < len(lam) - 1
    assert np.all(np.diff(lam[: top + 1]) > 0) and lam[bottom] < lam[top] - 0.33
    assert crown[0] > 0.059 and crown[-1] < 0.0
    first = critical_points(result)[0]
    assert first["kind"] == "limit" and first["negative"] == [0, 1] and top in first["points"]
    assert max(s["iterations"] for s in result.steps) <= 12


def test_load_control_fails_at_the_limit_point_and_names_it(path):
    """Load-controlled Newton (solve_static) cannot pass the limit point: it stops there with a
    ConvergenceError whose message gives the limit point's load factor and the remedy, and keeps
    the converged steps.

    SOURCE: the arc-length path's maximum load factor (the test above) and the tangent's
    eigenvalue nearest zero extrapolated to zero in the error message.
    TOLERANCE: the load factor named in the message and the last converged load step within
    1e-3 of the arc-length path's largest load factor (the path's points straddle the true
    maximum, about 3e-4 apart there).
    """
    model, result, crown = path
    lam = result.time
    limit = lam[int(np.flatnonzero(np.diff(lam) < 0)[0])]  # the first maximum of the load
    with pytest.raises(rk.ConvergenceError) as info:
        rk.solve_static(model, rk.StaticSettings(load_steps=10))
    message = str(info.value)
    print(f"\n{message}")
    named = float(re.search(r"limit point near load factor ([0-9.]+)", message).group(1))
    assert "arclength" in message
    assert abs(named - limit) < 1e-3
    converged = info.value.result.time[-1]
    assert abs(converged - limit) < 1e-3

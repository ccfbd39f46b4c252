"""The paper's titanium blade sagging under gravity (Duan, Li & Pai 2013, section 5.2)."""

from __future__ import annotations

import numpy as np
from convergence import fitted_rate, print_table
from references import planar_cantilever
from rigid_states import sample_positions

import ropekit as rk

LENGTH = 0.479  # m
SECTION = rk.rectangle(0.0508, 0.00045)  # width along iy, thickness along iz
TITANIUM = rk.Material.from_moduli(127e9, poisson_ratio=0.36, density=4430.0)
G = 9.81
EI = TITANIUM.youngs_modulus * SECTION.i2
EA = TITANIUM.youngs_modulus * SECTION.area
WEIGHT = TITANIUM.density * SECTION.area * G  # N/m


def _tip(elements):
    model = rk.Model(
        [rk.Rod("blade", rk.Line([0, 0, 0], [LENGTH, 0, 0], up=[0, 0, 1]), SECTION, TITANIUM, elements)],
        [rk.Clamp("blade", "start")], [], gravity=[0.0, 0.0, -G],
    )
    result = rk.solve_static(model, rk.StaticSettings(load_steps=5))
    return sample_positions(model, result.q[-1], [LENGTH])[0]


def _reference():
    """Independent large-deflection solution: the planar extensible elastica of the strip under
    its weight per unit reference length, by shooting (references.planar_cantilever)."""
    return planar_cantilever(LENGTH, EI, EA, per_length=(0.0, -WEIGHT))


def test_blade_tip_sag_matches_independent_elastica_and_the_paper():
    """Static sag of the clamped horizontal blade, 479 x 50.8 x 0.45 mm titanium (E = 127 GPa,
    nu = 0.36, rho = 4430), 20 elements as in the paper.

    SOURCE: (1) an independent large-deflection solution of the same strip computed here with
    scipy (planar elastica under distributed dead weight, DOP853 shooting + brentq; the strip
    bends about its weak axis only, so the planar solution is the full solution); (2) the
    paper's computed tip deflection, 12.6 cm (12.7 cm measured).
    TOLERANCE: (1) 0.2% of the tip sag, with the horizontal tip position to the same absolute
    accuracy; (2) 12.6 cm within the paper's rounding, 0.05 cm. The reference also meets (2).
    """
    tip = _tip(20)
    ref = _reference()
    sag, ref_sag = -tip[2], -ref["z"]
    print(f"\nblade, 20 elements: tip sag {100 * sag:.4f} cm (independent {100 * ref_sag:.4f} cm, "
          f"rel err {abs(sag - ref_sag) / ref_sag:.1e}); tip x {tip[0]:.6f} m (independent {ref['x']:.6f} m)")
    assert abs(sag - ref_sag) <= 2e-3 * ref_sag
    assert abs(tip[0] - ref["x"]) <= 2e-3 * ref_sag
    assert abs(tip[1]) < 1e-12
    assert abs(100 * sag - 12.6) <= 0.05
    assert abs(100 * ref_sag - 12.6) <= 0.05


def test_blade_sag_converges_at_fourth_order():
    """Tip-sag error of the blade against elements 5..80.

    SOURCE: the independent shooting solution (DOP853, rtol 1e-12; its own error is ~1e-12 m).
    TOLERANCE: least-squares log-log rate over the five meshes at least 4 - 0.3 (the design
    notes' prototype measured h^4: -2.4e-5 m at 20 elements), the error falling at every
    refinement, and below 0.2% of the sag from 20 elements (the paper's mesh) on. The blade
    is thin (L/h = 1064): membrane locking makes the coarse meshes stiff (0.27% at 10
    elements; the locking itself is the xfail test in test_elastica), so the local rates
    rise from about 2 to about 6 as the mesh resolves the axial constraint.
    """
    ref = _reference()
    elements = [5, 10, 20, 40, 80]
    errors = [abs(_tip(n)[2] - ref["z"]) for n in elements]
    print_table("blade under gravity: |tip sag error| [m]", elements, {"sag": errors})
    assert fitted_rate(elements, errors) >= 4.0 - 0.3
    assert np.all(np.diff(errors) < 0)
    assert max(errors[2:]) <= 2e-3 * -ref["z"]

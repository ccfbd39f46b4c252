"""Products with the consistent mass through its structure (fem/mass.MassProducts) against the
assembled matrix's, on every kind of reference centerline (tolerance 1e-14 of the largest entry:
the same sums in another order)."""

from __future__ import annotations

import numpy as np
import pytest
from element_models import CENTERLINES, SECTION

import ropekit as rk
from ropekit.fem.blocks import blocks_to_csr
from ropekit.fem.mass import MassProducts, element_mass


def _mesh(name: str):
    material = rk.Material.from_moduli(1e7, poisson_ratio=0.3, density=1200.0)
    return rk.Model([rk.Rod("r", CENTERLINES[name], SECTION, material, 6)], []).mesh


@pytest.mark.parametrize("name", sorted(CENTERLINES))
def test_structured_mass_products_equal_the_assembled_ones(name):
    mesh = _mesh(name)
    blocks = element_mass(mesh)
    products = MassProducts(blocks, mesh.element_dofs, mesh.dof_count)
    assert products._assembled is None  # element_mass's blocks have the structure
    x = np.random.default_rng(1).standard_normal(mesh.dof_count)
    expected = blocks_to_csr(blocks, mesh.element_dofs, mesh.dof_count) @ x
    assert np.abs(products @ x - expected).max() <= 1e-14 * np.abs(expected).max()


def test_blocks_of_another_form_are_multiplied_as_assembled():
    mesh = _mesh("helix")
    blocks = element_mass(mesh)
    blocks[:, 3, 4] = blocks[:, 4, 3] = 1e-3  # couples two components' slopes
    products = MassProducts(blocks, mesh.element_dofs, mesh.dof_count)
    assert products._assembled is not None
    x = np.random.default_rng(2).standard_normal(mesh.dof_count)
    expected = blocks_to_csr(blocks, mesh.element_dofs, mesh.dof_count) @ x
    assert np.abs(products @ x - expected).max() <= 1e-14 * np.abs(expected).max()


def test_sums_over_many_rods_run_in_parts_with_the_serial_sums():
    """disjoint_parts cuts a mesh of many rods only between rods (no unknown on both sides of a
    cut), and the mass product and the scatter of element vectors over those parts, on every
    core, equal the serial element-by-element sums to the bit; one rod cannot be cut."""
    from ropekit.fem.mass import _apply
    from ropekit.fem.mesh import _scatter_add, disjoint_parts

    material = rk.Material.from_moduli(1e7, poisson_ratio=0.3, density=1200.0)
    rods = [rk.Rod(f"r{i}", rk.Line([0, i, 0], [1, i, 0.1 * i]), SECTION, material, 12) for i in range(40)]
    mesh = rk.Model(rods, []).mesh
    parts = mesh.parts
    assert parts is not None and parts[0] == 0 and parts[-1] == mesh.element_count and len(parts) > 3
    dofs = mesh.element_dofs
    for cut in parts[1:-1]:
        assert dofs[:cut].max() < dofs[cut:].min()
    rng = np.random.default_rng(2)
    x = rng.standard_normal(mesh.dof_count)
    blocks = element_mass(mesh)
    products = MassProducts(blocks, dofs, mesh.dof_count)
    serial = np.zeros(mesh.dof_count)
    _apply(products.scalar, products.rolls, dofs, x, serial)
    assert np.array_equal(products @ x, serial)
    values = rng.standard_normal((mesh.element_count, 14))
    serial = np.zeros(mesh.dof_count)
    _scatter_add(dofs, values, serial)
    assert np.array_equal(mesh.scatter(values), serial)
    one = rk.Model([rk.Rod("long", rk.Line([0, 0, 0], [1, 0, 0]), SECTION, material, 500)], []).mesh
    assert disjoint_parts(one.element_dofs) is None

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

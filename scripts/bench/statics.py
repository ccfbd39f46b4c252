"""Statics benchmark: seconds per Newton iteration (assembly + constraint reduction + solve).

Prints one JSON object per mesh size, and one for the paper's blade solve. Each size is
measured side by side with two baselines in the same run: the same iteration through
scipy.sparse (CSR assembly, Z^T K Z by sparse products, SuperLU), which the block-to-banded
reduction replaces, and the tangent assembled the way the paper did it (central finite
differences of the element forces, Section 3, Eq. 23), which the exact tangent replaces.

    python scripts/bench/statics.py [--sizes 20 200 2000 20000] [--repeat N]
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np
import scipy.sparse.linalg as spla

import ropekit as rk
from ropekit.constraints import reduce
from ropekit.fem.chart import Chart
from ropekit.fem.element import element_forces
from ropekit.solvers.linear import ReducedSystem
from ropekit.solvers.static import StaticProblem


def blade_model(elements: int) -> rk.Model:
    """The paper's titanium blade (Section 5.2) clamped horizontally under gravity."""
    material = rk.Material.from_moduli(127e9, poisson_ratio=0.36, density=4430.0)
    rod = rk.Rod("blade", rk.Line([0, 0, 0], [0.479, 0, 0], [0, 0, 1]), rk.rectangle(0.0508, 0.00045),
                 material, elements)
    return rk.Model([rod], [rk.Clamp("blade", "start")], [], gravity=[0, 0, -9.81])


def best_of(fn, repeat: int) -> float:
    fn()  # warm up (numba compile, caches)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def fd_element_tangents(mesh, q: np.ndarray, h: float = 1e-7) -> np.ndarray:
    """The paper's way: element tangents by central differences of the element forces."""
    e = mesh.element_count
    local = np.arange(14 * e).reshape(e, 14)
    ql = q[mesh.element_dofs].ravel()
    fe, ke = np.zeros((e, 14)), np.zeros((e, 14, 14))
    out = np.zeros((e, 14, 14))
    chart = mesh.reference_chart
    for j in range(14):
        plus, minus = ql.copy(), ql.copy()
        plus[local[:, j]] += h
        minus[local[:, j]] -= h
        element_forces(mesh.G, mesh.quadrature_weights, mesh.kq, mesh.kn, chart.arrays,
                       mesh.stiffness, local, plus, fe, ke, False)
        fp = fe.copy()
        element_forces(mesh.G, mesh.quadrature_weights, mesh.kq, mesh.kn, chart.arrays,
                       mesh.stiffness, local, minus, fe, ke, False)
        out[:, :, j] = (fp - fe) / (2 * h)
    return out


def iteration_cost(elements: int, repeat: int) -> dict:
    model = blade_model(elements)
    problem = StaticProblem(model)
    red = reduce(model, 1.0)
    z, zt = red.basis, red.basis.T.tocsr()
    rng = np.random.default_rng(0)
    q = red.particular + z @ (1e-3 * rng.standard_normal(z.shape[1]))

    system = ReducedSystem(z, model.mesh.element_dofs)

    def iteration():  # what the solver does: blocks -> banded Z^T K Z -> LAPACK gbsv
        r, k = problem.residual_and_tangent(q, 1.0)
        return system.solve(k, -system.project(r))

    def sparse_iteration():
        r, k = problem.assembler.force_and_tangent(q)
        return spla.spsolve((zt @ k @ z).tocsc(), -(zt @ r))

    # a chart in which every element has its own pole, so every element converts its end phi
    poles = np.array([[np.sin(0.3 * e), 0.2, np.cos(0.3 * e)] for e in range(elements)])
    converting = Chart(model.mesh, poles)
    t_converting = best_of(lambda: problem.residual_and_tangent(q, 1.0, converting), repeat)
    t_assemble = best_of(lambda: problem.residual_and_tangent(q, 1.0), repeat)
    t_iter = best_of(iteration, repeat)
    t_sparse = best_of(sparse_iteration, repeat)
    t_fd = best_of(lambda: fd_element_tangents(model.mesh, q), max(1, repeat // 3))
    return {
        "bench": "statics_newton_iteration",
        "elements": elements,
        "unknowns": int(z.shape[1]),
        "seconds_per_iteration": t_iter,
        "seconds_assembly": t_assemble,
        "seconds_assembly_every_element_converting": t_converting,
        "baseline_scipy_sparse_seconds": t_sparse,
        "baseline_fd_tangent_seconds": t_fd + (t_iter - t_assemble),
        "speedup_vs_scipy_sparse": t_sparse / t_iter,
        "speedup_vs_fd_tangent": (t_fd + t_iter - t_assemble) / t_iter,
    }


def blade_solve() -> dict:
    model = blade_model(20)
    rk.solve_static(model, rk.StaticSettings(load_steps=5))  # compile and warm caches
    t = time.perf_counter()
    traj = rk.solve_static(model, rk.StaticSettings(load_steps=5))
    wall = time.perf_counter() - t
    tip = traj.sample("blade", [0.479]).positions[0]
    return {
        "bench": "blade_gravity_solve",
        "elements": 20,
        "wall_seconds": wall,
        "newton_iterations": int(sum(s["iterations"] for s in traj.steps)),
        "tip_deflection_m": float(-tip[2]),
        "paper_tip_deflection_m": 0.126,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[20, 200, 2000, 20000])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    print(json.dumps({"bench": "machine", "python": platform.python_version(), "processor": platform.machine()}))
    for n in args.sizes:
        print(json.dumps(iteration_cost(n, args.repeat if n < 20000 else 3)), flush=True)
    print(json.dumps(blade_solve()), flush=True)


if __name__ == "__main__":
    main()

"""Validation: convergence with the number of elements against closed forms.

Three studies, each a mesh sequence of one rod against a reference that does not call ropekit,
and writes into docs/validation/:

    convergence_elastica.csv / .png     (a) the cantilever under a dead tip load (the elastica),
                                        PL^2/EI = 1, 2, 5, 10: tip error against elements
    convergence_frequencies.csv / .png  (b) the first three bending frequencies of a cantilever
                                        against elements
    convergence_buckling.csv / .png     (c) the Euler buckling load of a pinned column against
                                        elements
    convergence_summary.json            the numbers quoted in convergence.md
    convergence.md                      the page: models, references, plots and measured rates

References (closed forms; the functions are those of tests/verification/references.py, loaded
from that file):

* (a) the inextensible elastica in elliptic integrals (Bisshopp & Drucker 1945; Mattiasson 1981,
  whose table of v/L and u/L it reproduces to five digits), and the extensible planar elastica
  of the same section by shooting (scipy DOP853 at rtol 1e-12), the continuum the element
  discretizes. The rod is slightly extensible, so the elliptic error levels off at the
  distance between the two references; the shooting error gives the rate.
* (b) the Euler-Bernoulli clamped-free beam: omega_n = (beta_n L)^2 sqrt(EI / (m L^4)), beta_n L
  the roots of cos x cosh x = -1 (1.8751, 4.6941, 7.8548), found by brentq. Frequencies of the
  model from ropekit's natural_frequencies about the unloaded state (consistent mass, the
  tangent at q = 0); the modes that bend in the weak plane are picked by their shapes.
* (c) Euler's load of the pinned-pinned column, P = pi^2 EI / L^2, and the same for this
  extensible model, P (1 - P / EA) = pi^2 EI / L^2 (the column first shortens by P / EA). The
  critical load is where the lowest eigenvalue of the reduced tangent at the compressed
  straight state crosses zero (brentq).

Observed rates are least-squares slopes of log(error) against log(elements)
(tests/verification/convergence.py) over the meshes named in FITS. About 5 s on 2 cores.
The figures need matplotlib (skipped with a note when it is missing).

    python scripts/validation/convergence.py [--out DIR]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # BLAS threads only add waiting on these small arrays

import argparse  # noqa: E402
import csv  # noqa: E402
import importlib.util  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

import ropekit as rk  # noqa: E402
from ropekit.solvers.modal import natural_frequencies, tangent_eigenvalues  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
OUT = ROOT / "docs" / "validation"
VERIFICATION = ROOT / "tests" / "verification"


def _module(name: str):
    """A helper module of tests/verification, loaded from its file (this script's own name,
    convergence, would shadow the one there on sys.path)."""
    spec = importlib.util.spec_from_file_location(f"verification_{name}", VERIFICATION / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


references = _module("references")
rates = _module("convergence")

# (a) the elastica: the rod of tests/verification/test_elastica.py
E_SOFT = 1e7  # Pa
L = 1.0  # m
ELASTICA_SECTION = rk.circle(0.01)  # L/d = 100
ALPHAS = (1.0, 2.0, 5.0, 10.0)  # P L^2 / EI
ELASTICA_MESHES = (2, 4, 8, 16, 32, 64)

# (b) the steel cantilever of tests/verification/dynamics_models.py, bending in its weak plane
STEEL = rk.Material.from_moduli(2.1e11, poisson_ratio=0.3, density=7850.0)
BEAM_SECTION = rk.rectangle(0.02, 0.01)  # 20 mm along iy, 10 mm along iz: weak-axis bending along z
MODES = 3
FREQUENCY_MESHES = (2, 4, 8, 16, 32, 64)
ROUND_OFF = 1e-7
"""Relative frequency errors below this are left out of the fits: the generalized eigenproblem
is conditioned by EA / EI (about 1e5 / m^2 here) and loses digits there (mode 1 at 64 elements
falls below the Euler-Bernoulli value, which a conforming Rayleigh-Ritz model cannot)."""

# (c) the pinned column of tests/verification/test_euler_buckling.py
COLUMN_SECTION = rk.circle(0.01)
BUCKLING_MESHES = (2, 4, 8, 16, 32, 64)

FITS = {"elastica": (8, 64), "frequencies": (4, 32), "buckling": (4, 32)}
"""The meshes (first, last) over which each study's rate is fitted: the coarsest meshes are
pre-asymptotic, the finest reach the round-off of the solve."""


def _in_fit(study: str, meshes) -> np.ndarray:
    low, high = FITS[study]
    return np.array([low <= n <= high for n in meshes])


def fitted(study: str, meshes, errors) -> float:
    keep = _in_fit(study, meshes) & (np.asarray(errors) > 0)
    return rates.fitted_rate(np.asarray(meshes)[keep], np.asarray(errors)[keep])


# ----------------------------------------------------------------------------- (a) elastica


def elastica_tip(elements: int, alpha: float) -> np.ndarray:
    """Tip position of the cantilever along x (clamped at 0, up z) under the dead load
    -alpha EI / L^2 along z, 5 load steps (one per unit of alpha beyond 5)."""
    ei = E_SOFT * ELASTICA_SECTION.i2
    model = rk.Model(
        [rk.Rod("r", rk.Line([0, 0, 0], [L, 0, 0], up=[0, 0, 1]), ELASTICA_SECTION,
                rk.Material.from_moduli(E_SOFT, poisson_ratio=0.3), elements)],
        [rk.Clamp("r", "start")],
        [rk.PointForce("r", "end", [0.0, 0.0, -alpha * ei / L**2])],
    )
    result = rk.solve_static(model, rk.StaticSettings(load_steps=max(5, int(alpha))))
    return result.sample("r", [L]).positions[0]


def elastica_study() -> dict:
    ei, ea = E_SOFT * ELASTICA_SECTION.i2, E_SOFT * ELASTICA_SECTION.area
    cases = []
    for alpha in ALPHAS:
        closed = references.elastica_tip_load(alpha)
        shot = references.planar_cantilever(L, ei, ea, tip_force=(0.0, -alpha * ei / L**2))
        elliptic_tip = np.array([closed["x"] * L, -closed["v"] * L])
        shooting_tip = np.array([shot["x"], shot["z"]])
        rows = []
        for n in ELASTICA_MESHES:
            tip = elastica_tip(n, alpha)
            xz = np.array([tip[0], tip[2]])
            rows.append({"elements": n, "x": float(tip[0]), "z": float(tip[2]),
                         "error_shooting": float(np.linalg.norm(xz - shooting_tip) / L),
                         "error_elliptic": float(np.linalg.norm(xz - elliptic_tip) / L)})
        errors = [r["error_shooting"] for r in rows]
        cases.append({
            "alpha": alpha,
            "tip_angle_deg": math.degrees(closed["theta0"]),
            "elliptic": {"u_over_L": closed["u"], "v_over_L": closed["v"]},
            "shooting": {"x_m": float(shot["x"]), "z_m": float(shot["z"])},
            "extensibility_gap": float(np.linalg.norm(shooting_tip - elliptic_tip) / L),
            "meshes": rows,
            "local_rates": rates.local_rates(ELASTICA_MESHES, errors).tolist(),
            "fitted_rate": fitted("elastica", ELASTICA_MESHES, errors),
        })
    published = {alpha: references.elastica_tip_load(alpha) for alpha in (1.0, 10.0)}
    return {
        "section": "circle d = 0.01 m (L/d = 100)", "youngs_modulus_Pa": E_SOFT, "length_m": L,
        "fit_meshes": FITS["elastica"], "cases": cases,
        # Mattiasson (1981), as quoted in tests/verification/test_elastica.py: v/L, u/L
        "mattiasson": [{"alpha": 1.0, "v_over_L": 0.30172, "u_over_L": 0.05643,
                        "elliptic_v": published[1.0]["v"], "elliptic_u": published[1.0]["u"]},
                       {"alpha": 10.0, "v_over_L": 0.81061, "u_over_L": 0.55500,
                        "elliptic_v": published[10.0]["v"], "elliptic_u": published[10.0]["u"]}],
    }


# ----------------------------------------------------------------------------- (b) frequencies


def cantilever(elements: int) -> rk.Model:
    rod = rk.Rod("beam", rk.Line([0, 0, 0], [L, 0, 0], up=[0, 0, 1]), BEAM_SECTION, STEEL, elements)
    return rk.Model([rod], [rk.Clamp("beam", "start")])


def weak_plane_frequencies(elements: int) -> np.ndarray:
    """The lowest MODES frequencies [Hz] of the modes that move the nodes along z (bending about
    the weak axis), about the unloaded state."""
    model = cantilever(elements)
    freq, shapes = natural_frequencies(model, np.zeros(model.mesh.dof_count), count=model.mesh.dof_count)
    nodes = range(model.rods[0].node_count)
    w = [model.mesh.node_dofs(0, j)[2] for j in nodes]
    v = [model.mesh.node_dofs(0, j)[1] for j in nodes]
    u = [model.mesh.node_dofs(0, j)[0] for j in nodes]
    picked = [k for k in range(len(freq))
              if np.linalg.norm(shapes[w, k]) > 10.0 * max(np.linalg.norm(shapes[v, k]), np.linalg.norm(shapes[u, k]))]
    return freq[picked][:MODES]


def frequency_study() -> dict:
    ei, m = STEEL.youngs_modulus * BEAM_SECTION.i2, STEEL.density * BEAM_SECTION.area
    roots = references.cantilever_roots(MODES)
    exact = roots**2 * math.sqrt(ei / (m * L**4)) / (2.0 * math.pi)
    rows = []
    for n in FREQUENCY_MESHES:
        f = weak_plane_frequencies(n)
        if len(f) < MODES:
            raise RuntimeError(f"{n} elements: only {len(f)} weak-plane bending modes found")
        rows.append({"elements": n, "hz": f.tolist(), "relative_error": (f / exact - 1.0).tolist()})
    modes = []
    for k in range(MODES):
        errors = np.array([r["relative_error"][k] for r in rows])
        usable = errors > ROUND_OFF
        keep = _in_fit("frequencies", FREQUENCY_MESHES) & usable
        modes.append({
            "mode": k + 1, "beta_L": float(roots[k]), "euler_bernoulli_hz": float(exact[k]),
            "fitted_rate": rates.fitted_rate(np.asarray(FREQUENCY_MESHES)[keep], errors[keep]),
            "upper_bound_everywhere": bool(np.all(errors > -ROUND_OFF)),
        })
    return {"section": "rectangle 20 x 10 mm, bending about the weak axis", "material": "steel, E = 210 GPa, "
            "rho = 7850 kg/m^3", "length_m": L, "fit_meshes": FITS["frequencies"], "round_off": ROUND_OFF,
            "modes": modes, "meshes": rows}


# ----------------------------------------------------------------------------- (c) buckling


def lowest_eigenvalue(elements: int, load: float) -> float:
    """Lowest eigenvalue of the reduced tangent at the straight equilibrium under the axial end
    load: pinned at the start, the end free to slide along the axis only, no spin about it."""
    model = rk.Model(
        [rk.Rod("c", rk.Line([0, 0, 0], [L, 0, 0], up=[0, 0, 1]), COLUMN_SECTION,
                rk.Material.from_moduli(E_SOFT, poisson_ratio=0.3), elements)],
        [rk.Pin("c", "start"), rk.Fix("c", "end", {"v": 0.0, "w": 0.0}), rk.Fix("c", "start", {"phi": 0.0})],
        [rk.PointForce("c", "end", [-load, 0.0, 0.0])],
    )
    result = rk.solve_static(model, rk.StaticSettings(load_steps=1))
    return float(tangent_eigenvalues(model, result.q[-1], 1.0, 3)[0])


def buckling_study() -> dict:
    ei, ea = E_SOFT * COLUMN_SECTION.i2, E_SOFT * COLUMN_SECTION.area
    euler = math.pi**2 * ei / L**2
    extensible = 0.5 * ea * (1.0 - math.sqrt(1.0 - 4.0 * euler / ea))
    rows = []
    for n in BUCKLING_MESHES:
        critical = brentq(lambda p, n=n: lowest_eigenvalue(n, p), 0.8 * euler, 1.6 * euler,
                          xtol=1e-13 * euler, rtol=1e-14)
        rows.append({"elements": n, "critical_N": critical,
                     "error_extensible": critical / extensible - 1.0, "error_euler": critical / euler - 1.0,
                     "leading_term": (math.pi / n) ** 4 / 720.0})
    errors = [r["error_extensible"] for r in rows]
    return {"section": "circle d = 0.01 m (L/d = 100)", "youngs_modulus_Pa": E_SOFT, "length_m": L,
            "euler_N": euler, "extensible_N": extensible, "extensible_shift": extensible / euler - 1.0,
            "fit_meshes": FITS["buckling"], "meshes": rows,
            "local_rates": rates.local_rates(BUCKLING_MESHES, errors).tolist(),
            "fitted_rate": fitted("buckling", BUCKLING_MESHES, errors)}


# ----------------------------------------------------------------------------- files


def write_csv(path: Path, header, rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def write_tables(out: Path, elastica: dict, frequencies: dict, buckling: dict) -> None:
    write_csv(out / "convergence_elastica.csv",
              ["alpha", "elements", "tip_x_m", "tip_z_m", "error_vs_shooting_over_L", "error_vs_elliptic_over_L"],
              [[c["alpha"], r["elements"], f"{r['x']:.12f}", f"{r['z']:.12f}", f"{r['error_shooting']:.6e}",
                f"{r['error_elliptic']:.6e}"] for c in elastica["cases"] for r in c["meshes"]])
    write_csv(out / "convergence_frequencies.csv",
              ["elements"] + [f"f{k + 1}_hz" for k in range(MODES)] + [f"f{k + 1}_relative_error" for k in range(MODES)],
              [[r["elements"], *(f"{f:.9f}" for f in r["hz"]), *(f"{e:.6e}" for e in r["relative_error"])]
               for r in frequencies["meshes"]])
    write_csv(out / "convergence_buckling.csv",
              ["elements", "critical_load_N", "error_vs_extensible", "error_vs_euler", "leading_term_pi4h4_720"],
              [[r["elements"], f"{r['critical_N']:.12e}", f"{r['error_extensible']:.6e}", f"{r['error_euler']:.6e}",
                f"{r['leading_term']:.6e}"] for r in buckling["meshes"]])


def _element_axis(ax, meshes) -> None:
    """Plain integer ticks at the meshes on a log x axis."""
    from matplotlib.ticker import NullFormatter, NullLocator

    ax.set_xticks(list(meshes))
    ax.set_xticklabels([str(n) for n in meshes])
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("elements")


def _slope_guide(ax, meshes, start_error, rate, **style) -> None:
    n = np.array([meshes[0], meshes[-1]], dtype=float)
    ax.plot(n, start_error * (n / n[0]) ** -rate, **style)


def figures(out: Path, elastica: dict, frequencies: dict, buckling: dict) -> bool:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: figures skipped", file=sys.stderr)
        return False
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")

    fig, ax = plt.subplots(figsize=(7, 5))
    for colour, case in zip(colours, elastica["cases"]):
        n = [r["elements"] for r in case["meshes"]]
        ax.loglog(n, [r["error_shooting"] for r in case["meshes"]], "o-", color=colour,
                  label=f"PL²/EI = {case['alpha']:g}: vs extensible elastica (rate {case['fitted_rate']:.2f})")
        ax.loglog(n, [r["error_elliptic"] for r in case["meshes"]], "s--", mfc="none", color=colour, alpha=0.8,
                  label=f"PL²/EI = {case['alpha']:g}: vs elliptic closed form")
        ax.axhline(case["extensibility_gap"], color=colour, lw=0.8, ls=":")
    first = elastica["cases"][0]["meshes"]
    _slope_guide(ax, [8, 64], first[2]["error_shooting"] * 3, 4.0, color="grey", lw=1, ls="-.", label="slope 4")
    _element_axis(ax, ELASTICA_MESHES)
    ax.set_ylabel("tip position error / L")
    ax.set_title("(a) Elastica: cantilever under a dead tip load (L/d = 100)")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=6.5, loc="lower left")
    ax.text(0.98, 0.98, "dotted: distance between the two references\n(the rod's extensibility)",
            transform=ax.transAxes, ha="right", va="top", fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "convergence_elastica.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 5))
    n = np.array([r["elements"] for r in frequencies["meshes"]])
    for k, (colour, mode) in enumerate(zip(colours, frequencies["modes"])):
        errors = np.array([r["relative_error"][k] for r in frequencies["meshes"]])
        good = errors > ROUND_OFF
        ax.loglog(n[good], errors[good], "o-", color=colour,
                  label=f"mode {k + 1}, {mode['euler_bernoulli_hz']:.3f} Hz (rate {mode['fitted_rate']:.2f})")
        if not good.all():
            ax.loglog(n[~good], np.abs(errors[~good]), "x", color=colour, ms=8,
                      label=f"mode {k + 1}: |error| at the round-off floor")
    ax.axhline(ROUND_OFF, color="grey", lw=0.8, ls=":")
    _slope_guide(ax, [4, 64], frequencies["meshes"][1]["relative_error"][0] * 3, 4.0, color="grey", lw=1, ls="-.",
                 label="slope 4")
    _element_axis(ax, FREQUENCY_MESHES)
    ax.set_ylabel("relative frequency error (model / Euler-Bernoulli - 1)")
    ax.set_title("(b) Cantilever bending frequencies (steel, 20 x 10 mm, weak axis)")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(out / "convergence_frequencies.png", dpi=130)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 5))
    n = [r["elements"] for r in buckling["meshes"]]
    ax.loglog(n, [r["error_extensible"] for r in buckling["meshes"]], "o-", color="tab:blue",
              label=f"vs extensible closed form (rate {buckling['fitted_rate']:.2f})")
    ax.loglog(n, [r["error_euler"] for r in buckling["meshes"]], "s--", mfc="none", color="tab:orange",
              label="vs Euler, pi² EI / L²")
    ax.loglog(n, [r["leading_term"] for r in buckling["meshes"]], ":", color="grey", label="(pi h / L)⁴ / 720")
    ax.axhline(buckling["extensible_shift"], color="tab:orange", lw=0.8, ls=":")
    _element_axis(ax, BUCKLING_MESHES)
    ax.set_ylabel("relative error of the critical load")
    ax.set_title("(c) Euler buckling of a pinned column (L/d = 100)")
    ax.grid(which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    fig.tight_layout()
    fig.savefig(out / "convergence_buckling.png", dpi=130)
    plt.close(fig)
    return True


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _below_gap(elastica: dict) -> str:
    """The meshes from which the discretization error is below the extensibility gap, per case."""
    firsts = []
    for c in elastica["cases"]:
        below = [r["elements"] for r in c["meshes"] if r["error_shooting"] < c["extensibility_gap"]]
        firsts.append(below[0] if below else None)
    known = sorted({n for n in firsts if n is not None})
    return " to ".join(str(n) for n in (known[0], known[-1])) if len(known) > 1 else (str(known[0]) if known else "-")


def _term_match(buckling: dict) -> float:
    """Largest relative difference between the error and (pi h / L)^4 / 720 over the fitted meshes."""
    keep = _in_fit("buckling", [r["elements"] for r in buckling["meshes"]])
    return max(abs(r["error_extensible"] / r["leading_term"] - 1.0) for r, k in zip(buckling["meshes"], keep) if k)


def page(summary: dict, with_figures: bool) -> str:
    """convergence.md, every number from `summary`."""
    el, fr, bu = summary["elastica"], summary["frequencies"], summary["buckling"]
    lines = [
        "# Validation: convergence with the number of elements",
        "",
        "<!-- written by scripts/validation/convergence.py; run it again rather than editing this page -->",
        "",
        "Three mesh sequences of one rod each against closed forms, made by",
        "",
        "```bash",
        "python scripts/validation/convergence.py     # writes everything below into docs/validation/",
        "```",
        "",
        f"Measured at commit {summary['commit']} on {summary['machine']}, Python {summary['python']}, "
        f"numpy {summary['numpy']}, in {summary['wall_seconds']:.1f} s. The observed rate is the "
        "least-squares slope of log(error) against log(elements) over the meshes named under each "
        "study (the coarsest are pre-asymptotic, the finest reach the round-off of the solve).",
        "",
        "| file | contents |",
        "|---|---|",
        "| `convergence_elastica.csv`, `.png` | (a) tip positions and errors of the elastica, every PL^2/EI and mesh |",
        "| `convergence_frequencies.csv`, `.png` | (b) the first three bending frequencies and their errors, every mesh |",
        "| `convergence_buckling.csv`, `.png` | (c) the critical load and its errors, every mesh |",
        "| `convergence_summary.json` | the numbers quoted here |",
        "",
        "## (a) The elastica: a cantilever under a dead tip load",
        "",
        f"A straight cantilever, L = {el['length_m']:g} m, solid circle d = 10 mm (L/d = 100), "
        f"E = {el['youngs_modulus_Pa']:.0e} Pa, nu = 0.3, clamped at s = 0, under a dead tip load P "
        "normal to it (the model of `tests/verification/test_elastica.py`).",
        "",
        "References: the inextensible elastica in elliptic integrals (Bisshopp & Drucker 1945; "
        "Mattiasson 1981), `references.elastica_tip_load`; and the extensible planar elastica of the "
        "same section by shooting (scipy DOP853, rtol 1e-12), `references.planar_cantilever`, the "
        "continuum the element discretizes. The rod stretches by P/EA, so against the elliptic form "
        "the error levels off at the distance between the two references (dotted lines); against "
        "the extensible elastica it keeps falling, and that gives the rate. The elliptic form itself "
        "reproduces Mattiasson's table:",
        "",
        "| PL^2/EI | v/L, Mattiasson | v/L, elliptic | u/L, Mattiasson | u/L, elliptic |",
        "|---:|---:|---:|---:|---:|",
    ]
    for m in el["mattiasson"]:
        lines.append(f"| {m['alpha']:g} | {m['v_over_L']:.5f} | {m['elliptic_v']:.6f} | {m['u_over_L']:.5f} | "
                     f"{m['elliptic_u']:.6f} |")
    lines += ["", *( ["![elastica convergence](convergence_elastica.png)", ""] if with_figures else []),
              f"Tip error / L (Euclidean, in the plane of bending); rates fitted over "
              f"{el['fit_meshes'][0]}..{el['fit_meshes'][1]} elements:", ""]
    header = "| PL^2/EI | tip angle | gap between references |" + "".join(
        f" {r['elements']} el. |" for r in el["cases"][0]["meshes"]) + " fitted rate |"
    lines += [header, "|---:|---:|---:|" + "---:|" * len(el["cases"][0]["meshes"]) + "---:|"]
    for c in el["cases"]:
        lines.append(f"| {c['alpha']:g} | {c['tip_angle_deg']:.1f} deg | {c['extensibility_gap']:.2e} |" + "".join(
            f" {r['error_shooting']:.2e} |" for r in c["meshes"]) + f" **{c['fitted_rate']:.2f}** |")
    lines += ["", "Against the elliptic closed form:", "",
              "| PL^2/EI |" + "".join(f" {r['elements']} el. |" for r in el["cases"][0]["meshes"]),
              "|---:|" + "---:|" * len(el["cases"][0]["meshes"])]
    for c in el["cases"]:
        lines.append(f"| {c['alpha']:g} |" + "".join(f" {r['error_elliptic']:.2e} |" for r in c["meshes"]))
    lowest = min(c["fitted_rate"] for c in el["cases"])
    lines += ["",
              f"The tip converges at h^{lowest:.1f} or faster, above the h^4 of the cubic Hermite interpolation "
              "that `test_elastica_tip_error_converges_at_fourth_order` asks for (rate at least 3.7 over 5..80 "
              "elements): the tip is a node, and nodal values of Hermite elements converge faster than the "
              "interpolation between them. Against the elliptic form the error stops falling once the "
              "discretization error drops below the gap between the references (from "
              f"{_below_gap(el)} elements on): what is left is the rod's extensibility, not the mesh.", "",
              "## (b) Bending frequencies of a cantilever", "",
              f"A steel cantilever (E = 210 GPa, nu = 0.3, rho = 7850 kg/m^3), L = {fr['length_m']:g} m, "
              "rectangle 20 x 10 mm, bending about its weak axis (the model of "
              "`tests/verification/dynamics_models.py`). Frequencies from `ropekit.solvers.modal."
              "natural_frequencies` about the unloaded state (consistent mass); the modes that bend in the "
              "weak plane are picked by their shapes.", "",
              "Reference: the Euler-Bernoulli clamped-free beam, f_n = (beta_n L)^2 sqrt(EI / (m L^4)) / (2 pi), "
              "beta_n L the roots of cos x cosh x = -1, `references.cantilever_roots`. The element has no "
              "rotary inertia of bending, as Euler-Bernoulli.", ""]
    if with_figures:
        lines += ["![frequency convergence](convergence_frequencies.png)", ""]
    lines += ["| mode | beta_n L | Euler-Bernoulli [Hz] |" + "".join(f" {r['elements']} el. |" for r in fr["meshes"])
              + " fitted rate |",
              "|---:|---:|---:|" + "---:|" * len(fr["meshes"]) + "---:|"]
    for k, m in enumerate(fr["modes"]):
        lines.append(f"| {m['mode']} | {m['beta_L']:.4f} | {m['euler_bernoulli_hz']:.4f} |" + "".join(
            f" {r['relative_error'][k]:.2e} |" for r in fr["meshes"]) + f" **{m['fitted_rate']:.2f}** |")
    lines += ["",
              f"Relative errors (model / Euler-Bernoulli - 1); rates fitted over {fr['fit_meshes'][0]}.."
              f"{fr['fit_meshes'][1]} elements, errors below {fr['round_off']:.0e} left out: the eigenproblem "
              "is conditioned by EA / EI and loses digits there. Above that floor every frequency lies above "
              "the continuum's, as a conforming model with a consistent mass must (a Rayleigh-Ritz upper "
              "bound), and the rate is the h^4 of the eigenvalues of cubic Hermite beam elements. "
              "`test_dynamics_free_vibration.py` checks the same beam in a simulation (12 elements, 0.5%) and "
              "`test_rotor_spinup.py` the frequencies of the rotor blade (20 elements, 1e-4).", "",
              "## (c) Euler buckling of a pinned column", "",
              f"A straight column, L = {bu['length_m']:g} m, solid circle d = 10 mm, E = {bu['youngs_modulus_Pa']:.0e}"
              " Pa, pinned at s = 0, the end s = L free to slide along the axis only, under a compressive end "
              "load P (the model of `tests/verification/test_euler_buckling.py`). The critical load is where the "
              "lowest eigenvalue of the reduced tangent at the compressed straight state crosses zero "
              "(`ropekit.solvers.modal.tangent_eigenvalues`, brentq).", "",
              f"References: Euler's load pi^2 EI / L^2 = {bu['euler_N']:.6f} N, and the load of this extensible "
              f"model, P (1 - P/EA) = pi^2 EI / L^2, P = {bu['extensible_N']:.6f} N ({bu['extensible_shift']:.2e} "
              "above Euler's): the column shortens by P/EA before it buckles. Against Euler's load the error "
              "levels off at that shift.", ""]
    if with_figures:
        lines += ["![buckling convergence](convergence_buckling.png)", ""]
    lines += ["| elements | critical load [N] | error vs extensible | error vs Euler | (pi h / L)^4 / 720 |",
              "|---:|---:|---:|---:|---:|"]
    for r in bu["meshes"]:
        lines.append(f"| {r['elements']} | {r['critical_N']:.9f} | {r['error_extensible']:.3e} | "
                     f"{r['error_euler']:.3e} | {r['leading_term']:.3e} |")
    lines += ["",
              f"Fitted rate over {bu['fit_meshes'][0]}..{bu['fit_meshes'][1]} elements: "
              f"**{bu['fitted_rate']:.2f}**. The error follows the leading term (pi h / L)^4 / 720 that "
              f"`test_euler_buckling.py` quotes, within {100 * _term_match(bu):.1f}% over those meshes; at "
              f"{bu['meshes'][-1]['elements']} elements it is near the accuracy of the static solve and of "
              "the eigenvalue.", "",
              "## Rates at a glance", "",
              "| study | reference | fitted rate |", "|---|---|---:|"]
    for c in el["cases"]:
        lines.append(f"| (a) elastica, PL^2/EI = {c['alpha']:g}, tip | extensible elastica (shooting) | "
                     f"{c['fitted_rate']:.2f} |")
    for m in fr["modes"]:
        lines.append(f"| (b) cantilever, mode {m['mode']} | Euler-Bernoulli | {m['fitted_rate']:.2f} |")
    lines.append(f"| (c) pinned column, critical load | Euler, extensible | {bu['fitted_rate']:.2f} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    elastica, frequencies, buckling = elastica_study(), frequency_study(), buckling_study()
    wall = time.perf_counter() - start
    summary = {
        "commit": _commit(), "machine": f"{os.cpu_count()}-core {platform.machine()}",
        "python": platform.python_version(), "numpy": np.__version__, "wall_seconds": wall,
        "elastica": elastica, "frequencies": frequencies, "buckling": buckling,
    }
    write_tables(args.out, elastica, frequencies, buckling)
    (args.out / "convergence_summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    with_figures = figures(args.out, elastica, frequencies, buckling)
    (args.out / "convergence.md").write_text(page(summary, with_figures))
    print(json.dumps({"wall_seconds": round(wall, 2),
                      "elastica_rates": {c["alpha"]: round(c["fitted_rate"], 2) for c in elastica["cases"]},
                      "frequency_rates": [round(m["fitted_rate"], 2) for m in frequencies["modes"]],
                      "buckling_rate": round(buckling["fitted_rate"], 2)}))


if __name__ == "__main__":
    main()

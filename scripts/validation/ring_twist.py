"""Validation: the ring twisted into three rings (Duan, Li & Pai 2013, Section 5.1, Figs. 4-6).

Runs assets/scenes/ring_twist.toml (the half ring of pi R = 800 mm, 240 elements, twisted from
0 to 180 degrees by arc-length continuation) and the multiple-shooting solution of the same
rod (Eq. 26a, 30 shooting points, the paper's 2.5-degree steps), and writes into
docs/validation/:

    ring_twist_forces.csv / .png       F1, F2, F3 and M1, M2, M3 at theta = pi against alpha3
                                       (Fig. 5): shooting (lines), finite elements (markers)
    ring_twist_shapes.csv / .png       the whole ring (the half ring and its image under the
                                       half turn about the diameter, Eq. 29) at 0, 30, ..., 180
                                       degrees with its projections on the ab, ac and bc planes
                                       (Fig. 6)
    ring_twist_convergence.csv         the largest differences from shooting along the path at
                                       20, 40, 80 and 240 elements
    ring_twist_summary.json            the numbers quoted in ring_twist.md

The shapes are those of shooting at the listed angles; the finite-element nodes at the same
angles (the path run again with `stops` there) are written beside them. The
figures need matplotlib (skipped with a note when it is missing).

    python scripts/validation/ring_twist.py [--scene PATH] [--out DIR]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # BLAS threads only add waiting on these small arrays

import argparse  # noqa: E402
import csv  # noqa: E402
import dataclasses  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

import ropekit as rk  # noqa: E402
from ropekit.scene import load_scene  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "assets" / "scenes" / "ring_twist.toml"
OUT = ROOT / "docs" / "validation"
SHAPES = (0, 30, 60, 90, 110, 120, 130, 140, 150, 160, 170, 180)  # degrees, Fig. 6
MESHES = (20, 40, 80)


def with_elements(model, elements: int):
    rod = dataclasses.replace(model.rods[0], elements=elements)
    return rk.Model([rod], model.constraints, model.loads, model.gravity, model.name)


def end_differences(model, fe, shooting) -> dict:
    """Largest |FE - shooting| over the path at theta = pi: forces, moments, the sliding point."""
    end = model.rods[0].length
    df = dm = dx = 0.0
    for i in range(len(fe)):
        f, e = fe.sample("ring", [end], frame=i), shooting.end(i)
        df = max(df, float(np.abs(f.forces[0] - e["forces"][0]).max()))
        dm = max(dm, float(np.abs(f.moments[0] - e["moments"][0]).max()))
        dx = max(dx, float(np.linalg.norm(f.positions[0] - e["positions"][0])))
    return {"force_N": df, "moment_Nm": dm, "slide_mm": 1e3 * dx}


def whole_ring(half: np.ndarray) -> np.ndarray:
    """The half ring (theta in [0, pi]) and its image under the half turn about the diameter
    (the x axis), theta in [pi, 2 pi]: the symmetry of Eq. 29."""
    other = half[::-1] * np.array([1.0, -1.0, -1.0])
    return np.concatenate([half, other[1:]])


def write_csv(path: Path, header, rows) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def figures(out: Path, sweep, fe, model, shapes) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: figures skipped", file=sys.stderr)
        return
    end = model.rods[0].length
    alpha = 180.0 * sweep.load_factors
    ends = np.array([sweep.end(i)["forces"][0].tolist() + sweep.end(i)["moments"][0].tolist()
                     for i in range(len(alpha))])
    fe_alpha = 180.0 * fe.time
    fe_ends = np.array([np.concatenate([f.forces[0], f.moments[0]])
                        for f in (fe.sample("ring", [end], frame=i) for i in range(len(fe)))])
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    colours = ("tab:blue", "tab:orange", "tab:green")
    for panel, (ax, unit, name) in enumerate(zip(axes, ("N", "N m"), ("F", "M"))):
        for c in range(3):
            k = 3 * panel + c
            ax.plot(alpha, ends[:, k], color=colours[c], label=f"{name}{c + 1} shooting")
            ax.plot(fe_alpha, fe_ends[:, k], "o", ms=3.5, mfc="none", color=colours[c], label=f"{name}{c + 1} FE")
        ax.set_xlabel("alpha3 [deg]")
        ax.set_ylabel(f"{name} at theta = pi [{unit}]")
        ax.set_xticks(range(0, 181, 30))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    axes[0].set_title("Internal forces at theta = pi (Fig. 5a)")
    axes[1].set_title("Internal moments at theta = pi (Fig. 5b)")
    fig.tight_layout()
    fig.savefig(out / "ring_twist_forces.png", dpi=130)
    plt.close(fig)

    fig = plt.figure(figsize=(9, 2.3 * len(SHAPES)))
    lim = 0.3
    for row, (angle, (ring, nodes)) in enumerate(zip(SHAPES, shapes)):
        ax = fig.add_subplot(len(SHAPES), 4, 4 * row + 1, projection="3d")
        ax.plot(*ring.T, lw=1.2)
        ax.set_xlim(-lim, lim), ax.set_ylim(-lim, lim), ax.set_zlim(-lim, lim)
        ax.set_xticks([]), ax.set_yticks([]), ax.set_zticks([])
        ax.set_title(f"alpha3 = {angle} deg", fontsize=8)
        for col, (i, j, name) in enumerate(((0, 1, "ab"), (0, 2, "ac"), (1, 2, "bc"))):
            ax = fig.add_subplot(len(SHAPES), 4, 4 * row + 2 + col)
            ax.plot(ring[:, i], ring[:, j], lw=1.2)
            ax.plot(nodes[::10, i], nodes[::10, j], ".", ms=2.5, color="tab:red")
            ax.set_xlim(-lim, lim), ax.set_ylim(-lim, lim)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
            if row == 0:
                ax.set_title(f"{name} plane", fontsize=8)
    fig.suptitle("Deformed ring and its projections (Fig. 6): shooting (lines), FE nodes (dots, every 10th, half ring)",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.99))
    fig.savefig(out / "ring_twist_shapes.png", dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, default=SCENE)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    scene = load_scene(args.scene)
    model, settings = scene.model, scene.analysis.settings
    rod = model.rods[0]
    radius = rod.centerline.radius
    ei = rod.material.youngs_modulus * rod.section.i2

    start = time.perf_counter()
    fe = rk.solve_arclength(model, settings)
    fe_seconds = time.perf_counter() - start
    # the same path landing on the angles of Fig. 6 too (they add points, not accuracy)
    stops = tuple(a / 180.0 for a in SHAPES if 0 < a < 180)
    fe = rk.solve_arclength(model, dataclasses.replace(settings, stops=stops))
    sweep = rk.solve_shooting(model)  # 0, 2.5, ..., 180 degrees
    along = rk.solve_shooting(model, fe.time)
    shipped = end_differences(model, fe, along)

    convergence = []
    for n in MESHES:
        m = with_elements(model, n)
        path = rk.solve_arclength(m, settings)
        convergence.append({"elements": n, **end_differences(m, path, rk.solve_shooting(m, path.time))})
    convergence.append({"elements": rod.elements, **shipped})
    write_csv(args.out / "ring_twist_convergence.csv", ["elements", "max_dF_N", "max_dM_Nm", "max_dx_mm"],
              [[c["elements"], f"{c['force_N']:.5f}", f"{c['moment_Nm']:.5f}", f"{c['slide_mm']:.5f}"]
               for c in convergence])

    rows = []
    for i, lam in enumerate(sweep.load_factors):
        e = sweep.end(i)
        rows.append(["shooting", f"{180 * lam:.4f}", *(f"{v:.6f}" for v in np.concatenate(
            [e["forces"][0], e["moments"][0], e["positions"][0]]))])
    for i, lam in enumerate(fe.time):
        f = fe.sample("ring", [rod.length], frame=i)
        rows.append(["fe", f"{180 * lam:.4f}", *(f"{v:.6f}" for v in np.concatenate(
            [f.forces[0], f.moments[0], f.positions[0]]))])
    write_csv(args.out / "ring_twist_forces.csv",
              ["solver", "alpha3_deg", "F1_N", "F2_N", "F3_N", "M1_Nm", "M2_Nm", "M3_Nm", "x_m", "y_m", "z_m"], rows)

    shape_path = rk.solve_shooting(model, np.array(SHAPES) / 180.0)
    s = np.linspace(0.0, rod.length, 121)
    shapes, rows = [], []
    for k, angle in enumerate(SHAPES):
        ring = whole_ring(shape_path.sample(k, s)["positions"])
        nodes = fe.sample("ring", frame=int(np.argmin(np.abs(fe.time - angle / 180.0)))).positions
        shapes.append((ring, nodes))
        rows += [["shooting", angle, f"{t:.6f}", *(f"{v:.6f}" for v in p)]
                 for t, p in zip(np.concatenate([s, 2 * rod.length - s[::-1][1:]]) / radius, ring)]
        rows += [["fe", angle, f"{t:.6f}", *(f"{v:.6f}" for v in p)] for t, p in zip(rod.node_s / radius, nodes)]
    write_csv(args.out / "ring_twist_shapes.csv", ["solver", "alpha3_deg", "theta_rad", "x_m", "y_m", "z_m"], rows)

    last = fe.sample("ring", [rod.length])
    closed = {"M2_Nm": 2 * ei / radius, "x_end_m": radius / 3, "slide_m": 4 * radius / 3}
    summary = {
        "scene": str(args.scene.relative_to(ROOT)) if args.scene.is_relative_to(ROOT) else str(args.scene),
        "elements": rod.elements,
        "path_points": len(fe),
        "reanchors": fe.reanchors,
        "negative_eigenvalues_max": int(np.max(fe.series["stability/negative"])),
        "fe_seconds": fe_seconds,
        "shooting_sweep_seconds": sweep.wall_seconds,
        "shooting_steps": len(sweep.load_factors) - 1,
        "shooting_iterations_mean": float(np.mean(sweep.iterations[1:])),
        "fe_vs_shooting_along_path": shipped,
        "convergence": convergence,
        "trifold_closed_form": closed,
        "trifold_shooting": {"M": sweep.end(-1)["moments"][0], "F": sweep.end(-1)["forces"][0],
                             "x_end_m": float(sweep.end(-1)["positions"][0, 0])},
        "trifold_fe": {"M": last.moments[0], "F": last.forces[0], "x_end_m": float(last.positions[0, 0]),
                       "M2_relative_error": float(last.moments[0, 1] / closed["M2_Nm"] - 1.0)},
    }
    (args.out / "ring_twist_summary.json").write_text(json.dumps(summary, indent=2, default=lambda v: np.asarray(v).tolist()) + "\n")
    figures(args.out, sweep, fe, model, shapes)
    print(json.dumps({k: summary[k] for k in ("fe_seconds", "shooting_sweep_seconds", "fe_vs_shooting_along_path",
                                              "trifold_fe")}, default=lambda v: np.asarray(v).tolist()))


if __name__ == "__main__":
    main()

"""Benchmark of the ring twisted into three rings (Duan, Li & Pai 2013, Section 5.1).

Prints one JSON object: the wall time of the finite-element arc-length path from 0 to 180
degrees (assets/scenes/ring_twist.toml, 240 elements) beside load-controlled Newton on the same
model in the paper's 2.5-degree steps (it works here, with cut-backs), and the wall time of the
multiple-shooting sweep (30 shooting points, 72 steps of 2.5 degrees, as the paper's 25 s in
MATLAB on a 2.26 GHz laptop) beside the same sweep integrating segment by segment (one
scipy.integrate.solve_ivp per segment) instead of all segments as one system. Each is timed
after a warm-up (numba compilation), best of --repeat.

BLAS is held to one thread (OPENBLAS_NUM_THREADS, unless already set): the integrator's
vectors have ~10^4 entries, for which threads only add synchronization, and on a shared
2-core machine they made the sweep 4 to 6 times slower.

    python scripts/bench/ring.py [--repeat N] [--skip-baselines]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

import ropekit as rk  # noqa: E402
from ropekit.scene import load_scene  # noqa: E402
from ropekit.solvers import shooting  # noqa: E402

SCENE = Path(__file__).resolve().parents[2] / "assets" / "scenes" / "ring_twist.toml"


class SegmentBySegment(shooting._Shooter):
    """The same multiple shooting, integrating each segment (with its perturbations) on its own."""

    def flow(self, x, with_jacobian):
        n, h = self.n, self.problem.length / self.n
        ends, jacs = [], []
        for j in range(n):
            start = np.repeat(x[j][None], shooting.STATE + 1, axis=0) if with_jacobian else x[j][None]
            if with_jacobian:
                start[1:] += np.diag(self.delta)
            rows = len(start)
            s0 = self.s[j]

            def fun(tau, flat, s0=s0):
                return self.ode.rhs(np.full(rows, s0 + tau), flat.reshape(-1, shooting.STATE)).ravel()

            sol = solve_ivp(fun, (0.0, h), start.ravel(), method=self.settings.method, rtol=self.settings.rtol,
                            atol=np.tile(self.settings.rtol * self.ode.scale, rows))
            end = sol.y[:, -1].reshape(rows, shooting.STATE)
            ends.append(end[0])
            if with_jacobian:
                jacs.append(((end[1:] - end[:1]) / self.delta[:, None]).T)
        return np.array(ends), (np.array(jacs) if with_jacobian else None)


def sweep_with(shooter_class, problem, lams):
    original = shooting._Shooter
    shooting._Shooter = shooter_class
    try:
        return shooting.solve_shooting(problem, lams)
    finally:
        shooting._Shooter = original


def best(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return min(times), out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--skip-baselines", action="store_true")
    args = parser.parse_args()
    scene = load_scene(SCENE)
    model, settings = scene.model, scene.analysis.settings
    lams = np.linspace(0.0, 1.0, 73)
    small = rk.Model([rk.Rod("ring", model.rods[0].centerline, model.rods[0].section, model.rods[0].material, 24)],
                     model.constraints)
    rk.solve_arclength(small, settings)  # warm-up: numba kernels
    rk.solve_shooting(small, lams[:3])

    fe_seconds, fe = best(lambda: rk.solve_arclength(model, settings), args.repeat)
    shoot_seconds, sweep = best(lambda: rk.solve_shooting(model, lams), args.repeat)
    out = {
        "machine": platform.processor() or platform.machine(), "cores": os.cpu_count(),
        "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
        "elements": model.rods[0].elements,
        "fe_arclength": {"seconds": round(fe_seconds, 3), "points": len(fe),
                         "iterations": int(sum(s["iterations"] for s in fe.steps)), "goal_seconds": 2.0},
        "shooting_sweep": {"seconds": round(shoot_seconds, 3), "steps": len(lams) - 1, "points": 30,
                           "newton_iterations": int(sum(sweep.iterations)), "goal_seconds": 5.0,
                           "paper_matlab_seconds": 25.0},
    }
    if not args.skip_baselines:
        t = time.perf_counter()
        static = rk.solve_static(model, rk.StaticSettings(load_steps=72, chart=settings.chart))
        out["baseline_fe_load_control"] = {"seconds": round(time.perf_counter() - t, 3), "steps": len(static) - 1,
                                           "iterations": int(sum(s.get("iterations", 0) for s in static.steps))}
        t = time.perf_counter()
        plain = sweep_with(SegmentBySegment, shooting.problem_from_model(model), lams)
        out["baseline_shooting_segment_by_segment"] = {
            "seconds": round(time.perf_counter() - t, 3),
            "same_result": bool(np.allclose(plain.states[-1], sweep.states[-1], rtol=0, atol=1e-7))}
    print(json.dumps(out))


if __name__ == "__main__":
    main()

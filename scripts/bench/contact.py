"""Contact benchmark: piles of ropes falling into a walled box and settling; prints JSON.

For each rope count: wall time of the run, steps, contact pairs and Newton iterations per step,
and the time spent in contact (barrier assembly and collision-free step sizes) per step and per
segment, so its growth with the number of segments shows. The baseline in the same run is the
same pile with contact off (the ropes fall through each other and the floor). With contact,
each pile runs with fixed steps (`--dt`, default 1/180 s, three per frame) and Newton allowed 25
iterations, and with `--steps adaptive fixed` also with the solver's default adaptive steps,
which resolve every impact and take several times longer.

    python scripts/bench/contact.py                       # 5, 10, 20 ropes x 40 elements, 2 s
    python scripts/bench/contact.py --ropes 2 4 --elements 20 --duration 0.25
    python scripts/bench/contact.py --ropes 10                  # the goal's pile
    python scripts/bench/contact.py --ropes 8 --elements 20 --duration 0.25 --steps adaptive fixed
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import numpy as np

import ropekit as rk
from ropekit.contact import ContactSystem
from ropekit.model.colliders import Box, ContactSettings, Plane

RUBBER = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
SECTION = rk.circle(0.01)


def pile(ropes: int, elements: int, contact: bool, seed: int = 0) -> rk.Model:
    """`ropes` ropes of 0.5 m stacked at random headings 3 cm apart above a 0.7 m box."""
    rng = np.random.default_rng(seed)
    rods = []
    for i in range(ropes):
        c = np.array([0.0, 0.0, 0.05 + 0.03 * i]) + np.append(rng.uniform(-0.05, 0.05, 2), 0.0)
        a = rng.uniform(0.0, np.pi)
        d = 0.25 * np.array([np.cos(a), np.sin(a), 0.0])
        rods.append(rk.Rod(f"rope{i}", rk.Line(c - d, c + d), SECTION, RUBBER, elements))
    walls = [Box(center=[x, y, 0.2], size=[0.02, 0.74, 0.4] if x else [0.74, 0.02, 0.4])
             for x, y in ((0.36, 0), (-0.36, 0), (0, 0.36), (0, -0.36))]
    colliders = [Plane(point=[0, 0, 0]), *walls] if contact else []
    return rk.Model(rods, gravity=[0, 0, -9.81], colliders=colliders, contact=ContactSettings() if contact else None,
                    damping=rk.Damping(alpha=2.0))


def timed_contact() -> dict:
    """Wrap the contact system's evaluations with wall-clock counters."""
    spent = {"seconds": 0.0, "calls": 0}
    for name in ("force_and_stiffness", "step_limit", "energy", "state"):
        original = getattr(ContactSystem, name)

        def wrapper(self, *args, _original=original, **kwargs):
            start = time.perf_counter()
            try:
                return _original(self, *args, **kwargs)
            finally:
                spent["seconds"] += time.perf_counter() - start
                spent["calls"] += 1

        setattr(ContactSystem, name, wrapper)
    return spent


FIXED_ITERATIONS = 25
"""Newton's iteration limit with fixed steps: an impact within one long step takes up to 25."""


def run(ropes: int, elements: int, duration: float, contact: bool, spent: dict, dt: float | None = None) -> dict:
    """One pile: adaptive steps (the default), or fixed steps of `dt` seconds."""
    model = pile(ropes, elements, contact)
    steps = {} if dt is None else {"adaptive": False, "dt": dt, "max_iterations": FIXED_ITERATIONS}
    settings = rk.DynamicSettings(duration=duration, fps=60, integrator="generalized_alpha", rho_inf=0.0, **steps)
    spent["seconds"], spent["calls"] = 0.0, 0
    start = time.perf_counter()
    status = "completed"
    try:
        traj = rk.solve_dynamic(model, settings)
    except rk.ConvergenceError as exc:
        traj, status = exc.result, "failed"
    wall = time.perf_counter() - start
    count = max(len(traj.steps), 1)
    out = {
        "bench": "contact_pile", "contact": contact, "ropes": ropes, "elements_per_rope": elements,
        "duration_s": duration, "time_steps": "adaptive" if dt is None else f"fixed, {dt:.6g} s",
        "status": status, "wall_seconds": wall, "steps": len(traj.steps),
        "failed_steps": traj.failed_steps,
        "newton_iterations_per_step": float(np.mean([s["iterations"] for s in traj.steps])) if traj.steps else 0.0,
    }
    if contact:
        segments = len(model.contact_system.edges)
        out.update({
            "segments": segments,
            "contact_pairs_per_frame_mean": float(np.mean(traj.series["contact/pairs"])),
            "contact_seconds": spent["seconds"],
            "contact_seconds_per_step": spent["seconds"] / count,
            "contact_seconds_per_step_per_segment": spent["seconds"] / count / segments,
        })
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ropes", type=int, nargs="+", default=[5, 10, 20])
    parser.add_argument("--elements", type=int, default=40)
    parser.add_argument("--duration", type=float, default=2.0)
    parser.add_argument("--steps", nargs="+", choices=["adaptive", "fixed"], default=["fixed"],
                        help="the contact runs: fixed steps of --dt (default), adaptive steps (the solver's "
                             "default; 2 s of the 10-rope pile take about 400 s), or both")
    parser.add_argument("--dt", type=float, default=1 / 180, help="the fixed time step [s]")
    args = parser.parse_args()
    print(json.dumps({"bench": "machine", "python": platform.python_version(), "processor": platform.machine()}))
    spent = timed_contact()
    run(1, 4, 0.05, True, spent)  # compile the kernels and load the toolkit
    for n in args.ropes:
        print(json.dumps(run(n, args.elements, args.duration, False, spent)), flush=True)
        for steps in args.steps:
            dt = args.dt if steps == "fixed" else None
            print(json.dumps(run(n, args.elements, args.duration, True, spent, dt)), flush=True)


if __name__ == "__main__":
    main()

"""Static equilibrium F_int(q) = lam R(q) by Newton's method with load stepping.

Each load step projects the previous solution onto the constraints at the new load factor and
iterates Newton on the reduced unknowns (q = q_p + Z y; `newton.py`) with the exact tangent, a
safeguarding line search, and convergence on residual and increment. A step that fails
is cut in half; below `min_step` the solve stops with a ConvergenceError that names the load
factor and carries every converged step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..constraints import reduce
from ..errors import ConvergenceError, ModelError
from ..fem.assembly import Assembler
from ..fem.chart import CHARTS, Anchoring, Chart
from ..fem.loads import MomentLoads, dead_load_vector
from ..threads import blas_on_one_thread
from ..trajectory import Trajectory
from .newton import residual_floor, solve_reduced
from .stability import limit_point_hint


@dataclass(frozen=True)
class StaticSettings:
    """Newton and load-stepping controls. Tolerances are relative to the load scale."""

    load_steps: int = 10
    max_iterations: int = 25
    residual_tolerance: float = 1e-9
    increment_tolerance: float = 1e-10
    min_step: float = 1e-4
    line_search: bool = True
    chart: str = "adaptive"

    def __post_init__(self) -> None:
        if not isinstance(self.load_steps, int) or self.load_steps < 1:
            raise ModelError(f"load_steps must be a positive integer, got {self.load_steps!r}")
        if not isinstance(self.max_iterations, int) or self.max_iterations < 1:
            raise ModelError(f"max_iterations must be a positive integer, got {self.max_iterations!r}")
        if self.chart not in CHARTS:
            raise ModelError(f"chart must be one of {CHARTS}, got {self.chart!r}")


class StaticProblem:
    """Residual and tangent of a model's static equilibrium at load factor lam.

    A rod resting straight (Rod.rest_shape) is laid into its reference shape along the same
    path: its natural curvatures are k(lam) = (1 - lam) k_ref + lam k_natural, so lam = 0 is
    the stress-free reference, like every other rod's, and lam = 1 the rod as it is. Without
    this the first load step would have to find, in one Newton solve, where a bent rod
    springs to (against a collider, often no solve finds it)."""

    def __init__(self, model) -> None:
        self.model = model
        self.assembler = Assembler(model.mesh)  # the rods as they are (lam = 1)
        self._laying = (None, self.assembler)  # (lam, assembler) of the last laid state
        self.dead = dead_load_vector(model)
        self.moments = MomentLoads(model)
        self.contact = model.contact_system  # None without contact
        if self.contact is not None:
            self.contact.place(0.0)  # statics, and the start of a run, see colliders where they are at t = 0

    def assembler_at(self, lam: float) -> Assembler:
        """The internal forces at load factor lam: the rods as they are, or laid by lam."""
        mesh = self.model.mesh
        if lam >= 1.0 or not mesh.element_straight.any():
            return self.assembler
        if self._laying[0] != lam:
            self._laying = (lam, Assembler(mesh, natural=(1.0 - lam) * mesh.kq + lam * mesh.kn))
        return self._laying[1]

    def residual(self, q: np.ndarray, lam: float, chart: Chart | None = None) -> np.ndarray:
        """Internal minus external force (ndof,) at q in `chart` (default: the reference
        chart) and load factor lam."""
        r = self.assembler_at(lam).force(q, chart) - lam * self.dead
        if self.moments:
            r -= lam * self.moments.evaluate(q, with_jacobian=False, chart=chart)[0]
        if self.contact is not None:
            r += self.contact.force_and_stiffness(q, tangent=False)[0]
        return r

    def begin_newton(self) -> bool:
        """Start a Newton solve (Assembler.begin_newton); whether a last tangent was not exact."""
        mixed = self.assembler.begin_newton()
        return self._laying[1].begin_newton() or mixed

    def residual_and_tangent(self, q: np.ndarray, lam: float, chart: Chart | None = None, mixed: bool = False):
        """Residual (ndof,) and tangent (a BlockMatrix: element blocks plus the moment loads'
        stiffness as extra entries) at q in `chart` and load factor lam; with `mixed`, the
        tangent of a Newton iterate (Assembler.force_and_blocks)."""
        f, k = self.assembler_at(lam).force_and_blocks(q, chart, mixed)
        r = f - lam * self.dead
        extra = None
        if self.moments:
            fm, km = self.moments.evaluate(q, chart=chart)
            r -= lam * fm
            extra = -lam * km
        if self.contact is not None:
            fc, kc = self.contact.force_and_stiffness(q)
            r += fc
            extra = kc if extra is None else extra + kc
        if extra is not None:
            k.extra = extra.tocoo()
        return r, k

    def load_norm(self, q: np.ndarray, lam: float, chart: Chart | None = None) -> float:
        """Norm of the external load at q and lam [N]: the scale of the residual tolerance."""
        ext = lam * self.dead
        if self.moments:
            ext = ext + lam * self.moments.evaluate(q, with_jacobian=False, chart=chart)[0]
        return float(np.linalg.norm(ext))

def newton(problem: StaticProblem, q: np.ndarray, lam: float, settings: StaticSettings, time: float = 0.0,
           chart: Chart | None = None):
    """Newton iterations at a fixed load factor in a fixed chart. Returns (q, stats) or raises
    ConvergenceError."""
    red = reduce(problem.model, lam, time, near=q, chart=chart)
    problem.begin_newton()
    if problem.contact is not None:
        problem.contact.begin_solve()
    return solve_reduced(
        lambda x: problem.residual_and_tangent(x, lam, chart, mixed=True),
        lambda x: problem.residual(x, lam, chart),
        red, q, settings, lambda x: problem.load_norm(x, lam, chart), where=f"load factor {lam:.6g}",
        element_dofs=problem.model.mesh.element_dofs, floor=residual_floor(problem.model.mesh),
        step_limit=None if problem.contact is None else problem.contact.step_limit,
        restart=problem.begin_newton,
    )


@blas_on_one_thread
def solve_static(model, settings: StaticSettings | None = None, *, progress=None) -> Trajectory:
    """Static solution of `model` by load stepping from lam = 0 to 1.

    With the adaptive chart, nodes whose tangent nears their pole are re-anchored after each
    converged step (fem/chart.py). Returns a Trajectory whose `time` holds the load factors of
    the converged steps. On final failure raises ConvergenceError with `.result` = the
    trajectory of the converged steps.
    """
    settings = settings or StaticSettings()
    start = time.perf_counter()
    problem = StaticProblem(model)
    q = model.mesh.rest_state.copy()
    chart = model.mesh.reference_chart
    anchoring = Anchoring(model) if settings.chart == "adaptive" else None
    if problem.contact is not None:
        problem.contact.check(q)
    lams, states, charts = [0.0], [q.copy()], [chart]
    stats = [{"load_factor": 0.0, "iterations": 0, "residuals": []}]
    reanchors = 0

    def trajectory(status: str, message: str) -> Trajectory:
        return Trajectory(model, np.array(lams), np.array(states), stats, status, message,
                          time.perf_counter() - start, poles=np.array([c.poles for c in charts]),
                          branches=np.array([c.branches for c in charts]),
                          reanchors=reanchors)

    lam, step = 0.0, 1.0 / settings.load_steps
    while lam < 1.0 - 1e-12:
        target = min(1.0, lam + step)
        if 1.0 - target < 1e-9 * step:  # land on the full load exactly
            target = 1.0
        try:
            q_new, info = newton(problem, q, target, settings, chart=chart)
        except ConvergenceError as exc:
            step *= 0.5
            if step < settings.min_step:
                raise ConvergenceError(
                    f"static solve failed at load factor {target:.6g} (last converged {lam:.6g}): {exc}"
                    + limit_point_hint(problem, lams, states, charts, target),
                    result=trajectory("failed", str(exc)),
                ) from exc
            continue
        lam, q = target, q_new
        info.pop("residual_vector", None)
        chart = chart.follow(model.mesh, q)
        if anchoring is not None:
            moved = anchoring.reanchor(chart, q)
            chart, q = moved.chart, moved.q
            reanchors += len(moved.elements)
            info["reanchored"] = len(moved.elements)
        lams.append(lam)
        states.append(q.copy())
        charts.append(chart)
        stats.append({"load_factor": lam, **info})
        if progress is not None:
            progress(lam, info)
        if info["iterations"] <= 4:
            step = min(step * 1.5, 1.0 / settings.load_steps)
    return trajectory("completed", "")

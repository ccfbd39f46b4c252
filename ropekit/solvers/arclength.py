"""Arc-length continuation (modified Riks) of static equilibrium paths through limit points.

The path is x = (q, lam): the state and the load factor, which scales the loads AND every
prescribed displacement and rotation (constraints.py), so a twist angle can be the controlled
quantity. A step from a converged point x0:

    tangent    t = (dq/dlam, 1), normalized, oriented along the previous step
    predictor  x = x0 + ds t
    corrector  Newton on the equilibrium and the plane normal to t through the predictor
               (Riks 1979), <t, x - x0> = ds, with the exact Jacobian of the whole system
    accept     follow and re-anchor the frame chart (as solve_static), lowest eigenvalues of
               the reduced tangent (stability), next ds from the iteration count

Equilibrium with lam-dependent constraints C(lam) q = c(lam) is P(lam) r(q, lam) = 0, P the
orthogonal projector onto the null space of C (the reactions r lie in the range of C^T). With
q = q_p + Z y on the constraints, a Newton update is dq = Z dy + w dlam, w = d proj/d lam the
motion of the constrained set, and

    Z^T K Z dy = -Z^T r - Z^T (K w + dr/dlam + P' r) dlam

(bordering, Batoz & Dhatt 1979). w and P' r are difference quotients in lam of the exact affine
projections; everything else is exact, so the corrector converges quadratically. The norm is
the root mean square over the nodes of displacements over the longest rod's length, slopes and
twist angles, plus lam; steps are given as load-factor increments along the initial tangent
(`initial_step`, `max_step`) and adapted as ds_new = ds sqrt(target_iterations / iterations)
(Crisfield 1981; Ramm 1981), halved on failure.

Stability (stability.py): the inertia of the symmetric part of Z^T K Z at every point and its
eigenvalues nearest zero; where the count of negative ones changes, the path crossed a critical
point (a limit point where lam turns back, a bifurcation otherwise).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..constraints import Reduction, reduce
from ..errors import ConvergenceError, ModelError
from ..fem.chart import CHARTS, Anchoring, Chart
from ..threads import blas_on_one_thread
from ..trajectory import Trajectory
from . import linear
from .newton import DIVERGENCE_LIMIT, residual_floor
from .stability import Stability, reduced_stability
from .static import StaticProblem

LAMBDA_STEP = 1e-7
"""Step in lam of the difference quotients of the constraint projection (w, P' r)."""


@dataclass(frozen=True)
class ArcLengthSettings:
    """Path-following controls. Steps are load-factor increments along the initial tangent (the
    arc length of a step divided by that of dlam = 1 at lam = 0); tolerances as StaticSettings."""

    target: float = 1.0
    initial_step: float = 0.05
    max_step: float = 0.1
    min_step: float = 1e-6
    target_iterations: int = 6
    max_iterations: int = 20
    max_points: int = 2000
    residual_tolerance: float = 1e-9
    increment_tolerance: float = 1e-10
    eigenvalues: int = 3  # tangent eigenvalues nearest zero reported per point
    chart: str = "adaptive"
    stops: tuple = ()  # load factors below the target where the path also lands (first crossing)

    def __post_init__(self) -> None:
        for key in ("target", "initial_step", "max_step", "min_step"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise ModelError(f"{key} must be a positive number, got {v!r}")
        if self.min_step > self.initial_step or self.initial_step > self.max_step:
            raise ModelError(f"need min_step <= initial_step <= max_step, got {self.min_step!r}, "
                             f"{self.initial_step!r}, {self.max_step!r}")
        for key in ("target_iterations", "max_iterations", "max_points"):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ModelError(f"{key} must be a positive integer, got {v!r}")
        if isinstance(self.eigenvalues, bool) or not isinstance(self.eigenvalues, int) or self.eigenvalues < 0:
            raise ModelError(f"eigenvalues must be a non-negative integer, got {self.eigenvalues!r}")
        if self.chart not in CHARTS:
            raise ModelError(f"chart must be one of {CHARTS}, got {self.chart!r}")
        stops = tuple(float(x) for x in self.stops)
        if any(not (0.0 < x < self.target) for x in stops) or list(stops) != sorted(set(stops)):
            raise ModelError(f"stops must be increasing load factors between 0 and the target {self.target!r}, "
                             f"got {self.stops!r}")
        object.__setattr__(self, "stops", stops)


class _Failed(Exception):
    """A corrector that did not converge (the step is cut)."""


class _Path:
    """The pieces of one continuation: the model's residual, the constrained set as a function of
    lam, the norm, and the augmented Newton corrector."""

    def __init__(self, model, settings: ArcLengthSettings) -> None:
        self.model = model
        self.settings = settings
        self.problem = StaticProblem(model)
        mesh = model.mesh
        self.mesh = mesh
        length = max(rod.length for rod in model.rods)
        weight = np.tile([1.0 / length] * 3 + [1.0] * 4, mesh.node_count) / math.sqrt(mesh.node_count)
        self.weight = weight
        self.shape_dofs = np.tile([True] * 6 + [False], mesh.node_count)  # chart-independent unknowns
        self.floor = residual_floor(mesh)

    # ------------------------------------------------------------------ constraints in lam

    def project(self, q: np.ndarray, lam: float, chart: Chart) -> tuple[np.ndarray, Reduction]:
        """q moved orthogonally onto the constraints at lam (held rolls on the branch near q)."""
        red = reduce(self.model, lam, near=q, chart=chart)
        z = red.basis
        return red.particular + z @ (z.T @ (q - red.particular)), red

    def motion(self, q: np.ndarray, lam: float, chart: Chart, r: np.ndarray, red: Reduction):
        """w = d proj(q)/d lam and P' r at a q on the constraints at lam (reduction `red`), by
        a forward difference (its error, h times the curvature of the constrained set, keeps
        Newton quadratic down to a relative 1e-7)."""
        h = LAMBDA_STEP
        qp, rp = self.project(q, lam + h, chart)
        w = (qp - q) / h
        dp = (rp.basis @ (rp.basis.T @ r) - red.basis @ (red.basis.T @ r)) / h
        return w, dp

    def load_rate(self, q: np.ndarray, chart: Chart) -> np.ndarray:
        """dr/dlam at fixed q: minus the loads at full scale."""
        rate = -self.problem.dead
        if self.problem.moments:
            rate = rate - self.problem.moments.evaluate(q, with_jacobian=False, chart=chart)[0]
        return rate

    def evaluate(self, q: np.ndarray, lam: float, chart: Chart, where: str):
        try:
            return self.problem.residual_and_tangent(q, lam, chart)
        except (ZeroDivisionError, FloatingPointError) as exc:
            raise _Failed(f"degenerate frame at {where}: a deformed tangent is parallel to its chart's pole "
                          f"or of zero length ({exc})") from exc

    # ------------------------------------------------------------------ linear algebra

    def linearize(self, q: np.ndarray, lam: float, chart: Chart, where: str):
        """At a q on the constraints: r, the reduced system, Z^T r, the tangent and the
        direction dq/dlam of the linearized equilibrium (Z y2 + w)."""
        q, red = self.project(q, lam, chart)
        r, k = self.evaluate(q, lam, chart, where)
        w, dp = self.motion(q, lam, chart, r, red)
        system = linear.ReducedSystem(red.basis, self.mesh.element_dofs)
        rr = system.project(r)
        rhs2 = system.project(k @ w + self.load_rate(q, chart) + dp)
        return q, r, k, system, rr, rhs2, w

    def solve(self, system, k, rhs: np.ndarray, where: str) -> np.ndarray:
        try:
            x = system.solve(k, rhs)
        except (RuntimeError, np.linalg.LinAlgError) as exc:
            raise _Failed(f"singular tangent at {where}: {exc}") from exc
        if not np.all(np.isfinite(x)):
            raise _Failed(f"singular tangent at {where}")
        return x

    def norm2(self, dq: np.ndarray, dlam: float) -> float:
        return float(np.sum((self.weight * dq) ** 2) + dlam * dlam)

    def tangent(self, q: np.ndarray, lam: float, chart: Chart, where: str) -> tuple[np.ndarray, float, float]:
        """The unit tangent (t_q, t_lam) of the path at a converged point, t_lam > 0, and the
        norm of (dq/dlam, 1)."""
        q, r, k, system, rr, rhs2, w = self.linearize(q, lam, chart, where)
        dq = system.expand(self.solve(system, k, -rhs2, where)) + w
        factor = math.sqrt(self.norm2(dq, 1.0))
        return dq / factor, 1.0 / factor, factor

    # ------------------------------------------------------------------ the corrector

    def correct(self, q: np.ndarray, lam: float, chart: Chart, t_q: np.ndarray, t_lam: float,
                q0: np.ndarray, lam0: float, ds: float, where: str, fixed_lam: bool = False):
        """Newton from the predictor (q, lam) on equilibrium plus <t, x - x0> = ds (or lam
        fixed). Returns (q, lam, stats) or raises _Failed."""
        s = self.settings
        wq = self.weight**2 * t_q
        history: list[float] = []
        increments: list[float] = []  # scaled norms of the updates (quadratic decrease)
        scale = None
        for it in range(s.max_iterations + 1):
            q, r, k, system, rr, rhs2, w = self.linearize(q, lam, chart, where)
            norm = float(np.linalg.norm(rr))
            if not np.isfinite(norm):
                raise _Failed(f"non-finite residual at {where}")
            if scale is None:
                # loads set the scale; a problem driven by prescribed motion uses its reactions
                scale = max(self.problem.load_norm(q, lam, chart), float(np.linalg.norm(r)), 1e-300)
            history.append(norm)
            if it >= 3 and norm > DIVERGENCE_LIMIT * history[0]:
                raise _Failed(f"Newton diverged at {where}")
            if norm <= max(s.residual_tolerance * scale, self.floor) and it > 0:
                return q, lam, {"iterations": it, "residuals": history, "increments": increments}
            if it == s.max_iterations:
                break
            y = self.solve(system, k, np.stack([-rr, -rhs2], axis=1), where)
            dq1, dq2 = system.expand(np.ascontiguousarray(y[:, 0])), system.expand(np.ascontiguousarray(y[:, 1])) + w
            if fixed_lam:
                dlam = 0.0
            else:
                gap = float(wq @ (q - q0) + t_lam * (lam - lam0)) - ds
                dlam = -(gap + float(wq @ dq1)) / (float(wq @ dq2) + t_lam)
            dq = dq1 + dq2 * dlam
            q, lam = q + dq, lam + dlam
            increments.append(math.sqrt(self.norm2(dq, dlam)))
            if not np.all(np.isfinite(q)):
                raise _Failed(f"non-finite update at {where}")
            small = np.linalg.norm(dq) <= s.increment_tolerance * (1.0 + np.linalg.norm(q))
            if small and norm <= 1e3 * s.residual_tolerance * scale:
                q, _ = self.project(q, lam, chart)
                history.append(float(np.linalg.norm(self.linearize(q, lam, chart, where)[4])))
                return q, lam, {"iterations": it + 1, "residuals": history, "increments": increments}
        raise _Failed(f"Newton did not converge at {where} in {s.max_iterations} iterations "
                      f"(residual {history[-1]:.3e}, scale {scale:.3e})")

    # ------------------------------------------------------------------ stability

    def stability(self, q: np.ndarray, lam: float, chart: Chart) -> Stability:
        """Inertia and the eigenvalues nearest zero of the reduced tangent at (q, lam)."""
        red = reduce(self.model, lam, near=q, chart=chart)
        _, k = self.problem.residual_and_tangent(q, lam, chart)
        return reduced_stability(k, red.basis, self.mesh.element_dofs, self.settings.eigenvalues)


def critical_points(trajectory: Trajectory) -> list[dict]:
    """Where the count of negative tangent eigenvalues changes between two path points: the load
    factors on either side and the kind, "limit" where lam turns back there, else "bifurcation"."""
    negative = trajectory.series.get("stability/negative")
    if negative is None:
        return []
    lam = np.asarray(trajectory.time)
    out = []
    for i in np.flatnonzero(np.diff(negative) != 0):
        before = lam[i] - lam[i - 1] if i > 0 else lam[i + 1] - lam[i]
        after = lam[i + 2] - lam[i + 1] if i + 2 < len(lam) else lam[i + 1] - lam[i]
        kind = "limit" if before * after < 0 or np.sign(lam[i + 1] - lam[i]) != np.sign(before) else "bifurcation"
        out.append({"between": [float(lam[i]), float(lam[i + 1])], "points": [int(i), int(i + 1)],
                    "negative": [int(negative[i]), int(negative[i + 1])], "kind": kind})
    return out


@blas_on_one_thread
def solve_arclength(model, settings: ArcLengthSettings | None = None, *, progress=None) -> Trajectory:
    """The equilibrium path of `model` from lam = 0 to `settings.target` by arc-length
    continuation. Returns a Trajectory whose `time` holds the load factor of every converged
    point, with series "path/arc_length" (in steps' units), "stability/negative" (the count of
    negative eigenvalues of the reduced tangent) and "stability/eigenvalues" (its
    `settings.eigenvalues` eigenvalues nearest zero, ascending). On final failure
    raises ConvergenceError with `.result` = the converged path.
    """
    s = settings or ArcLengthSettings()
    bent = [rod.name for rod in model.rods if rod.rest_shape != "centerline"]
    if bent:
        raise ModelError(f"rod {bent[0]!r}: arc-length continuation starts from the unloaded reference, which "
                         "must be free of stress; a rod with rest_shape = 'straight' needs a static or dynamic "
                         "analysis")
    start = time.perf_counter()
    path = _Path(model, s)
    mesh = model.mesh
    anchoring = Anchoring(model) if s.chart == "adaptive" else None
    chart = mesh.reference_chart
    q, _ = path.project(mesh.rest_state.copy(), 0.0, chart)
    lam, arc = 0.0, 0.0
    stable = path.stability(q, lam, chart)
    lams, states, charts, stabilities, arcs = [lam], [q.copy()], [chart], [stable], [arc]
    stats = [{"load_factor": 0.0, "iterations": 0, "residuals": [], "arc_length": 0.0,
              "negative": stable.negative, "eigenvalues": stable.nearest.tolist()}]
    reanchors = 0

    def trajectory(status: str, message: str) -> Trajectory:
        width = s.eigenvalues
        series = {"path/arc_length": np.array(arcs),
                  "stability/negative": np.array([x.negative for x in stabilities]),
                  "stability/eigenvalues": np.array([np.pad(x.nearest, (0, width - len(x.nearest)),
                                                            constant_values=np.nan) for x in stabilities])}
        return Trajectory(model, np.array(lams), np.array(states), stats, status, message,
                          time.perf_counter() - start, series=series,
                          poles=np.array([c.poles for c in charts]),
                          branches=np.array([c.branches for c in charts]), reanchors=reanchors)

    try:
        t_q, t_lam, unit = path.tangent(q, lam, chart, "load factor 0")  # unit: arc length of dlam = 1
    except _Failed as exc:
        raise ConvergenceError(f"arc-length path cannot start: {exc}", result=trajectory("failed", str(exc))) from exc
    ds = s.initial_step * unit
    previous = None  # the last step's increment of the chart-independent unknowns and lam
    goals = list(s.stops) + [s.target]  # where the path lands, in turn
    while True:
        if len(lams) > s.max_points:
            raise ConvergenceError(f"arc-length path stopped after {s.max_points} points at load factor "
                                   f"{lam:.6g} before reaching the target {s.target:g}",
                                   result=trajectory("failed", "too many points"))
        if previous is not None:
            dot = float(np.sum((path.weight**2 * t_q * previous[0])[path.shape_dofs]) + t_lam * previous[1])
            if dot < 0:
                t_q, t_lam = -t_q, -t_lam
        step, goal = ds, goals[0]
        landing = (lam + step * t_lam - goal) * (lam - goal) < 0 and abs(t_lam) > 1e-12
        if landing:
            step = (goal - lam) / t_lam
        where = f"load factor {lam + step * t_lam:.6g} (arc-length step {step / unit:.3g})"
        try:
            q1, lam1, info = path.correct(q + step * t_q, lam + step * t_lam, chart, t_q, t_lam, q, lam, step,
                                          where, fixed_lam=landing)
            if landing:
                lam1 = goal
            elif (lam1 - goal) * (lam - goal) < 0 and abs(t_lam) > 1e-12:
                # the corrector went past the goal: land on it from the same point
                step = (goal - lam) / t_lam
                q1, lam1, info = path.correct(q + step * t_q, goal, chart, t_q, t_lam, q, lam, step,
                                              where, fixed_lam=True)
                landing = True
            # a corrector that moved the state further than the predictor did has likely left
            # for another branch (the normal plane may cut the path twice): cut the step
            predicted = math.sqrt(path.norm2(step * t_q, 0.0))
            moved = math.sqrt(path.norm2(q1 - q - step * t_q, 0.0))
            dist = math.sqrt(path.norm2(q1 - q, lam1 - lam))
            if dist > 2.0 * abs(step) or moved > max(predicted, 1e-3 * abs(step)):
                raise _Failed(f"the corrector left the step at {where} (moved {dist / unit:.3g}, step "
                              f"{abs(step) / unit:.3g})")
        except _Failed as exc:
            ds *= 0.5
            if ds < s.min_step * unit:
                raise ConvergenceError(f"arc-length path failed at {where} (last converged load factor "
                                       f"{lam:.6g}): {exc}", result=trajectory("failed", str(exc))) from exc
            continue
        secant = (q1 - q, lam1 - lam)
        previous = (q1 - q, lam1 - lam)
        arc += math.sqrt(path.norm2(q1 - q, lam1 - lam)) / unit
        q, lam = q1, lam1
        chart = chart.follow(mesh, q)
        if anchoring is not None:
            moved = anchoring.reanchor(chart, q)
            reanchors += len(moved.elements)
            info["reanchored"] = len(moved.elements)
            if len(moved.elements):
                # phi's interpolation changed inside the re-anchored elements, by a
                # discretization-sized amount: settle the point in its new chart, across the path
                try:
                    q, lam1, _ = path.correct(moved.q, lam, moved.chart, t_q, t_lam, moved.q, lam, 0.0,
                                              f"load factor {lam:.6g} (re-anchored)", fixed_lam=landing)
                except _Failed:  # keep the point and its chart as converged; re-anchor later
                    info["reanchored"] = 0
                    reanchors -= len(moved.elements)
                else:
                    lam = goal if landing else lam1
                    chart = moved.chart
        stable = path.stability(q, lam, chart)
        info.update(load_factor=lam, arc_length=arc, step=abs(step) / unit, negative=stable.negative,
                    eigenvalues=stable.nearest.tolist())
        lams.append(lam)
        states.append(q.copy())
        charts.append(chart)
        stabilities.append(stable)
        arcs.append(arc)
        stats.append(info)
        if progress is not None:
            progress(lam, info)
        if landing:
            if goals.pop(0) == s.target:
                return trajectory("completed", "")
            if len(stats) > 1:  # the step after a landing starts again from the step before it
                ds = max(ds, stats[-2].get("step", 0.0) * unit)
        ratio = math.sqrt(s.target_iterations / max(info["iterations"], 1))
        ds = min(ds * min(max(ratio, 0.5), 2.0), s.max_step * unit)
        try:
            t_q, t_lam, _ = path.tangent(q, lam, chart, f"load factor {lam:.6g}")
        except _Failed:  # a singular tangent exactly at a critical point: go on along the secant
            size = math.sqrt(path.norm2(*secant))
            t_q, t_lam = secant[0] / size, secant[1] / size

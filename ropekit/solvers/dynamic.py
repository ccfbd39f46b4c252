"""Dynamics M q'' + C q' + F_int(q) = R(q, t): Newmark and generalized-alpha with adaptive steps.

A step (MJX-style, a short list of named stages):

    constraints at t + dt  ->  predictor  ->  Newton on the balance at the alpha-points
                           ->  accept (update velocity and acceleration)  ->  adapt dt

Newmark average acceleration (beta = 1/4, gamma = 1/2) is the paper's integrator;
generalized-alpha (Chung & Hulbert 1993) adds controllable damping of the highest modes through
rho_inf in [0, 1] (1: none, 0: annihilation in one step). Rayleigh damping C = alpha M + beta K
uses the tangent at the start of the step. The step size follows the Newton iteration count
(paper 5.2) and is cut back when a step fails; output lands exactly on the frame times.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field, replace

import numpy as np

from ..constraints import reduce
from ..errors import ConvergenceError, ModelError
from ..fem.loads import element_dead_loads
from ..fem.mass import element_mass
from ..trajectory import Trajectory
from . import linear
from .newton import solve_reduced
from .static import StaticProblem, StaticSettings, solve_static

INTEGRATORS = ("newmark", "generalized_alpha")
STARTS = ("rest", "static", "velocity")


@dataclass(frozen=True)
class DynamicSettings:
    """Time-stepping controls. Times in s; `fps` frames per second of output."""

    duration: float
    dt: float = 1e-3
    fps: float = 30.0
    integrator: str = "newmark"
    rho_inf: float = 1.0
    adaptive: bool = True
    start: str = "rest"
    initial_velocity: np.ndarray | None = None  # (3,) [m/s] for start = "velocity"
    dt_min: float = 1e-7
    dt_max: float | None = None  # default: one frame
    target_iterations: int = 4
    growth: float = 1.5
    shrink: float = 0.5
    max_iterations: int = 12
    residual_tolerance: float = 1e-8
    increment_tolerance: float = 1e-12
    line_search: bool = True
    static: StaticSettings = field(default_factory=StaticSettings)

    def __post_init__(self) -> None:
        for key in ("duration", "dt", "fps"):
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ModelError(f"{key} must be a positive number, got {v!r}")
        if self.integrator not in INTEGRATORS:
            raise ModelError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if not 0.0 <= self.rho_inf <= 1.0:
            raise ModelError(f"rho_inf must lie in [0, 1], got {self.rho_inf!r}")
        if self.start not in STARTS:
            raise ModelError(f"start must be one of {STARTS}, got {self.start!r}")
        if self.start == "velocity" and self.initial_velocity is None:
            raise ModelError("start = 'velocity' needs an initial_velocity")
        if not (0 < self.shrink < 1 <= self.growth):
            raise ModelError("need 0 < shrink < 1 <= growth")

    @property
    def max_step(self) -> float:
        return self.dt_max if self.dt_max is not None else 1.0 / self.fps


@dataclass
class State:
    """Unknowns q (ndof,), their rates v and accelerations a, at time t [s]; `reaction` is the
    balance residual at the accepted solution (nonzero only where supports act)."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t: float
    reaction: np.ndarray | None = None


def coefficients(settings: DynamicSettings) -> tuple[float, float, float, float]:
    """(alpha_m, alpha_f, beta, gamma) of the integrator."""
    if settings.integrator == "newmark":
        return 0.0, 0.0, 0.25, 0.5
    r = settings.rho_inf
    am, af = (2.0 * r - 1.0) / (r + 1.0), r / (r + 1.0)
    return am, af, 0.25 * (1.0 - am + af) ** 2, 0.5 - am + af


class DynamicSolver:
    """Advances a State of a model by one time step (`step`), or over a whole run (`run`)."""

    def __init__(self, model, settings: DynamicSettings) -> None:
        self.model = model
        self.settings = settings
        self.problem = StaticProblem(model)
        self.assembler = self.problem.assembler
        self.element_mass = element_mass(model.mesh)
        self.mass = self.assembler.matrix(self.element_mass)
        self.alpha_m, self.alpha_f, self.beta, self.gamma = coefficients(settings)
        grav = replace(model, loads=(), constraints=())
        self.gravity_force = model.mesh.scatter(element_dead_loads(grav))
        self.gravity_offset = self._gravity_offset()

    # ---------------------------------------------------------------- energies
    def _gravity_offset(self) -> float:
        """-int rho A g . R ds [J]: the potential of gravity at q = 0."""
        mesh = self.model.mesh
        qp = mesh.quadrature
        m = np.repeat(mesh.mass_per_length, mesh.quadrature_weights.shape[1])
        return float(-np.sum(mesh.quadrature_weights.ravel() * m * (qp.positions @ self.model.gravity)))

    def energies(self, state: State) -> dict[str, float]:
        """Kinetic, strain and gravitational energy [J] of a state."""
        return {
            "kinetic": float(0.5 * state.v @ (self.mass @ state.v)),
            "strain": self.assembler.energy(state.q),
            "gravity": float(self.gravity_offset - self.gravity_force @ state.q),
        }

    # ---------------------------------------------------------------- the step
    def damping_matrix(self, q: np.ndarray):
        d = self.model.damping
        if not d.active:
            return None
        c = d.alpha * self.mass
        if d.beta > 0:
            c = c + d.beta * self.assembler.force_and_tangent(q)[1]
        return c

    def step(self, state: State, dt: float) -> tuple[State, dict]:
        """One step from state to state.t + dt. Raises ConvergenceError if Newton fails."""
        am, af, beta, gamma = self.alpha_m, self.alpha_f, self.beta, self.gamma
        q0, v0, a0 = state.q, state.v, state.a
        t1 = state.t + dt
        reduction = reduce(self.model, 1.0, t1, near=q0)
        damping = self.damping_matrix(q0)
        predictor = q0 + dt * v0 + dt * dt * (0.5 - beta) * a0
        m_coef = (1.0 - am) / (beta * dt * dt)
        c_coef = (1.0 - af) * gamma / (beta * dt)

        def kinematics(x):
            a1 = (x - predictor) / (beta * dt * dt)
            v1 = v0 + dt * ((1.0 - gamma) * a0 + gamma * a1)
            return a1, v1

        def balance(x, with_tangent):
            a1, v1 = kinematics(x)
            qf = (1.0 - af) * x + af * q0
            inertia = self.mass @ ((1.0 - am) * a1 + am * a0)
            if with_tangent:
                r, k = self.problem.residual_and_tangent(qf, 1.0)
                k = m_coef * self.mass + (1.0 - af) * k
            else:
                r, k = self.problem.residual(qf, 1.0), None
            r = r + inertia
            if damping is not None:
                r = r + damping @ ((1.0 - af) * v1 + af * v0)
                if with_tangent:
                    k = k + c_coef * damping
            return r, k

        # force scale of the step: loads, inertia of the current motion, internal forces
        scale = max(np.linalg.norm(self.problem.dead), np.linalg.norm(self.mass @ a0),
                    np.linalg.norm(self.mass @ v0) / dt, np.linalg.norm(self.assembler.force(q0)), 1e-300)
        guess = q0 + dt * v0 + 0.5 * dt * dt * a0
        q1, info = solve_reduced(
            lambda x: balance(x, True), lambda x: balance(x, False)[0], reduction, guess,
            self.settings, lambda x: scale, where=f"t = {t1:.6g} s (dt = {dt:.3g} s)",
        )
        a1, v1 = kinematics(q1)
        reaction = balance(q1, False)[0]
        previous = state.reaction if state.reaction is not None else reaction
        info["driver_work"] = float(0.5 * (reaction + previous) @ (q1 - q0))
        return State(q1, v1, a1, t1, reaction), info

    # ---------------------------------------------------------------- start
    def prescribed_motion(self, t: float, near: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Particular solution of the constraints and its first two time derivatives at t."""
        h = 1e-4
        qp = [reduce(self.model, 1.0, t + d, near=near).particular for d in (-h, 0.0, h)]
        return qp[1], (qp[2] - qp[0]) / (2 * h), (qp[2] - 2 * qp[1] + qp[0]) / (h * h)

    def initial_state(self) -> State:
        s = self.settings
        n = self.model.mesh.dof_count
        if s.start == "static":
            q = solve_static(self.model, s.static).q[-1]
        else:
            q = reduce(self.model, 1.0, 0.0).particular
        _, vp, ap = self.prescribed_motion(0.0, q)
        red = reduce(self.model, 1.0, 0.0, near=q)
        z, zt = red.basis, red.basis.T.tocsr()
        v = vp.copy()
        if s.start == "velocity":
            v_nodes = np.zeros(n)
            mesh = self.model.mesh
            for i, rod in enumerate(self.model.rods):
                frames = rod.centerline.evaluate(rod.node_s).frames
                dofs = np.array([mesh.node_dofs(i, j) for j in range(rod.node_count)])
                v_nodes[dofs[:, 0:3]] = frames @ np.asarray(s.initial_velocity, dtype=float)
            v = vp + z @ (zt @ (v_nodes - vp))
        damping = self.damping_matrix(q)
        rhs = -(self.problem.residual(q, 1.0) + self.mass @ ap)
        if damping is not None:
            rhs -= damping @ v
        a = ap + z @ linear.solve(zt @ self.mass @ z, zt @ rhs)
        reaction = self.problem.residual(q, 1.0) + self.mass @ a
        if damping is not None:
            reaction += damping @ v
        return State(q, v, a, 0.0, reaction)

    # ---------------------------------------------------------------- the run
    def run(self, progress=None) -> Trajectory:
        """Steps from the initial state to `duration`, recording every frame at 1/fps."""
        s = self.settings
        wall = _time.perf_counter()
        state = self.initial_state()
        n_frames = int(math.floor(s.duration * s.fps + 1e-9))
        frames = [state]
        energy = [dict(self.energies(state), driver_work=0.0)]
        steps: list[dict] = []
        driver_work = 0.0
        dt = min(s.dt, s.max_step)
        frame = 1
        while frame <= n_frames:
            t_frame = frame / s.fps
            h = min(dt, t_frame - state.t)
            if t_frame - (state.t + h) < 1e-9 * h:
                h = t_frame - state.t
            try:
                new, info = self.step(state, h)
            except ConvergenceError as exc:
                dt = h * s.shrink
                if dt < s.dt_min:
                    traj = self._trajectory(frames, energy, steps, "failed", str(exc), wall)
                    raise ConvergenceError(
                        f"dynamic run failed at t = {state.t:.6g} s (step below dt_min = {s.dt_min:g} s): {exc}",
                        result=traj,
                    ) from exc
                continue
            driver_work += info["driver_work"]
            steps.append({"time": new.t, "dt": h, "iterations": info["iterations"],
                          "residual": info["residuals"][-1] if info["residuals"] else 0.0})
            if s.adaptive:
                ratio = s.target_iterations / max(info["iterations"], 1)
                dt = float(np.clip(dt * np.clip(ratio, s.shrink, s.growth), s.dt_min, s.max_step))
            state = new
            if abs(state.t - t_frame) <= 1e-9 * max(h, 1e-12):
                state.t = t_frame
                frames.append(state)
                energy.append(dict(self.energies(state), driver_work=driver_work))
                if progress is not None:
                    progress(state.t, s.duration, info)
                frame += 1
        return self._trajectory(frames, energy, steps, "completed", "", wall)

    def _trajectory(self, frames, energy, steps, status, message, wall) -> Trajectory:
        series = {f"energy/{k}": np.array([e[k] for e in energy]) for k in energy[0]}
        return Trajectory(
            self.model, np.array([f.t for f in frames]), np.array([f.q for f in frames]), steps,
            status, message, _time.perf_counter() - wall, load_factor=np.ones(len(frames)),
            qdot=np.array([f.v for f in frames]), qddot=np.array([f.a for f in frames]), series=series,
        )


def solve_dynamic(model, settings: DynamicSettings, *, progress=None) -> Trajectory:
    """Run a dynamic analysis; on final failure raises ConvergenceError with `.result`."""
    return DynamicSolver(model, settings).run(progress)

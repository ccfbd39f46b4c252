"""Dynamics M q'' + C q' + F_int(q) = R(q, t): Newmark and generalized-alpha with adaptive steps.

A step (MJX-style, a short list of named stages):

    constraints at t + dt  ->  predictor  ->  Newton on the balance at the alpha-points
                           ->  accept (update velocity and acceleration)  ->  re-anchor the
                               frame chart  ->  adapt dt

Newmark average acceleration (beta = 1/4, gamma = 1/2) is the paper's integrator;
generalized-alpha (Chung & Hulbert 1993, with the forces of the alpha-point weighted between the
step's two ends) adds controllable damping of the highest modes through
rho_inf in [0, 1] (1: none, 0: annihilation in one step). Rayleigh damping C = alpha M + beta K
uses the tangent at the start of the step. The step size follows the Newton iteration count
(paper 5.2) and is cut back when a step fails; output lands exactly on the frame times.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit, prange

from ..constraints import reduce
from ..errors import ConvergenceError, ModelError
from ..fem.blocks import BlockMatrix, BlockSum
from ..fem.chart import CHARTS, Anchoring, Chart
from ..fem.loads import element_dead_loads
from ..fem.mass import MassProducts, element_mass
from ..fem.rigid import moved_rigidly
from ..threads import blas_on_one_thread
from ..trajectory import Trajectory
from . import linear
from .newton import residual_floor, solve_reduced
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
    target_iterations: int = 6
    error_tolerance: float = 1e-4  # local position error per step, relative to the longest rod
    energy_tolerance: float = 0.02  # largest energy gain of one step, relative to the energy scale
    growth: float = 1.5
    shrink: float = 0.5
    max_iterations: int = 12
    residual_tolerance: float = 1e-7
    increment_tolerance: float = 1e-12
    line_search: bool = True
    chart: str = "adaptive"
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
        if self.chart not in CHARTS:
            raise ModelError(f"chart must be one of {CHARTS}, got {self.chart!r}")

    @property
    def max_step(self) -> float:
        return self.dt_max if self.dt_max is not None else 1.0 / self.fps


@dataclass
class State:
    """Unknowns q (ndof,), their rates v and accelerations a, at time t [s], in the frame
    chart `chart`; `reaction` is the balance residual at the accepted solution (nonzero only
    where supports act); `force` the static residual F_int - R (+ contact) at q, kept from the
    step's last Newton evaluation for generalized-alpha's next step."""

    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t: float
    chart: Chart
    reaction: np.ndarray | None = None
    energy: dict | None = None  # energies() of this state, once computed
    force: np.ndarray | None = None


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
        mesh = model.mesh
        self.mass = BlockMatrix(element_mass(mesh), mesh.element_dofs, mesh.dof_count)
        self._mass_product = MassProducts(self.mass.blocks, mesh.element_dofs, mesh.dof_count)  # several a step
        self.alpha_m, self.alpha_f, self.beta, self.gamma = coefficients(settings)
        self.gravity_force = model.mesh.scatter(element_dead_loads(model, gravity_only=True))
        self.gravity_offset = self._gravity_offset()
        self.floor = residual_floor(mesh)
        self.anchoring = Anchoring(model) if settings.chart == "adaptive" else None
        self._translations = (np.arange(mesh.dof_count) % 7) < 3  # u, v, w of every node
        self._length = max(rod.length for rod in model.rods)
        total_mass = float(np.sum(mesh.mass_per_length * mesh.element_length))
        self._energy_scale = total_mass * float(np.linalg.norm(model.gravity)) * self._length
        self.carrier = model.constraint_system.carrier
        self._rates: list[float] = []  # Newton's contractions in the last step (newton.CONFIDENT)
        self._workspace = linear.Workspace()  # the steps' linear solves reuse its arrays

    # ---------------------------------------------------------------- energies
    def _gravity_offset(self) -> float:
        """-int rho A g . R ds [J]: the potential of gravity at q = 0."""
        mesh = self.model.mesh
        qp = mesh.quadrature
        m = np.repeat(mesh.mass_per_length, mesh.quadrature_weights.shape[1])
        return float(-np.sum(mesh.quadrature_weights.ravel() * m * (qp.positions @ self.model.gravity)))

    def energies(self, state: State) -> dict[str, float]:
        """Kinetic, strain and gravitational energy [J] of a state (computed once per state)."""
        if state.energy is None:
            state.energy = self._energies(state)
        return state.energy

    def _energies(self, state: State) -> dict[str, float]:
        out = {
            "kinetic": float(0.5 * state.v @ (self._mass_product @ state.v)),
            "strain": self.assembler.energy(state.q, state.chart),
            "gravity": float(self.gravity_offset - self.gravity_force @ state.q),
        }
        if self.problem.contact is not None:
            out["contact"] = self.problem.contact.energy(state.q)
        return out

    # ---------------------------------------------------------------- the step
    def damping_matrix(self, q: np.ndarray, chart: Chart):
        d = self.model.damping
        if not d.active:
            return None
        if d.beta > 0:
            return self.mass.combine(d.alpha, self.assembler.force_and_blocks(q, chart)[1], d.beta)
        return self.mass.combine(d.alpha, self.mass, 0.0)

    def step(self, state: State, dt: float) -> tuple[State, dict]:
        """One step from state to state.t + dt. Raises ConvergenceError if Newton fails."""
        am, af, beta, gamma = self.alpha_m, self.alpha_f, self.beta, self.gamma
        q0, v0, a0, chart = state.q, state.v, state.a, state.chart
        t1 = state.t + dt
        reduction = reduce(self.model, 1.0, t1, near=q0, chart=chart)
        predictor = _predictor(q0, v0, a0, dt, dt * dt * (0.5 - beta))
        m_coef = (1.0 - am) / (beta * dt * dt)
        c_coef = (1.0 - af) * gamma / (beta * dt)
        # mass-proportional damping joins the inertia (one product with M, one sum of blocks)
        d = self.model.damping
        alpha = d.alpha if d.active and d.beta == 0 else 0.0
        damping = None if alpha else self.damping_matrix(q0, chart)

        def kinematics(x):
            return _kinematics(x, predictor, a0, v0, beta * dt * dt, dt, gamma)

        contact = self.problem.contact
        if contact is not None:
            contact.begin_step(state.t, t1)  # moving colliders set off from where they were at t0
        friction = None if contact is None else contact.lag_friction(q0)
        # the forces at the alpha-point are the weighted forces of the two ends, each at a true
        # configuration: the force at the weighted configuration (1 - af) x + af q0 is not
        # objective. Under a large rotation that chord shortens the rod (a blade turning 0.04
        # rad per step: r dtheta^2 / 8, which EA turned into 500 N of axial force against the
        # true 1.6 N). For linear forces the two are the same (Chung & Hulbert 1993).
        start_force = None
        if af:
            start_force = state.force if state.force is not None else self.problem.residual(q0, 1.0, chart)
        last = {}  # the last evaluation's static residual, which the next step starts from

        def balance(x, with_tangent):
            inertia = self._mass_product @ _inertia_argument(x, predictor, a0, v0, beta * dt * dt, dt, gamma, am, af,
                                                             alpha)
            if with_tangent:
                r, k = self.problem.residual_and_tangent(x, 1.0, chart, mixed=True)
                k = BlockSum(m_coef + alpha * c_coef, self.mass, 1.0 - af, k)
            else:
                r, k = self.problem.residual(x, 1.0, chart), None
            last.update(x=x, force=r)
            r = _weighted_sum(r, start_force if af else r, af, inertia)
            if friction is not None:
                fr, kr = self.problem.contact.friction_force_and_stiffness(friction, x, q0, dt, with_tangent)
                r = r + fr
                if with_tangent:
                    k.extra = kr.tocoo() if k.extra is None else (k.extra.tocsr() + kr).tocoo()
            if damping is not None:
                v1 = kinematics(x)[1]
                r = r + damping @ ((1.0 - af) * v1 + af * v0)
                if with_tangent:
                    k = k.combine(1.0, damping, c_coef)
            return r, k

        # force scale of the step: loads, inertia of the current motion, support reactions
        scale = max(np.linalg.norm(self.problem.dead), np.linalg.norm(self._mass_product @ a0),
                    np.linalg.norm(self._mass_product @ v0) / dt,
                    0.0 if state.reaction is None else np.linalg.norm(state.reaction), 1e-300)
        guess = self.predict(state, t1)
        self.problem.begin_newton()
        if contact is not None:  # the guess must not pass through anything either
            free = contact.step_limit(q0, guess - q0)
            if free < 1.0:
                guess = q0 + free * (guess - q0)
        q1, info = solve_reduced(
            lambda x: balance(x, True), lambda x: balance(x, False)[0], reduction, guess,
            self.settings, lambda x: scale, where=f"t = {t1:.6g} s (dt = {dt:.3g} s)",
            element_dofs=self.model.mesh.element_dofs, floor=self.floor,
            step_limit=None if contact is None else contact.step_limit,
            arrived=None if contact is None or not contact.moving else contact.arrived, rates=self._rates,
            restart=self.problem.begin_newton, chords=contact is None, workspace=self._workspace,
        )
        a1, v1 = kinematics(q1)
        v1, a1 = self.model.constraint_system.consistent_rates(q1, v1, a1, t1, chart)
        reaction = info.pop("residual_vector")
        previous = state.reaction if state.reaction is not None else reaction
        info["driver_work"] = float(0.5 * (reaction + previous) @ (q1 - q0))
        force = last["force"] if af and np.array_equal(last["x"], q1) else None
        new = State(q1, v1, a1, t1, chart, reaction, force=force)
        self.check_energy(state, new, info["driver_work"])
        new, info["reanchored"] = self.reanchor(new)
        return new, info

    def predict(self, state: State, t1: float) -> np.ndarray:
        """Newton's starting point at t1: when one rigid motion carries every support (a
        spinning hub, the head a groom grows on: ConstraintSystem.carrier) the previous shape
        carried along by it, else q + dt v.

        A linear extrapolation of a spinning rod leaves its circle by r (omega dt)^2 / 2, which
        the axial stiffness turns into a strain energy 10-100 times the rod's and a tangent
        that loses definiteness: Newton diverged on the rotor above dt = 1.5 ms. The turned
        shape has the previous strain exactly and meets the clamp at t1. Under Newmark it does
        not add the velocity of the deformation: that carries the undamped high-frequency noise
        into the guess (measured on the rotor: 6,659 Newton iterations with the turned shape,
        8,716 with its deformation velocity added). A dissipative integrator (generalized-alpha
        with rho_inf < 1) damps that noise, and there the deformation's velocity is added,
        carried along too (measured on 100 groom strands: 194 instead of 302 iterations).
        """
        dt = t1 - state.t
        if self.carrier is None:
            return state.q + dt * state.v
        mesh, chart = self.model.mesh, state.chart
        q = state.q
        if self.settings.integrator == "generalized_alpha" and self.settings.rho_inf < 1.0:
            # the velocity of the rigid motion itself, in the unknowns, by a forward difference
            eps = 1e-6 * dt
            moved = moved_rigidly(mesh, chart, q, *self.carrier.between(state.t, state.t + eps))
            q = _relative_motion(q, state.v, moved, eps, dt)
        return moved_rigidly(mesh, chart, q, *self.carrier.between(state.t, t1))

    def reanchor(self, state: State) -> tuple[State, int]:
        """The state with its chart's conversions followed to it and, with the adaptive chart,
        re-anchored where a pole nears a tangent (fem/chart.py): the same physical frames and
        angular velocities, phi and its rates re-expressed."""
        # following moves only the branches the conversions are continued from, not the
        # conversions at q, so the force at q is the same in both charts (to round-off: 1e-15
        # of it on a groom) and generalized-alpha's next step may start from it
        chart = state.chart.follow(self.model.mesh, state.q)
        if chart is not state.chart:
            state = replace(state, chart=chart)
        if self.anchoring is None:
            return state, 0
        moved = self.anchoring.reanchor(state.chart, state.q, state.v, state.a)
        if moved.elements.size == 0:
            return state, 0
        # the force changes only in the elements re-anchored and their neighbours (the loads
        # other than point moments act on positions, which re-expressing leaves as they were);
        # the reaction (used only for the supports' work estimate) is kept as it was
        force = None
        if state.force is not None and not self.problem.moments:
            force = state.force + self.assembler.force_change(state.q, state.chart, moved.q, moved.chart)
        return (State(moved.q, moved.v, moved.a, state.t, moved.chart, state.reaction, force=force),
                int(moved.elements.size))

    def check_energy(self, old: State, new: State, driver_work: float) -> None:
        """Reject a step that creates energy: kinetic + strain + potential of the dead loads
        may not grow by more than `energy_tolerance` of the energy scale beyond the supports'
        work. Newmark conserves energy on linear problems and Rayleigh damping only removes it,
        so a gain means Newton found a spurious solution of a too-large nonlinear step.
        (Generalized-alpha is left out: its high modes may gain within a step before decaying.)"""
        contact = self.problem.contact
        if self.problem.moments or self.settings.integrator != "newmark" or (contact is not None and contact.moving):
            return  # point moments and moving colliders do work of no potential
        e_old, e_new = self.energies(old), self.energies(new)
        other = self.problem.dead - self.gravity_force
        gain = sum(e_new.values()) - sum(e_old.values()) - driver_work - other @ (new.q - old.q)
        # the supports' work is a trapezoid estimate, poor when they start abruptly: allow for it
        scale = max(e_old["kinetic"], e_new["kinetic"], abs(e_old["strain"]), abs(e_new["strain"]),
                    self._energy_scale, 10.0 * abs(driver_work), 1e-300)
        if gain > self.settings.energy_tolerance * scale:
            raise ConvergenceError(f"step to t = {new.t:.6g} s gained {gain:.3g} J of energy (scale {scale:.3g} J)")

    def error_factor(self, old: State, new: State, dt: float) -> float:
        """Step factor from the local error of the displacements (not slopes or roll), aiming
        at `error_tolerance` times the longest rod: (tol / err)^(1/3) for a third-order error."""
        err = error_estimate(self.beta, dt, old.a, new.a)[self._translations]
        size = float(np.max(np.abs(err))) if err.size else 0.0
        tol = self.settings.error_tolerance * self._length
        if size <= 1e-300:
            return self.settings.growth
        return float(np.clip(0.9 * (tol / size) ** (1.0 / 3.0), self.settings.shrink, self.settings.growth))

    # ---------------------------------------------------------------- start
    def initial_state(self) -> State:
        s = self.settings
        n = self.model.mesh.dof_count
        if s.start == "static":
            rest = solve_static(self.model, replace(s.static, chart=s.chart))
            q, chart = rest.q[-1], rest.chart(-1)
        else:
            chart = self.model.mesh.reference_chart
            red = reduce(self.model, 1.0, 0.0, chart=chart)
            rest = self.model.mesh.rest_state - red.particular
            q = red.particular + red.basis @ (red.basis.T @ rest)
        v = np.zeros(n)
        if s.start == "velocity":
            mesh = self.model.mesh
            for i, rod in enumerate(self.model.rods):
                frames = rod.centerline.evaluate(rod.node_s).frames
                dofs = np.array([mesh.node_dofs(i, j) for j in range(rod.node_count)])
                v[dofs[:, 0:3]] = frames @ np.asarray(s.initial_velocity, dtype=float)
        if self.problem.contact is not None:
            self.problem.contact.check(q)
        return self.balanced_state(q, v, 0.0, chart)

    def balanced_state(self, q: np.ndarray, v: np.ndarray, t: float, chart: Chart) -> State:
        """The state at (q, v, t) in `chart` whose acceleration satisfies the balance on the
        free unknowns, with the supports' own velocities and accelerations on the constrained
        ones (a consistent initial acceleration)."""
        n = self.model.mesh.dof_count
        vp, ap = self.model.constraint_system.consistent_rates(q, np.zeros(n), np.zeros(n), t, chart)
        red = reduce(self.model, 1.0, t, near=q, chart=chart)
        system = linear.ReducedSystem(red.basis, self.model.mesh.element_dofs)
        v = vp + system.expand(system.project(v - vp))
        damping = self.damping_matrix(q, chart)
        force = self.problem.residual(q, 1.0, chart)
        if damping is not None:
            force = force + damping @ v
        a = ap + system.expand(system.solve(self.mass, system.project(-(force + self._mass_product @ ap))))
        return State(q, v, a, t, chart, force + self._mass_product @ a)

    # ---------------------------------------------------------------- the run
    @blas_on_one_thread
    def run(self, progress=None, on_step=None) -> Trajectory:
        """Steps from the initial state to `duration`, recording every frame at 1/fps.

        progress(t, duration, info) is called after each frame and on_step(state, info) after
        each accepted step; `info` carries the step's statistics and the running counts
        "steps" (accepted) and "failed_steps" (cut back and retried). The trajectory keeps
        `failed_steps` too.
        """
        s = self.settings
        self.failed_steps = 0
        self.reanchors = 0
        wall = _time.perf_counter()
        state = self.initial_state()
        n_frames = int(math.floor(s.duration * s.fps + 1e-9))
        frames = [state]
        energy = [dict(self.energies(state), driver_work=0.0, **self._contact_stats(state))]
        steps: list[dict] = []
        driver_work = 0.0
        dt = min(s.dt, s.max_step)
        frame = 1
        while frame <= n_frames:
            t_frame = frame / s.fps
            h = landing_step(t_frame - state.t, dt)
            try:
                new, info = self.step(state, h)
            except ConvergenceError as exc:
                self.failed_steps += 1
                dt = h * s.shrink
                if dt < s.dt_min:
                    traj = self._trajectory(frames, energy, steps, "failed", str(exc), wall)
                    raise ConvergenceError(
                        f"dynamic run failed at t = {state.t:.6g} s (step below dt_min = {s.dt_min:g} s): {exc}",
                        result=traj,
                    ) from exc
                continue
            driver_work += info["driver_work"]
            self.reanchors += info["reanchored"]
            steps.append({"time": new.t, "dt": h, "iterations": info["iterations"],
                          "residual": info["residuals"][-1] if info["residuals"] else 0.0})
            info.update(steps=len(steps), failed_steps=self.failed_steps)
            if on_step is not None:
                on_step(new, info)
            if s.adaptive:
                factor = min(step_factor(info["iterations"], s), self.error_factor(state, new, h))
                dt = float(np.clip(dt * factor, s.dt_min, s.max_step))
            else:
                # after a cut, back to the fixed step by the growth factor: stepping straight back
                # to it where a stretch of the run needs shorter steps fails again at every step
                # (measured: 8 cuts per accepted step on a tight-curled groom in a fast turn)
                dt = min(s.dt, s.max_step, dt * s.growth)
            state = new
            if abs(state.t - t_frame) <= 1e-9 * max(h, 1e-12):
                state.t = t_frame
                frames.append(state)
                energy.append(dict(self.energies(state), driver_work=driver_work, **self._contact_stats(state)))
                if progress is not None:
                    progress(state.t, s.duration, info)
                frame += 1
        return self._trajectory(frames, energy, steps, "completed", "", wall)

    def _contact_stats(self, state: State) -> dict:
        """Active contact pairs, smallest gap [m] and total contact force [N] of a frame."""
        if self.problem.contact is None:
            return {}
        c = self.problem.contact.state(state.q)
        return {"contact/pairs": float(c.pairs), "contact/min_gap": c.min_gap, "contact/force": c.force}

    def _trajectory(self, frames, energy, steps, status, message, wall) -> Trajectory:
        series = {(k if "/" in k else f"energy/{k}"): np.array([e[k] for e in energy]) for k in energy[0]}
        return Trajectory(
            self.model, np.array([f.t for f in frames]), np.array([f.q for f in frames]), steps,
            status, message, _time.perf_counter() - wall, load_factor=np.ones(len(frames)),
            qdot=np.array([f.v for f in frames]), qddot=np.array([f.a for f in frames]), series=series,
            failed_steps=self.failed_steps, poles=np.array([f.chart.poles for f in frames]),
            branches=np.array([f.chart.branches for f in frames]),
            reanchors=self.reanchors,
        )


@njit(cache=True, nogil=True)
def _predictor(q0, v0, a0, dt, c):
    """q0 + dt v0 + c a0 (c = dt^2 (1/2 - beta)): Newmark's predictor, in one pass. This and the
    passes below do numpy's operations in numpy's order (the same results to the bit) without
    its temporaries of the unknowns' size, which cost more than the arithmetic (a groom's
    91,000 unknowns: 1.6 ms for the dozen of the balance, 0.12 ms in one pass)."""
    out = np.empty(q0.size)
    for i in range(q0.size):
        out[i] = q0[i] + dt * v0[i] + c * a0[i]
    return out


@njit(cache=True, nogil=True, inline="always")
def _rates(x, predictor, a0, v0, beta_dt2, dt, gamma):
    """One unknown's a1 = (x - predictor) / (beta dt^2) and v1 = v0 + dt ((1 - gamma) a0 + gamma a1)."""
    a1 = (x - predictor) / beta_dt2
    return a1, v0 + dt * ((1.0 - gamma) * a0 + gamma * a1)


@njit(cache=True, nogil=True)
def _kinematics(x, predictor, a0, v0, beta_dt2, dt, gamma):
    """a1 and v1 (_rates) of every unknown."""
    a1, v1 = np.empty(x.size), np.empty(x.size)
    for i in range(x.size):
        a1[i], v1[i] = _rates(x[i], predictor[i], a0[i], v0[i], beta_dt2, dt, gamma)
    return a1, v1


@njit(cache=True, nogil=True)
def _relative_motion(q, v, moved, eps, dt):
    """q + dt (v - (moved - q) / eps): the state advanced by its velocity relative to the rigid
    motion that moved it to `moved` in eps seconds (DynamicSolver.predict)."""
    out = np.empty(q.size)
    for i in range(q.size):
        out[i] = q[i] + dt * (v[i] - (moved[i] - q[i]) / eps)
    return out


@njit(cache=True, nogil=True, inline="always")
def _inertia_value(i, x, predictor, a0, v0, beta_dt2, dt, gamma, am, af, alpha):
    a1, v1 = _rates(x[i], predictor[i], a0[i], v0[i], beta_dt2, dt, gamma)
    return (1.0 - am) * a1 + am * a0[i] + alpha * ((1.0 - af) * v1 + af * v0[i])


@njit(cache=True, nogil=True)
def _inertia_serial(x, predictor, a0, v0, beta_dt2, dt, gamma, am, af, alpha):
    out = np.empty(x.size)
    for i in range(x.size):
        out[i] = _inertia_value(i, x, predictor, a0, v0, beta_dt2, dt, gamma, am, af, alpha)
    return out


@njit(cache=True, parallel=True)
def _inertia_parallel(x, predictor, a0, v0, beta_dt2, dt, gamma, am, af, alpha):
    out = np.empty(x.size)
    for i in prange(x.size):
        out[i] = _inertia_value(i, x, predictor, a0, v0, beta_dt2, dt, gamma, am, af, alpha)
    return out


def _inertia_argument(x, predictor, a0, v0, beta_dt2, dt, gamma, am, af, alpha):
    """(1 - am) a1 + am a0 + alpha ((1 - af) v1 + af v0), the vector the mass multiplies in a
    step's balance, with a1 and v1 of _rates (on every core for a groom's unknowns)."""
    kernel = _inertia_parallel if x.size >= linear.PARALLEL_UNKNOWNS else _inertia_serial
    return kernel(x, predictor, a0, v0, beta_dt2, dt, gamma, am, af, alpha)


@njit(cache=True, nogil=True, inline="always")
def _weighted_value(i, r, start, af, inertia):
    return ((1.0 - af) * r[i] + af * start[i]) + inertia[i] if af else r[i] + inertia[i]


@njit(cache=True, nogil=True)
def _weighted_serial(r, start, af, inertia):
    out = np.empty(r.size)
    for i in range(r.size):
        out[i] = _weighted_value(i, r, start, af, inertia)
    return out


@njit(cache=True, parallel=True)
def _weighted_parallel(r, start, af, inertia):
    out = np.empty(r.size)
    for i in prange(r.size):
        out[i] = _weighted_value(i, r, start, af, inertia)
    return out


def _weighted_sum(r, start, af, inertia):
    """((1 - af) r + af start) + inertia elementwise (r + inertia when af is 0: generalized-alpha's
    weighting of the two ends' forces, in one pass; on every core for a groom's unknowns)."""
    kernel = _weighted_parallel if r.size >= linear.PARALLEL_UNKNOWNS else _weighted_serial
    return kernel(r, start, af, inertia)


def landing_step(remaining: float, dt: float) -> float:
    """The step [s] towards a frame `remaining` seconds away: the fewest equal steps of at most
    dt that land on it. Stepping by dt and then the remainder would leave a sliver of a step
    when dt does not divide the frame, and a tiny Newmark step turns the solution's round-off
    into large accelerations ((x - predictor) / (beta dt^2)) that make the next steps fail."""
    return remaining / max(1, math.ceil(remaining / dt * (1.0 - 1e-9)))


def error_estimate(beta: float, dt: float, a0: np.ndarray, a1: np.ndarray) -> np.ndarray:
    """Local truncation error of a Newmark step (Zienkiewicz & Xie 1991):
    e = (beta - 1/6) dt^2 (a1 - a0). For beta = 1/4 the method is second-order and e ~ dt^3."""
    return (beta - 1.0 / 6.0) * dt * dt * (a1 - a0)


def step_factor(iterations: int, settings: DynamicSettings) -> float:
    """Step-size factor from the Newton iteration count (paper 5.2): grow while Newton needs
    fewer iterations than the target, shrink when it needs more, keep it at the target. Newton's
    count does not fall with dt below some size (the axial spike of slender rods costs a fixed
    couple of iterations), so a rule that shrinks at the target would drive dt to zero."""
    target = settings.target_iterations
    if iterations < target:
        return min(settings.growth, (target / max(iterations, 1)) ** 0.5)
    if iterations > target:
        return max(settings.shrink, target / iterations)
    return 1.0


def solve_dynamic(model, settings: DynamicSettings, *, progress=None, on_step=None) -> Trajectory:
    """Run a dynamic analysis (see DynamicSolver.run); on final failure raises
    ConvergenceError with `.result`."""
    return DynamicSolver(model, settings).run(progress, on_step)

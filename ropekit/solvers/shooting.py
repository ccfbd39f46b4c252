"""Static equilibrium of one rod by multiple shooting of the ODEs of Eq. 26a (a reference).

Along the reference arc length s, in the paper's variables (reference-frame components), the
state is y = (F, M, T, d): the section force and moment in the deformed frame (i1, i2, i3), the
rotation [T] from the reference frame (ix, iy, iz) to the deformed one (rows i1, i2, i3), and
the displacement components d = (u, v, w). With the constitutive laws e = F1 / EA,
rho_i = k_i + M_i / (GJ, EI2, EI3)_i (Eq. 25c, 11) and a dead load f per reference length:

    F' = F x rho - [T] T0 f                              (force balance, Eq. 26a)
    M' = M x rho + (1 + e) (0, F3, -F2)                   (moment balance, Eq. 26a)
    [T]' = [K(rho)] [T] - [T] [K0]                        (Eq. 5b, the form the paper names)
    d' = (1 + e) [T]^T e1 - e1 - [K0]^T d                 (Eq. 3)

The paper integrates T11, T12, T13 and phi instead of the whole [T]; its phi' divides by
1 - T13^2 and is singular where the deformed tangent is parallel to the reference iz, which the
ring twisted into three rings reaches at eight points. The nine entries of [T] have no such
point, and the flow keeps [T] orthogonal.

Multiple shooting: the state at N + 1 shooting points s_j (N equal segments). The unknowns are
six parameters p of the clamped start (its force and moment; a sliding start trades a force
component for its position along the slide) and the states at the interior points; the
equations are continuity at the interior points and six end conditions (Eq. 28). All segments
(and the forward-difference perturbations of their initial states, internal numerical
differentiation) are integrated as one system with scipy's DOP853, so the Jacobian is that of
the discretization itself. Newton solves the banded system; the load factor lam (which scales
loads, prescribed displacements and rotations, as in the finite-element solvers) is continued
from the previous solution, extrapolated linearly, with steps halved where Newton fails.

A reference for verification, with any straight or curved centerline, a clamped (or sliding)
start and a clamped, sliding, pinned or free end.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..errors import ConvergenceError, ModelError
from ..model.model import Clamp, DistributedForce, Pin, PointForce, PointMoment
from ..threads import blas_on_one_thread
from . import linear

E1 = np.array([1.0, 0.0, 0.0])
STATE = 18
"""F (3), M (3), [T] row by row (9), d (3)."""


def _skew_rows(rho: np.ndarray) -> np.ndarray:
    """[K] (n, 3, 3) of curvatures rho (n, 3), Eq. 5b: rows (0, r3, -r2), (-r3, 0, r1), (r2, -r1, 0)."""
    k = np.zeros(rho.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2] = rho[..., 2], -rho[..., 1]
    k[..., 1, 0], k[..., 1, 2] = -rho[..., 2], rho[..., 0]
    k[..., 2, 0], k[..., 2, 1] = rho[..., 1], -rho[..., 0]
    return k


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _vee(q: np.ndarray) -> np.ndarray:
    """The rotation vector of a near-identity rotation matrix, to first order (its skew part)."""
    return 0.5 * np.array([q[2, 1] - q[1, 2], q[0, 2] - q[2, 0], q[1, 0] - q[0, 1]])


@dataclass(frozen=True)
class Support:
    """How an end is held, with everything at full load (lam = 1), global components.

    `kind`: "clamp" (position and frame held), "pin" (position held), "free". A clamp's frame
    (rows, global) is `frame` at lam = 0 turned by lam * `angle` about `axis`; with `slide` the
    position is free along it (the force along it vanishes). `position` is the held point at
    full load (moved linearly with lam); `force` and `moment` are loads at a free or pinned end
    (dead; `follower` keeps the moment's components in the section frame)."""

    kind: str
    position: np.ndarray
    frame: np.ndarray
    full_frame: np.ndarray | None = None  # the held frame at full load before `axis` turns it
    axis: np.ndarray | None = None
    angle: float = 0.0
    slide: np.ndarray | None = None
    force: np.ndarray | None = None
    moment: np.ndarray | None = None
    follower: bool = False

    def held(self, lam: float) -> np.ndarray:
        """The held frame (rows, global) at load factor lam."""
        from scipy.spatial.transform import Rotation  # on use: scipy.spatial takes 0.2 s to import

        frame = self.frame
        if self.full_frame is not None:
            turn = Rotation.from_matrix(self.full_frame.T @ self.frame)
            frame = Rotation.from_rotvec(lam * turn.as_rotvec()).apply(self.frame)
        if self.axis is not None:
            frame = frame @ Rotation.from_rotvec(lam * self.angle * self.axis).as_matrix().T
        return frame


@dataclass(frozen=True)
class ShootingProblem:
    """One rod: its reference centerline (a ropekit Centerline), stiffness (EA, GJ, EI2, EI3),
    dead load per reference length (global) [N/m], and its two supports."""

    centerline: object
    stiffness: np.ndarray
    start: Support
    end: Support
    per_length: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        if self.start.kind != "clamp":
            raise ModelError(f"shooting needs a clamped (or sliding clamp) start, got a {self.start.kind} start")
        if self.end.kind not in ("clamp", "pin", "free"):
            raise ModelError(f"unknown end support {self.end.kind!r}")
        if self.centerline.closed:
            raise ModelError("shooting needs an open centerline (analyse a ring by its symmetry)")

    @property
    def length(self) -> float:
        return self.centerline.length


def problem_from_model(model) -> ShootingProblem:
    """The shooting problem of a one-rod Model: a Clamp at the start; a Clamp, Pin or nothing
    at the end; point forces and moments at the end; gravity and distributed forces."""
    if len(model.rods) != 1:
        raise ModelError(f"shooting solves one rod, the model has {len(model.rods)}")
    rod = model.rods[0]
    if rod.rest_shape != "centerline":
        raise ModelError("shooting integrates from the rod's reference curvatures: it needs rest_shape = 'centerline'")
    c = rod.centerline
    pts = c.evaluate([0.0, rod.length])
    ends = {0.0: [], rod.length: []}
    for item in model.constraints:
        if not isinstance(item, (Clamp, Pin)):
            raise ModelError(f"shooting supports clamps and pins only, got a {type(item).__name__}")
        s = rod.arc_length(item.at)
        if s not in ends:
            raise ModelError(f"shooting supports constraints at the rod's ends only, got one at s = {s:g} m")
        if getattr(item, "motion", None) is not None:
            raise ModelError("shooting is static: a support with a motion is not supported")
        ends[s].append(item)
    loads = {0.0: [], rod.length: []}
    for load in model.loads:
        if isinstance(load, DistributedForce):
            continue
        s = rod.arc_length(load.at)
        if s != rod.length:
            raise ModelError(f"shooting supports point loads at the rod's end only, got one at s = {s:g} m")
        loads[s].append(load)
    if any(len(v) > 1 for v in ends.values()):
        raise ModelError("shooting supports one constraint per end")

    def support(items, index, load_items):
        r0, t0 = pts.positions[index], pts.frames[index]
        force, moment, follower = np.zeros(3), np.zeros(3), False
        for load in load_items:
            if isinstance(load, PointForce):
                force = force + load.force
            elif isinstance(load, PointMoment):
                moment, follower = moment + load.moment, load.follower
        if not items:
            return Support("free", r0, t0, force=force, moment=moment, follower=follower)
        con = items[0]
        position = r0 if con.position is None else np.asarray(con.position, dtype=float)
        if isinstance(con, Pin):
            return Support("pin", position, t0, force=force, moment=moment, follower=follower)
        from ..constraints import _clamp_frame

        full = _clamp_frame(con, t0)
        rotate = con.rotate
        return Support("clamp", position, t0, None if np.array_equal(full, t0) else full,
                       None if rotate is None else rotate.axis, 0.0 if rotate is None else rotate.angle,
                       con.slide, force, moment, follower)

    per_length = rod.material.density * rod.section.area * model.gravity
    for load in model.loads:
        if isinstance(load, DistributedForce):
            per_length = per_length + load.force
    m, sec = rod.material, rod.section
    stiffness = np.array([m.youngs_modulus * sec.area, m.shear_modulus * sec.torsion_constant,
                          m.youngs_modulus * sec.i2, m.youngs_modulus * sec.i3])
    return ShootingProblem(c, stiffness, support(ends[0.0], 0, []), support(ends[rod.length], 1, loads[rod.length]),
                           per_length)


@dataclass(frozen=True)
class ShootingSettings:
    """Multiple-shooting controls: `points` segments (the paper: 30), DOP853 at `rtol`, Newton
    to a scaled update below `tolerance`, at most `max_iterations` per load factor and
    `max_halvings` halvings of a load step."""

    points: int = 30
    rtol: float = 1e-10
    method: str = "DOP853"
    tolerance: float = 1e-10
    max_iterations: int = 15
    max_halvings: int = 8


@dataclass
class ShootingPath:
    """Converged states (K, N + 1, 18) at the shooting points `s` (N + 1,) for the load factors
    `load_factors` (K,), with Newton's iterations per load factor."""

    problem: ShootingProblem
    s: np.ndarray
    load_factors: np.ndarray
    states: np.ndarray
    iterations: list
    wall_seconds: float
    settings: ShootingSettings

    def end(self, index: int = -1) -> dict:
        """Fields at s = L of one load factor (see `sample`)."""
        return self.sample(index, [self.problem.length])

    def sample(self, index: int, s) -> dict:
        """Fields at arc lengths s [m] of load factor number `index`: positions (n, 3) [m] and
        frames (n, 3, 3) (rows i1, i2, i3), global; forces F (n, 3) [N] and moments M (n, 3)
        [N m] in the deformed frame; displacement components d (n, 3) [m], reference frame."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        ode = _Ode(self.problem)
        seg = np.clip(np.searchsorted(self.s, s, side="right") - 1, 0, len(self.s) - 2)
        y = np.empty((len(s), STATE))
        for j in np.unique(seg):
            sel = seg == j
            start = self.states[index, j]
            if np.allclose(s[sel], self.s[j]):
                y[sel] = start
                continue
            sol = _solve_ivp()(lambda t, v: ode.rhs(np.array([t]), v[None, :])[0], (self.s[j], s[sel].max()), start,
                            method=self.settings.method, rtol=self.settings.rtol, atol=self.settings.rtol * ode.scale,
                            dense_output=True)
            y[sel] = sol.sol(s[sel]).T
        pts = self.problem.centerline.evaluate(s)
        t = y[:, 6:15].reshape(-1, 3, 3)
        d = y[:, 15:18]
        return {"s": s, "positions": pts.positions + np.einsum("nji,nj->ni", pts.frames, d),
                "frames": t @ pts.frames, "forces": y[:, 0:3], "moments": y[:, 3:6], "d": d}


class _Ode:
    """The right-hand side of the 18 ODEs, vectorized over rows (n, 18) at arc lengths s (n,)."""

    def __init__(self, problem: ShootingProblem) -> None:
        self.problem = problem
        stiff = np.asarray(problem.stiffness, dtype=float)
        self.ea, self.bend = stiff[0], stiff[1:4]
        c = problem.centerline
        probe = c.evaluate(np.linspace(0.0, c.length, 7))
        self.constant = bool(np.allclose(probe.curvatures, probe.curvatures[0], rtol=0, atol=1e-14)) and \
            not np.any(problem.per_length)
        self.k = probe.curvatures[0]
        self.k0 = _skew_rows(self.k)
        f0 = max(self.bend[1:]) / c.length**2 + np.linalg.norm(problem.per_length) * c.length
        self.scale = np.concatenate([np.full(3, f0), np.full(3, f0 * c.length), np.ones(9), np.full(3, c.length)])

    def rhs(self, s: np.ndarray, y: np.ndarray) -> np.ndarray:
        force, moment, d = y[:, 0:3], y[:, 3:6], y[:, 15:18]
        t = y[:, 6:15].reshape(-1, 3, 3)
        if self.constant:
            k, k0 = self.k, self.k0
        else:
            pts = self.problem.centerline.evaluate(s)
            k, k0 = pts.curvatures, _skew_rows(pts.curvatures)
        stretch = 1.0 + force[:, 0] / self.ea
        rho = k + moment / self.bend
        out = np.empty_like(y)
        df = _cross(force, rho)
        if np.any(self.problem.per_length):
            f_ref = pts.frames @ self.problem.per_length  # reference components
            df -= np.einsum("nij,nj->ni", t, f_ref)
        out[:, 0:3] = df
        dm = _cross(moment, rho)
        dm[:, 1] += stretch * force[:, 2]
        dm[:, 2] -= stretch * force[:, 1]
        out[:, 3:6] = dm
        out[:, 6:15] = (_skew_rows(rho) @ t - t @ k0).reshape(-1, 9)
        kd = np.einsum("...j,...jk->...k", d, k0) if k0.ndim == 3 else d @ k0
        out[:, 15:18] = stretch[:, None] * t[:, 0, :] - E1 - kd
        return out


class _Shooter:
    """The multiple-shooting equations of one problem at a load factor and their Jacobian."""

    def __init__(self, problem: ShootingProblem, settings: ShootingSettings) -> None:
        self.problem = problem
        self.settings = settings
        self.ode = _Ode(problem)
        n = settings.points
        self.n = n
        self.s = np.linspace(0.0, problem.length, n + 1)
        pts = problem.centerline.evaluate(self.s[[0, -1]])
        self.t0_start, self.t0_end = pts.frames
        self.r0_start, self.r0_end = pts.positions
        self.delta = 1e-7 * self.ode.scale
        # the slides' normals in reference components, and the held frames per load factor
        self.start_slide = None if problem.start.slide is None else self.t0_start @ problem.start.slide
        self.end_slide = None if problem.end.slide is None else self.t0_end @ problem.end.slide
        self.start_normals = None if self.start_slide is None else _normal_pair(self.start_slide)
        self.end_normals = None if self.end_slide is None else _normal_pair(self.end_slide)
        self._held: dict = {}

    def held(self, end: str, lam: float) -> np.ndarray:
        """The held frame of a clamped end in reference components (rows), cached by lam."""
        key = (end, lam)
        if key not in self._held:
            if len(self._held) > 256:
                self._held.clear()
            sup, t0 = (self.problem.start, self.t0_start) if end == "start" else (self.problem.end, self.t0_end)
            self._held[key] = sup.held(lam) @ t0.T
        return self._held[key]

    # ---------------------------------------------------------------- supports in reference components

    def start_state(self, p: np.ndarray, lam: float) -> np.ndarray:
        """y(0) from the six start parameters p: a clamp's force and moment; with a slide, the
        position along it, the two force components normal to it and the moment."""
        sup = self.problem.start
        t = self.held("start", lam)
        d = self.t0_start @ (lam * (sup.position - self.r0_start))
        if sup.slide is None:
            force = p[0:3]
        else:
            n1, n2 = self.start_normals
            d = d + p[0] * self.start_slide
            force = t @ (p[1] * n1 + p[2] * n2)  # n . slide = 0
        return np.concatenate([force, p[3:6], t.ravel(), d])

    def end_conditions(self, y: np.ndarray, lam: float) -> np.ndarray:
        """The six conditions at s = L (Eq. 28 for the ring), scaled like the state."""
        sup = self.problem.end
        sc = self.ode.scale
        t = y[6:15].reshape(3, 3)
        d = y[15:18]
        n_ref = t.T @ y[0:3]  # the section force in reference components
        load = self.t0_end @ (lam * sup.force) if sup.force is not None else np.zeros(3)
        if sup.kind == "free":
            if sup.follower:
                moment = self.t0_end @ (lam * sup.moment)
            else:
                moment = t @ (self.t0_end @ (lam * sup.moment))
            return np.concatenate([(n_ref - load) / sc[0], (y[3:6] - moment) / sc[3]])
        target = self.t0_end @ (lam * (sup.position - self.r0_end))
        if sup.slide is None:
            position = (d - target) / sc[15]
        else:
            n1, n2 = self.end_normals
            position = np.array([n1 @ (d - target) / sc[15], n2 @ (d - target) / sc[15],
                                 (n_ref @ self.end_slide) / sc[0]])
        if sup.kind == "pin":
            moment = t @ (self.t0_end @ (lam * sup.moment)) if not sup.follower else self.t0_end @ (lam * sup.moment)
            return np.concatenate([position, (y[3:6] - moment) / sc[3]])
        return np.concatenate([position, _vee(t @ self.held("end", lam).T)])

    # ---------------------------------------------------------------- integration

    def flow(self, x: np.ndarray, with_jacobian: bool):
        """The states at the segments' ends from states x (N, 18) at their starts, and with
        `with_jacobian` their derivatives (N, 18, 18), from one integration of all segments and
        their perturbations."""
        n = self.n
        h = self.problem.length / n
        if with_jacobian:
            start = np.repeat(x[:, None, :], STATE + 1, axis=1)  # (N, 19, 18): base, then perturbed
            start[:, 1:, :] += np.diag(self.delta)[None]
        else:
            start = x[:, None, :]
        rows = start.shape[1]
        s0 = np.repeat(self.s[:-1], rows)
        ode = self.ode
        atol = np.tile(self.settings.rtol * ode.scale, n * rows)

        def fun(tau, flat):
            return ode.rhs(s0 + tau, flat.reshape(-1, STATE)).ravel()

        sol = _solve_ivp()(fun, (0.0, h), start.ravel(), method=self.settings.method, rtol=self.settings.rtol,
                        atol=atol)
        if not sol.success:
            raise ConvergenceError(f"shooting integration failed: {sol.message}")
        end = sol.y[:, -1].reshape(n, rows, STATE)
        if not with_jacobian:
            return end[:, 0], None
        jac = (end[:, 1:, :] - end[:, :1, :]) / self.delta[None, :, None]  # (N, perturbed, out)
        return end[:, 0], np.transpose(jac, (0, 2, 1))

    # ---------------------------------------------------------------- Newton

    def unknowns(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """(p, x_1, ..., x_{N-1}) from the states x (N, 18) at the segments' starts."""
        return np.concatenate([p, x[1:].ravel()])

    def split(self, z: np.ndarray, lam: float) -> tuple[np.ndarray, np.ndarray]:
        p = z[:6]
        x = np.concatenate([self.start_state(p, lam)[None], z[6:].reshape(self.n - 1, STATE)])
        return x, p

    def residual(self, z: np.ndarray, lam: float, with_jacobian: bool):
        x, p = self.split(z, lam)
        ends, jac = self.flow(x, with_jacobian)
        sc = self.ode.scale
        gap = ((ends[:-1] - x[1:]) / sc).ravel()
        res = np.concatenate([gap, self.end_conditions(ends[-1], lam)])
        if not with_jacobian:
            return res, None
        n, size = self.n, 6 + STATE * (self.n - 1)
        # d start_state / dp by differences (cheap, no integration)
        dp = np.empty((STATE, 6))
        for i in range(6):
            step = np.zeros(6)
            step[i] = 1e-7 * (1.0 + abs(p[i]))
            dp[:, i] = (self.start_state(p + step, lam) - self.start_state(p - step, lam)) / (2 * step[i])
        de = np.empty((6, STATE))
        for i in range(STATE):
            step = np.zeros(STATE)
            step[i] = self.delta[i]
            de[:, i] = (self.end_conditions(ends[-1] + step, lam) - self.end_conditions(ends[-1] - step, lam)) / (2 * step[i])
        rows, cols, vals = [], [], []

        def block(r0, c0, m):
            rr, cc = np.nonzero(np.ones_like(m, dtype=bool))
            rows.append(r0 + rr)
            cols.append(c0 + cc)
            vals.append(m.ravel())

        for j in range(n):
            r0 = STATE * j
            phi = jac[j] / sc[:, None]  # scaled rows
            lhs = phi if j < n - 1 else de @ jac[j]
            if j == 0:
                block(r0, 0, lhs @ dp)
            else:
                block(r0, 6 + STATE * (j - 1), lhs)
            if j < n - 1:
                block(r0, 6 + STATE * j, -np.diag(1.0 / sc))
        matrix = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                               shape=(size, size)).tocsr()
        return res, matrix

    def newton(self, z: np.ndarray, lam: float) -> tuple[np.ndarray, int]:
        s = self.settings
        scale = np.concatenate([np.ones(6), np.tile(self.ode.scale, self.n - 1)])
        pscale = self._p_scale()
        scale[:6] = pscale
        for it in range(1, s.max_iterations + 1):
            res, jac = self.residual(z, lam, True)
            if not np.all(np.isfinite(res)):
                raise ConvergenceError(f"shooting: non-finite residual at load factor {lam:.6g}")
            try:
                dz = linear.solve(jac, -res)
            except (RuntimeError, np.linalg.LinAlgError) as exc:
                raise ConvergenceError(f"shooting: singular Jacobian at load factor {lam:.6g}") from exc
            z = z + dz
            if np.max(np.abs(dz) / scale) < s.tolerance:
                return z, it
            if not np.all(np.isfinite(z)) or np.max(np.abs(dz) / scale) > 1e3:
                break
        raise ConvergenceError(f"shooting: Newton did not converge at load factor {lam:.6g} "
                               f"in {s.max_iterations} iterations")

    def _p_scale(self) -> np.ndarray:
        sc = self.ode.scale
        if self.problem.start.slide is None:
            return np.concatenate([sc[0:3], sc[3:6]])
        return np.concatenate([[sc[15]], sc[0:2], sc[3:6]])

    def reference(self) -> np.ndarray:
        """The unknowns of the unloaded reference state (lam = 0)."""
        x = np.zeros((self.n, STATE))
        x[:, 6:15] = np.eye(3).ravel()
        return self.unknowns(x, np.zeros(6))

    def states(self, z: np.ndarray, lam: float) -> np.ndarray:
        """All N + 1 states of converged unknowns (the end state integrated)."""
        x, _ = self.split(z, lam)
        ends, _ = self.flow(x, False)
        return np.concatenate([x, ends[-1:]])


def _normal_pair(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    direction = direction / np.linalg.norm(direction)
    helper = np.eye(3)[int(np.argmin(np.abs(direction)))]
    n1 = np.cross(direction, helper)
    n1 /= np.linalg.norm(n1)
    return n1, np.cross(direction, n1)


@blas_on_one_thread
def solve_shooting(model_or_problem, load_factors=None, settings: ShootingSettings | None = None) -> ShootingPath:
    """Multiple-shooting solutions of a one-rod model (or a ShootingProblem) at increasing load
    factors (default 0, 1/72, ..., 1: the paper's 2.5-degree steps of a 180-degree twist), each
    from the previous ones. Raises ConvergenceError where a load step fails after halvings."""
    settings = settings or ShootingSettings()
    problem = model_or_problem if isinstance(model_or_problem, ShootingProblem) else problem_from_model(model_or_problem)
    lams = np.linspace(0.0, 1.0, 73) if load_factors is None else np.asarray(load_factors, dtype=float)
    if lams.ndim != 1 or len(lams) == 0 or np.any(np.diff(lams) <= 0) or lams[0] < 0:
        raise ModelError("load_factors must be increasing numbers from 0 or more")
    start = time.perf_counter()
    shooter = _Shooter(problem, settings)
    z = shooter.reference()
    history = [(0.0, z)]
    out, iterations = [], []
    for target in lams:
        if target == 0.0:
            out.append(shooter.states(z, 0.0))
            iterations.append(0)
            continue
        lam, _ = history[-1]
        step = target - lam
        halvings = 0
        while lam < target:
            trial = min(target, lam + step)
            guess = history[-1][1]
            if len(history) > 1:  # linear extrapolation from the last two solutions
                (l0, z0), (l1, z1) = history[-2], history[-1]
                guess = z1 + (trial - l1) / (l1 - l0) * (z1 - z0)
            try:
                z, its = shooter.newton(guess, trial)
            except ConvergenceError as exc:
                halvings += 1
                if halvings > settings.max_halvings:
                    raise ConvergenceError(f"shooting failed at load factor {trial:.6g} (last converged "
                                           f"{lam:.6g}): {exc}") from exc
                step *= 0.5
                continue
            lam = trial
            history = history[-1:] + [(lam, z)]
        out.append(shooter.states(z, target))
        iterations.append(its)
    return ShootingPath(problem, shooter.s, lams, np.array(out), iterations, time.perf_counter() - start, settings)


def _solve_ivp():
    """scipy's solve_ivp, imported on first use (scipy.integrate costs a fraction of a second)."""
    from scipy.integrate import solve_ivp

    return solve_ivp

"""Contact that never interpenetrates: a barrier on the gaps and a collision-free line search.

Each element is sampled into `segments` straight sub-segments. Sample positions are linear in
the unknowns (r = R + T0^T H q, DESIGN.md "Contact"): V = V0 + J q with a constant sparse J
(3 n_v x ndof), so gradients map back as J^T g and Hessians as J^T H J exactly.

The Incremental Potential Contact barrier (Li et al. 2020) of the IPC Toolkit (`ipctk`) acts on
the distances between those segments and the colliders' triangles, less the thicknesses:

- rods against colliders: minimum distance = the rods' contact radius r;
- rods against rods and a rod against itself (`Rod.self_contact`; neighbours along the rod
  within pi thicknesses of arc length excluded): minimum distance 2 r;

each a separate ipctk collision mesh, as a minimum distance is one number per mesh. The barrier
is zero beyond a gap `dhat` and grows without bound as a gap closes, so its energy added to
the elastic energy keeps contacts apart; the continuous collision check (`step_limit`) caps
every Newton step at the largest collision-free fraction, so no iterate ever passes through.
Friction (dynamics only) is IPC's lagged, smoothed Coulomb friction: normal forces and tangent
bases frozen at the start of each step, the force mu lambda along the slip above a slip speed
and a stiff viscous drag below it.

Colliders may move (keyframed or spinning rigid motions). Within a time step from t0 to t1 they
travel from their pose at t0 to their pose at t1 along the same straight vertex paths as the
rods' Newton steps: each step's collision check moves both, and the colliders advance by the
fraction of the way the check allows (`begin_step`, `step_limit`), so a prop that pushes a rope
pushes it through the barrier and never through the rope; Newton converges only once they have
arrived (`arrived`). Friction acts on the slip relative to the collider's own velocity.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from .errors import ConvergenceError, ModelError
from .model.colliders import ContactSettings

NEIGHBOUR_THICKNESSES = np.pi
"""Segments of one rod closer than this many thicknesses (contact radii) along it never contact
each other: they are neighbours on the centerline, not two strands touching. Pi radii of arc
bent to a radius of one radius, the tightest a tube folds, span a chord of two radii, the
contact distance; any less and a straight rope would touch itself."""


CCD_RESCALING = 0.9
"""The collision check returns this share of the time of impact."""

WHOLE_STEPS_EXACT = 2
"""After this many collision checks in a row that allowed Newton's whole step, the barrier's
Hessian is used as it is instead of projected onto positive semi-definite blocks."""


class ContactState(NamedTuple):
    """What contact looks like at a state: active pairs, smallest gap [m] (inf when none is
    near), total contact force [N] (the sum of the magnitudes on the sample points), its
    resultant on the rods (3,) [N, global] and the barrier energy [J]."""

    pairs: int
    min_gap: float
    force: float
    resultant: np.ndarray
    energy: float


class _Part:
    """One ipctk collision mesh: rod samples (and collider triangles), a minimum distance."""

    def __init__(self, ipctk, rest: np.ndarray, edges: np.ndarray, faces: np.ndarray, fixed: np.ndarray,
                 dmin: float, dhat: float, collide) -> None:
        self.mesh = ipctk.CollisionMesh(np.asfortranarray(rest), np.asfortranarray(edges, dtype=np.int32),
                                        np.asfortranarray(faces, dtype=np.int32))
        if collide is not None:
            self.mesh.can_collide = collide
        self.fixed = fixed  # positions of the non-rod vertices (n, 3)
        self.dmin, self.dhat = dmin, dhat
        self.collisions = ipctk.NormalCollisions()
        self.built_at = None  # the vertex positions `collisions` was last built at
        self.mu = np.zeros(len(rest))  # Coulomb coefficient per vertex (a pair takes the larger)

    def vertices(self, rods: np.ndarray) -> np.ndarray:
        return np.asfortranarray(np.vstack([rods, self.fixed]) if len(self.fixed) else rods)


class ContactSystem:
    """The contact geometry of a model and its barrier, built once; evaluated at states q."""

    def __init__(self, model) -> None:
        import ipctk

        # one thread: the toolkit's parallel sums would change the last bits from run to run,
        # and a rod resting on a symmetric support may then settle to either side
        ipctk.set_num_threads(1)
        # its error lines ("unable to project matrix onto positive semi-definite cone") would
        # reach the user's terminal for what is here a cut and retried step, reported as such
        ipctk.set_logger_level(ipctk.LoggerLevel.critical)
        self._ipctk = ipctk
        self.model = model
        settings = model.contact or ContactSettings()
        self.settings = settings
        mesh = model.mesh
        elements, xis, rod_of, edges = [], [], [], []
        count = 0
        for i, rod in enumerate(model.rods):
            k = settings.segments
            e = np.repeat(np.arange(rod.elements), k) + mesh.element_offset[i]
            xi = np.tile(np.arange(k) / k, rod.elements)
            if not rod.closed:
                e, xi = np.append(e, e[-1]), np.append(xi, 1.0)
            n = len(e)
            idx = count + np.arange(n)
            edges.append(np.stack([idx, np.roll(idx, -1)], 1) if rod.closed else np.stack([idx[:-1], idx[1:]], 1))
            elements.append(e)
            xis.append(xi)
            rod_of.append(np.full(n, i))
            count += n
        pts = mesh.points(np.concatenate(elements), np.concatenate(xis))
        self.vertex_rod = np.concatenate(rod_of)
        self.rest = pts.positions
        self.edges = np.concatenate(edges)
        # r = R + T0^T H q_e: three rows per sample point over its element's 14 unknowns
        local = np.einsum("nji,njk->nik", pts.frames, pts.H)  # (n, 3, 14)
        rows = np.repeat(3 * np.arange(count)[:, None] + np.arange(3), 14, axis=1).ravel()
        cols = np.repeat(pts.dofs[:, None, :], 3, axis=1).reshape(count, -1).ravel()
        self.J = sp.csr_matrix((local.ravel(), (rows, cols)), shape=(3 * count, mesh.dof_count))
        self.JT = self.J.T.tocsr()

        thickness = settings.thickness or max(rod.thickness for rod in model.rods)
        self.thickness = thickness
        self.dhat = settings.dhat or 0.01 * thickness
        self.stiffness = settings.stiffness or self._default_stiffness(pts)
        self.barrier = ipctk.BarrierPotential(self.dhat, self.stiffness)
        # additive CCD (Li et al. 2021): conservative, returns 90% of the time of impact, and is
        # orders of magnitude faster here than the exact Tight-Inclusion test on the near-parallel
        # segment-triangle pairs of a rope lying on a surface (measured 0.3 ms against 3 s)
        self._ccd = ipctk.AdditiveCCD(conservative_rescaling=CCD_RESCALING)
        self.parts = []
        size = float(np.ptp(self.rest, axis=0).max()) or 1.0
        if model.colliders:
            surfaces = [c.surface(size) for c in model.colliders]
            verts, faces, offset = [], [], count
            for v, f in surfaces:
                verts.append(v)
                faces.append(f + offset)
                offset += len(v)
            faces = np.concatenate(faces)
            self._collider_rest = [v for v, _ in surfaces]
            face_edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
            patch = np.concatenate([np.zeros(count), np.ones(offset - count)]).astype(np.int32)
            fixed = np.concatenate(verts)
            part = _Part(ipctk, np.vstack([self.rest, fixed]), np.vstack([self.edges, np.unique(face_edges, axis=0)]),
                         faces, fixed, thickness, self.dhat, ipctk.make_vertex_patches_filter(patch))
            # a pair's coefficient is the larger of its two vertices': the rods' are zero here, so
            # each collider's own (or the default) applies
            mu = [np.full(len(v), settings.friction if c.friction is None else c.friction)
                  for c, (v, _) in zip(model.colliders, surfaces)]
            part.mu = np.concatenate([np.zeros(count), *mu])
            self.parts.append(part)
        rod_pairs = len(model.rods) > 1 and model.contact is not None
        if rod_pairs or any(r.self_contact for r in model.rods):
            part = _Part(ipctk, self.rest, self.edges, np.zeros((0, 3), dtype=np.int32), np.zeros((0, 3)),
                         2.0 * thickness, self.dhat, self._rod_filter(model, pts, rod_pairs))
            part.mu = np.full(count, settings.friction)
            self.parts.append(part)
        self._has_friction = any(np.any(part.mu > 0) for part in self.parts)
        self._friction = ipctk.FrictionPotential(settings.slip_speed)
        self.moving = any(c.motion is not None for c in model.colliders)
        self._path = None  # colliders' vertices (start, end) of the current time step, and how far along
        self._along = 1.0
        self._whole = 0  # collision checks in a row, this Newton solve, that allowed the whole step
        if self.moving:
            self.place(0.0)

    # ------------------------------------------------------------------ moving colliders
    def _colliders_at(self, t: float) -> np.ndarray:
        return np.concatenate([c.placed(v, t) for c, v in zip(self.model.colliders, self._collider_rest)])

    def place(self, t: float) -> None:
        """Put the colliders where their motions have them at time t [s]."""
        if self.moving:
            self.parts[0].fixed = self._colliders_at(t)
            self._path, self._along = None, 1.0

    def begin_solve(self) -> None:
        """A Newton solve starts: its barrier Hessians are projected until its steps go through
        whole (see force_and_stiffness)."""
        self._whole = 0

    def begin_step(self, t0: float, t1: float) -> None:
        """Start a time step (and its Newton solve): the colliders at their pose of t0, to travel
        to that of t1 with the rods' Newton steps (step_limit)."""
        self.begin_solve()
        if self.moving:
            start = self._colliders_at(t0)
            self.parts[0].fixed = start
            self._path, self._along = (start, self._colliders_at(t1)), 0.0

    def arrived(self) -> bool:
        """Whether the colliders have reached the end of the current step's travel."""
        return self._along >= 1.0

    def collider_velocity(self, dt: float) -> np.ndarray | None:
        """The colliders' vertex velocities (n, 3) [m/s] over the current step, or None when
        they do not move."""
        return None if self._path is None else (self._path[1] - self._path[0]) / dt

    # ------------------------------------------------------------------ setup
    def _default_stiffness(self, pts) -> float:
        """A barrier stiffness whose force on one sample point at a gap of dhat / 2 is 100 times
        the weight that point carries (or, without gravity, of 1 g): stiff enough to hold the
        rods within dhat of their contacts, soft enough for Newton at their scale."""
        import ipctk

        model = self.model
        mesh = model.mesh
        length = mesh.element_length[pts.element] / self.settings.segments
        weight = float(np.max(mesh.mass_per_length[pts.element] * length)) * max(np.linalg.norm(model.gravity), 9.81)
        # measure the unit barrier's force on a point half dhat outside the minimum distance
        # of a triangle (the barrier acts on squared distances, so do not guess its form)
        dmin = self.thickness
        unit = ipctk.BarrierPotential(self.dhat, 1.0)
        probe = ipctk.CollisionMesh(np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                                              [0.25, 0.25, dmin + 0.5 * self.dhat]]),
                                    np.array([[0, 1], [1, 2], [2, 0]], dtype=np.int32),
                                    np.array([[0, 1, 2]], dtype=np.int32))
        x = np.asfortranarray(probe.rest_positions)
        c = ipctk.NormalCollisions()
        c.build(probe, x, self.dhat, dmin=dmin)
        force = float(np.abs(unit.gradient(c, probe, x)).max()) if len(c) else 0.0
        return 100.0 * weight / force if force > 0 else 1.0

    def _rod_filter(self, model, pts, rod_pairs: bool):
        """Which sample vertices may touch: different rods (when rods contact each other), or the
        same self-contacting rod beyond NEIGHBOUR_THICKNESSES of arc length."""
        ipctk = self._ipctk
        rods = self.vertex_rod
        n = len(rods)
        allowed = ipctk.make_vertex_patches_filter(rods.astype(np.int32)) if rod_pairs else None
        selfish = [i for i, rod in enumerate(model.rods) if rod.self_contact]
        if not selfish:
            return allowed
        near = {}
        for i in selfish:
            idx = np.flatnonzero(rods == i)
            s = pts.s[idx]
            length = model.rods[i].length
            # ipctk lets two edges touch when any pair of their end vertices may: to leave out the
            # edge pairs less than the neighbour reach apart, leave out vertex pairs up to that
            # reach plus two edges (the far ends of both)
            reach = NEIGHBOUR_THICKNESSES * self.thickness + 2.0 * float(np.max(np.diff(np.sort(s)), initial=0.0))
            for a in range(len(idx)):
                gap = np.abs(s[a + 1:] - s[a])
                if model.rods[i].closed:
                    gap = np.minimum(gap, length - gap)
                for b in np.flatnonzero(gap <= reach) + a + 1:
                    near[(int(idx[a]), int(idx[b]))] = False
        own = np.where(np.isin(rods, selfish), rods, -1 - np.arange(n)).astype(np.int32)
        same_selfish_rod = ~ipctk.make_vertex_patches_filter(own)  # pairs inside one self-contacting rod
        self_ok = same_selfish_rod & ipctk.make_sparse_filter(near, True)
        return self_ok if allowed is None else (allowed | self_ok)

    # ------------------------------------------------------------------ evaluation
    def vertices(self, q: np.ndarray) -> np.ndarray:
        """Sample positions (n_v, 3) [m] at q."""
        return self.rest + (self.J @ q).reshape(-1, 3)

    def _active(self, part: _Part, x: np.ndarray) -> None:
        part.collisions.build(part.mesh, x, part.dhat, dmin=part.dmin)
        part.built_at = x

    def energy(self, q: np.ndarray) -> float:
        """Barrier energy [J] at q (inf where a gap is closed)."""
        v = self.vertices(q)
        total = 0.0
        for part in self.parts:
            x = part.vertices(v)
            self._active(part, x)
            if len(part.collisions):
                total += float(self.barrier(part.collisions, part.mesh, x))
        return total

    def force_and_stiffness(self, q: np.ndarray, tangent: bool = True):
        """Generalized barrier force dB/dq (ndof,) and its Hessian (CSR) at q.

        While contacts form, the collision check cuts Newton's steps, and the Hessian is
        projected pair by pair onto positive semi-definite blocks, as IPC does: each step then
        heads downhill. Projected, it is not the tangent, and Newton converges only linearly (a
        tenth per iteration on a settling pile); so once WHOLE_STEPS_EXACT checks in a row have
        allowed the whole step, the Hessian is the exact one and Newton's rate quadratic again
        (the first 0.4 s of 10 ropes x 40 elements falling into a box, fixed steps of 1/300 s:
        8.5 iterations a step instead of 10.3, and no step cut instead of two)."""
        projection = self._ipctk.PSDProjectionMethod
        project = projection.NONE if self._whole >= WHOLE_STEPS_EXACT else projection.CLAMP
        v = self.vertices(q)
        n = 3 * len(v)
        g = np.zeros(n)
        h = None
        for part in self.parts:
            x = part.vertices(v)
            self._active(part, x)
            if not len(part.collisions):
                continue
            g += self.barrier.gradient(part.collisions, part.mesh, x)[:n]
            if tangent:
                try:
                    hp = self.barrier.hessian(part.collisions, part.mesh, x, project)
                except RuntimeError as exc:  # the toolkit's eigensolve of a degenerate pair: cut the step
                    raise ConvergenceError(f"the contact stiffness could not be evaluated ({exc})") from exc
                hp = hp.tocsr()[:n, :n]
                h = hp if h is None else h + hp
        return self._to_unknowns(g, h, tangent)

    def _to_unknowns(self, g: np.ndarray, h, tangent: bool, scale: float = 1.0):
        """A gradient (3 n_v,) and Hessian over the sample points as J^T g and scale J^T h J."""
        force = self.JT @ g
        if not tangent:
            return force, None
        if h is None:
            return force, sp.csr_matrix((self.J.shape[1], self.J.shape[1]))
        return force, scale * (self.JT @ h @ self.J).tocsr()

    # ------------------------------------------------------------------ friction
    def lag_friction(self, q: np.ndarray):
        """The lagged friction of a time step starting at q: each part's contacts at q with their
        normal forces and tangent bases frozen (IPC's lagged Coulomb friction), or None where no
        pair has friction."""
        if not self._has_friction:
            return None
        ipctk = self._ipctk
        v = self.vertices(q)
        lagged = []
        for part in self.parts:
            x = part.vertices(v)
            self._active(part, x)
            tangential = ipctk.TangentialCollisions()
            if len(part.collisions):
                tangential.build(part.mesh, x, part.collisions, self.barrier, part.mu, part.mu, max)
            lagged.append(tangential if len(tangential) else None)
        return lagged if any(t is not None for t in lagged) else None

    def friction_force_and_stiffness(self, lagged, q: np.ndarray, q0: np.ndarray, dt: float, tangent: bool = True):
        """Smoothed Coulomb friction force (ndof,) at the step's mean velocity (V(q) - V(q0)) / dt
        and its derivative with respect to q (CSR), for the contacts lagged at q0."""
        ipctk = self._ipctk
        velocity = (self.J @ (q - q0)).reshape(-1, 3) / dt
        n = 3 * len(velocity)
        g = np.zeros(n)
        h = None
        moving = self.collider_velocity(dt)
        for part, tangential in zip(self.parts, lagged):
            if tangential is None:
                continue
            if not len(part.fixed):
                x = part.vertices(velocity)
            else:  # the slip is relative to the collider's own motion
                other = np.zeros_like(part.fixed) if moving is None else moving
                x = np.asfortranarray(np.vstack([velocity, other]))
            g += self._friction.gradient(tangential, part.mesh, x)[:n]
            if tangent:
                hp = self._friction.hessian(tangential, part.mesh, x, ipctk.PSDProjectionMethod.CLAMP).tocsr()[:n, :n]
                h = hp if h is None else h + hp
        return self._to_unknowns(g, h, tangent, 1.0 / dt)

    def step_limit(self, q: np.ndarray, dq: np.ndarray) -> float:
        """A fraction of the step q -> q + dq that keeps every gap open (conservative continuous
        collision detection along the straight path: 90% of the time of impact), in [0, 1].

        Moving colliders travel the rest of their way through the current time step along with
        the rods, and are left at the fraction returned: the caller must take exactly that
        fraction of dq (Newton does, before its line search)."""
        v0, v1 = self.vertices(q), self.vertices(q + dq)
        travel = None if self._along >= 1.0 else self._path[1]
        alpha = 1.0
        for part in self.parts:
            x0 = part.vertices(v0)
            x1 = part.vertices(v1) if travel is None or not len(part.fixed) else np.asfortranarray(np.vstack([v1, travel]))
            if self._clear(part, x0, x1):
                continue
            a = self._ipctk.compute_collision_free_stepsize(part.mesh, x0, x1, min_distance=part.dmin,
                                                            narrow_phase_ccd=self._ccd)
            alpha = min(alpha, float(a))
        self._whole = self._whole + 1 if alpha >= 1.0 else 0
        if travel is not None:
            start, end = self._path
            self._along = 1.0 if alpha >= 1.0 else self._along + alpha * (1.0 - self._along)
            self.parts[0].fixed = end if self._along >= 1.0 else start + self._along * (end - start)
        return alpha

    @staticmethod
    def _clear(part: _Part, x0: np.ndarray, x1: np.ndarray) -> bool:
        """Whether the straight path x0 -> x1 provably keeps every gap of `part` open, so that
        the collision check would return the whole step: each point of a segment or triangle
        moves by at most the largest vertex move delta, so no distance shrinks by more than
        2 delta. The smallest distance D at x0 is that of the active pairs, and at least
        dmin + dhat for the others (a pair is active below that). Newton's later, small
        corrections pass; `2 delta <= s (D - dmin)` with s the check's own rescaling keeps a
        tenth of the gap, which the check would not have stopped at either."""
        if not np.array_equal(part.built_at, x0):
            return False  # the active pairs are not those of x0 (or none were built yet)
        delta = float(np.sqrt(np.max(np.einsum("ij,ij->i", x1 - x0, x1 - x0), initial=0.0)))
        nearest = float(np.sqrt(part.collisions.compute_minimum_distance(part.mesh, x0))) if len(part.collisions) \
            else part.dmin + part.dhat
        return 2.0 * delta <= CCD_RESCALING * (nearest - part.dmin)

    def check(self, q: np.ndarray, where: str = "the start") -> None:
        """Raise ModelError if a gap is closed at q (e.g. a rod placed inside a collider)."""
        v = self.vertices(q)
        for part in self.parts:
            x = part.vertices(v)
            self._active(part, x)
            if len(part.collisions) and not np.isfinite(self.barrier(part.collisions, part.mesh, x)):
                gap = np.sqrt(part.collisions.compute_minimum_distance(part.mesh, x))
                what = "a collider" if len(part.fixed) else "another rod or itself"
                raise ModelError(f"at {where} a rod is {gap:.3g} m from {what}, closer than the contact "
                                 f"thickness {part.dmin:.3g} m (interpenetrating)")

    def state(self, q: np.ndarray) -> ContactState:
        """Active pairs, smallest gap, total contact force and barrier energy at q."""
        v = self.vertices(q)
        pairs, gap, energy = 0, np.inf, 0.0
        g = np.zeros(3 * len(v))
        for part in self.parts:
            x = part.vertices(v)
            self._active(part, x)
            if not len(part.collisions):
                continue
            pairs += len(part.collisions)
            gap = min(gap, float(np.sqrt(part.collisions.compute_minimum_distance(part.mesh, x))) - part.dmin)
            energy += float(self.barrier(part.collisions, part.mesh, x))
            g += self.barrier.gradient(part.collisions, part.mesh, x)[: len(g)]
        per_point = -g.reshape(-1, 3)  # the barrier pushes the rods down its gradient
        return ContactState(pairs, gap, float(np.linalg.norm(per_point, axis=1).sum()), per_point.sum(axis=0), energy)

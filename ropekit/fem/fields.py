"""Fields along the rods from the unknowns q: positions, frames, strains, stress resultants.

Everything is evaluated from the element's own interpolation at any arc length, vectorized over
points. Moments are constitutive (Eq. 25c), in the deformed frame (i1, i2, i3):
M1 = GJ (rho1 - k1), M2 = EI2 (rho2 - k2), M3 = EI3 (rho3 - k3).

Forces come from equilibrium instead of F1 = EA e: the axial strain of cubic displacement
components oscillates inside an element (the membrane-locking mechanism), so EA e of an
axially stiff rod is noisy although the displacements converge. The element's nodal residual
(internal minus external generalized forces) conjugate to a pure translation of its first node
is exactly the section force there; inside the element the static balance dF/ds + f = 0 with
the dead loads (and, in dynamics, the inertia forces -m r'') carries it along. The value at a
point load is its left limit F(s-).
"""

from __future__ import annotations

import hashlib
from typing import Callable, NamedTuple, Sequence

import numpy as np

from .assembly import Assembler
from .element import point_strains, section_frames
from .loads import MomentLoads, distributed_per_length, element_dead_loads, point_forces
from .mass import element_mass
from .mesh import Points, point_z
from .shape import gauss, skew


class Fields(NamedTuple):
    s: np.ndarray  # (n,) [m]
    positions: np.ndarray  # (n, 3) [m], global
    frames: np.ndarray  # (n, 3, 3) rows i1, i2, i3, global components
    strains: np.ndarray  # (n, 4) e, rho1 - k1, rho2 - k2, rho3 - k3  [-, 1/m]
    forces: np.ndarray  # (n, 3) F1, F2, F3 [N], deformed frame
    moments: np.ndarray  # (n, 3) M1, M2, M3 [N m], deformed frame


def chart_z(mesh, chart, points: Points, q: np.ndarray) -> np.ndarray:
    """z (n, 8) at points in the element's chart: point_z with the end phi converted (chart.py)
    and the twist closed into rings added (Rod.twist_turns)."""
    z = point_z(points, q)
    delta = chart.end_conversions(mesh, q)[points.element]
    z[:, 6] += points.xi * delta
    z[:, 7] += delta / mesh.element_length[points.element]
    return z


def positions(points: Points, q: np.ndarray) -> np.ndarray:
    """Deformed centerline r = R + T0^T d at points (n, 3) [m]."""
    d = np.einsum("nij,nj->ni", points.H, q[points.dofs])
    return points.positions + np.einsum("nji,nj->ni", points.frames, d)


def _kept(cache: dict, key, limit: int, make: Callable):
    """cache[key], made by make() when missing; the cache is emptied once it holds `limit`."""
    if key not in cache:
        if len(cache) >= limit:
            cache.clear()
        cache[key] = make()
    return cache[key]


class FieldSampler:
    """Samples the fields of a model's states; holds the load data the force recovery needs."""

    def __init__(self, model) -> None:
        self.model = model
        self.mesh = model.mesh
        self.dead = element_dead_loads(model)
        self.moments = MomentLoads(model)
        self.per_length = distributed_per_length(model)
        self.point_forces = point_forces(model)
        starts = self.mesh.points(np.arange(self.mesh.element_count), np.zeros(self.mesh.element_count))
        # translation of an element's first node: delta d = T0 dx, delta d' = -k x delta d
        self._start_frames = starts.frames
        self._start_skew = skew(starts.curvatures)
        self._mass = None
        self._assembler = Assembler(self.mesh)
        self._points: dict = {}  # (rod, s bytes) -> Points: the same s are sampled in every time sample
        self._inertia_points: dict = {}  # the same key -> the Gauss points between elements' starts and s
        self._rods_points: dict = {}  # (rods, their s) -> Points of all of them, and their inertia's Gauss points
        self._start: dict = {}  # digest of a state -> start_forces: a bake samples every rod of each state

    def start_forces(self, q: np.ndarray, load_factor: float, acceleration: np.ndarray | None = None,
                     chart=None) -> np.ndarray:
        """Section force (E, 3) [N], global, at the first node of every element (kept for the
        last states asked: every rod of a state needs the same)."""
        digest = hashlib.blake2b(np.ascontiguousarray(q, dtype=float).tobytes(), digest_size=16)
        digest.update(np.float64(load_factor).tobytes())
        if acceleration is not None:
            digest.update(np.ascontiguousarray(acceleration, dtype=float).tobytes())
        if chart is not None:
            digest.update(chart.poles.tobytes())
            digest.update(chart.branches.tobytes())
        return _kept(self._start, digest.digest(), 256, lambda: self._start_forces(q, load_factor, acceleration, chart))

    def _start_forces(self, q, load_factor, acceleration, chart) -> np.ndarray:
        m = self.mesh
        residual = self._assembler.element_blocks(q, tangent=False, chart=chart)[1] - load_factor * self.dead
        if self.moments:
            residual -= load_factor * self.moments.element_forces(q, chart)
        if acceleration is not None:
            if self._mass is None:
                self._mass = element_mass(m)
            residual += np.einsum("eij,ej->ei", self._mass, acceleration[m.element_dofs])
        g_d, g_slope = residual[:, 0:3], residual[:, 3:6]
        local = g_d + np.einsum("eij,ej->ei", self._start_skew, g_slope)
        return -np.einsum("eji,ej->ei", self._start_frames, local)

    def inertia_integral(self, pts: Points, acceleration: np.ndarray, sub: Points | None = None) -> np.ndarray:
        """int from the element's start to s of m r'' ds (n, 3) [N], global, by 5-point Gauss
        (`sub`: the Gauss points, from inertia_points)."""
        m = self.mesh
        _, wg = gauss(5)
        n = len(pts.s)
        sub = self.inertia_points(pts) if sub is None else sub
        accel = np.einsum("nij,nj->ni", sub.H, acceleration[sub.dofs])
        accel = np.einsum("nji,nj->ni", sub.frames, accel).reshape(n, 5, 3)
        length = (pts.xi * m.element_length[pts.element])[:, None]
        return m.mass_per_length[pts.element][:, None] * length * np.einsum("q,nqc->nc", wg, accel)

    def inertia_points(self, pts: Points) -> Points:
        """The 5 Gauss points between each point's element start and the point."""
        xg, _ = gauss(5)
        return self.mesh.points(np.repeat(pts.element, 5), (pts.xi[:, None] * xg[None, :]).ravel())

    def rod_points(self, rod_index: int, s: np.ndarray) -> Points:
        """The mesh's point operators at arc lengths s of a rod, kept for the last few s (they
        depend on the reference only); callers only read them."""
        return _kept(self._points, (rod_index, s.tobytes()), 8, lambda: self.mesh.rod_points(rod_index, s))

    def fields(self, rod_index: int, s, q: np.ndarray, load_factor: float = 1.0,
               acceleration: np.ndarray | None = None, chart=None) -> Fields:
        """All fields of one rod at arc lengths s [m] in the state q (frames in `chart`,
        default the reference chart) at `load_factor`, with the inertia of `acceleration`
        (ndof,) in the force balance when given."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        pts = self.rod_points(rod_index, s)
        sub = None
        if acceleration is not None:
            sub = _kept(self._inertia_points, (rod_index, s.tobytes()), 8, lambda: self.inertia_points(pts))
        return self.fields_at(pts, s, q, load_factor, acceleration, chart, sub)

    def rods_fields(self, rods: Sequence[int], s: Sequence, q: np.ndarray, load_factor: float = 1.0,
                    acceleration: np.ndarray | None = None, chart=None) -> list[Fields]:
        """fields() of rods[i] at arc lengths s[i] for every i, in one evaluation of all their
        points (a groom's strands: one call per rod cost more than the fields themselves). The
        same values as fields() one rod at a time, to the bit."""
        if not len(rods):
            return []
        s = [np.atleast_1d(np.asarray(a, dtype=float)) for a in s]
        key = (tuple(int(r) for r in rods), b"".join(a.tobytes() for a in s), tuple(len(a) for a in s))

        def make():
            parts = [self.mesh.element_at(int(r), a) for r, a in zip(rods, s)]
            pts = self.mesh.points(np.concatenate([e for e, _ in parts]), np.concatenate([xi for _, xi in parts]))
            return pts, [None]  # the inertia's Gauss points, made when first needed

        pts, sub = _kept(self._rods_points, key, 2, make)
        if acceleration is not None and sub[0] is None:
            sub[0] = self.inertia_points(pts)
        whole = self.fields_at(pts, np.concatenate(s), q, load_factor, acceleration, chart, sub[0])
        bounds = np.concatenate([[0], np.cumsum([len(a) for a in s])])
        return [Fields(*(field[a:b] for field in whole)) for a, b in zip(bounds[:-1], bounds[1:])]

    def fields_at(self, pts: Points, s: np.ndarray, q: np.ndarray, load_factor: float = 1.0,
                  acceleration: np.ndarray | None = None, chart=None, sub: Points | None = None) -> Fields:
        """All fields at the mesh's points `pts` (any rods; at the rods' arc lengths s) in the
        state q: see fields(); `sub`, inertia_points(pts) if made already."""
        m = self.mesh
        chart = chart if chart is not None else m.reference_chart
        z = chart_z(m, chart, pts, q)
        poles = chart.at(pts.element)
        eps, _ = point_strains(z, pts.curvatures, poles)
        strains = eps - np.concatenate([np.zeros((len(s), 1)), m.natural_curvatures(pts)], axis=1)
        moments = m.stiffness[pts.element, 1:4] * strains[:, 1:4]
        along = pts.s - m.element_s0[pts.element]
        force = self.start_forces(q, load_factor, acceleration, chart)[pts.element]
        force -= load_factor * along[:, None] * self.per_length[pts.element]
        if acceleration is not None:
            force += self.inertia_integral(pts, acceleration, sub)
        for element, s_load, value in self.point_forces:
            passed = (pts.element == element) & (s_load < pts.s)
            force[passed] -= load_factor * value
        deformed = section_frames(z[:, 0:3], z[:, 6], poles) @ pts.frames
        return Fields(s, positions(pts, q), deformed, strains,
                      np.einsum("nij,nj->ni", deformed, force), moments)

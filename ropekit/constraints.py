"""Constraints as affine equations C(lam) q = c(lam) (DESIGN.md), eliminated by null spaces.

Every constraint of the model becomes a few rows over a few DOFs: a pin holds d(s) = H(s) q_e,
a clamp adds a . n1 = a . n2 = 0 for two unit vectors normal to the held tangent and prescribes
phi for the roll, a fix prescribes named unknowns, and a socket joint (Eq. 24) equates global
positions of two rods. Rows that share DOFs form a block; each block's solutions are
q_S = q_p + Z_S y_S with Z_S an orthonormal null-space basis from the SVD. All prescribed
motion scales with the load factor lam, so lam = 0 is the reference state: a clamp's `rotate`
turns its held frame by lam * angle, and a clamp that may `slide` holds only the two position
components normal to its slide direction.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

from .errors import ConstraintError
from .fem.shape import G0
from .model.model import DOF_NAMES, Clamp, Fix, Joint, Pin
from .model.motion import Riding, Spin


def _rotation():
    """scipy's Rotation, imported on use (scipy.spatial takes 0.2 s to import)."""
    from scipy.spatial.transform import Rotation

    return Rotation


class Row(NamedTuple):
    dofs: np.ndarray
    coefficients: np.ndarray
    value: float
    source: str


class Reduction(NamedTuple):
    """q = particular + basis @ y: every q of this form satisfies the constraints."""

    basis: sp.csr_matrix  # (ndof, nfree), orthonormal columns
    particular: np.ndarray  # (ndof,)


def _clamp_frame(clamp: Clamp, reference_frame: np.ndarray) -> np.ndarray:
    """The held frame at full load (rows i1, i2, i3, global): `direction` reached from the
    reference tangent by the smallest rotation, then turned by `roll` about it."""
    frame = reference_frame
    if clamp.direction is not None:
        d = np.asarray(clamp.direction, dtype=float)
        d = d / np.linalg.norm(d)
        axis = np.cross(frame[0], d)
        sin, cos = np.linalg.norm(axis), float(np.dot(frame[0], d))
        if sin > 1e-12:
            rot = _rotation().from_rotvec(axis / sin * np.arctan2(sin, cos))
        elif cos < 0:
            rot = _rotation().from_rotvec(frame[2] * np.pi)
        else:
            rot = _rotation().identity()
        frame = rot.apply(frame)
    if clamp.roll:
        frame = _rotation().from_rotvec(frame[0] * clamp.roll).apply(frame)
    return frame


def _roll(a: np.ndarray, i2: np.ndarray, pole: np.ndarray) -> float:
    """roll_angle of one tangent a and section axis i2 with plain floats (this runs for every
    clamp at every time step, where numpy's per-call overhead on 3-vectors dominates)."""
    ax, ay, az = (float(x) for x in a)
    px, py, pz = (float(x) for x in pole)
    n = math.sqrt(ax * ax + ay * ay + az * az)
    tx, ty, tz = ax / n, ay / n, az / n
    cx, cy, cz = py * tz - pz * ty, pz * tx - px * tz, px * ty - py * tx  # p x i1
    m = math.sqrt(cx * cx + cy * cy + cz * cz)
    cx, cy, cz = cx / m, cy / m, cz / m
    dx, dy, dz = ty * cz - tz * cy, tz * cx - tx * cz, tx * cy - ty * cx  # i1 x c2
    bx, by, bz = (float(x) for x in i2)
    return math.atan2(bx * dx + by * dy + bz * dz, bx * cx + by * cy + bz * cz)


def _normals(direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors normal to the unit `direction` and to each other (plain floats: this
    runs for every evaluation of the rows)."""
    x, y, z = (float(c) for c in direction)
    if abs(x) <= abs(y) and abs(x) <= abs(z):  # cross with the axis most normal to it
        n1 = (0.0, z, -y)
    elif abs(y) <= abs(z):
        n1 = (-z, 0.0, x)
    else:
        n1 = (y, -x, 0.0)
    size = math.sqrt(n1[0] ** 2 + n1[1] ** 2 + n1[2] ** 2)
    a, b, c = n1[0] / size, n1[1] / size, n1[2] / size
    return np.array([a, b, c]), np.array([y * c - z * b, z * a - x * c, x * b - y * a])


class _Item(NamedTuple):
    """Per-constraint data computed once: where it acts and the operators there."""

    constraint: object
    tag: str
    points: object  # mesh Points at the constrained arc length (one point)
    node_dofs: np.ndarray | None  # for Fix
    other: object  # Points on the other rod, for Joint
    dofs: np.ndarray  # every DOF any of its rows may involve
    held: np.ndarray | None  # a clamp's held frame at full load before any motion (rows, global)


class Carrier(NamedTuple):
    """A rigid motion that carries all the supports: `body` (a Spin or Keyframes) turns about and
    moves `origin` [m, global]."""

    body: object
    origin: np.ndarray

    def between(self, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(rotation, where origin is at t0, where at t1): r(t1) = c1 + rotation (r(t0) - c0)."""
        turn = self.body.matrix(t1) @ self.body.matrix(t0).T
        return turn, self.body.position(t0, self.origin), self.body.position(t1, self.origin)


class ConstraintSystem:
    """The affine constraints of a model, evaluated at (load factor, time) and eliminated."""

    def __init__(self, model) -> None:
        self.model = model
        mesh = model.mesh
        items = []

        def located(rod: str, at) -> tuple[np.ndarray, np.ndarray]:
            i = model.rod_index(rod)
            return mesh.element_at(i, model.rods[i].arc_length(at))

        # the operators at every constrained point from one evaluation (a groom has thousands)
        at = mesh.points_in_parts(*(located(con.rod, con.at) for con in model.constraints))
        joints = [con for con in model.constraints if isinstance(con, Joint)]
        others = iter(mesh.points_in_parts(*(located(con.other, con.other_at) for con in joints)))
        for index, (con, pts) in enumerate(zip(model.constraints, at)):
            tag = f"constraints[{index}] ({type(con).__name__.lower()} on {con.rod!r})"
            i = model.rod_index(con.rod)
            rod = model.rods[i]
            node_dofs = other = None
            if isinstance(con, Fix):
                node_dofs = mesh.node_dofs(i, rod.node_at(rod.arc_length(con.at)))
                dofs = node_dofs[[DOF_NAMES.index(name) for name in con.values]]
            elif isinstance(con, Joint):
                other = next(others)
                dofs = np.concatenate([pts.dofs[0][np.any(pts.H[0] != 0, axis=0)],
                                       other.dofs[0][np.any(other.H[0] != 0, axis=0)]])
            else:
                rows = pts.H[0] if isinstance(con, Pin) else np.vstack([pts.H[0], pts.G[0, [0, 1, 2, 6]]])
                dofs = pts.dofs[0][np.any(rows != 0, axis=0)]
            held = _clamp_frame(con, pts.frames[0]) if isinstance(con, Clamp) else None
            items.append(_Item(con, tag, pts, node_dofs, other, np.unique(dofs), held))
        self.items = items
        # a prescribed rotation moves with lam and its held roll takes the branch near the state,
        # which a cache keyed by lam would not see
        self.moving = any(getattr(it.constraint, "motion", None) is not None or
                          getattr(it.constraint, "rotate", None) is not None for it in items)
        self.blocks = self._blocks(mesh.dof_count)
        self._cache: dict = {}
        self.carrier = self._common_carrier()

    def _common_carrier(self) -> Carrier | None:
        """The rigid motion that carries every support, when there is one: every constraint a
        clamp or pin turned by one Spin about one held point (a hub), or riding on one rigid
        body (motion.Riding: the roots of a groom on a moving head). Else None."""
        motions, centers = set(), []
        for it in self.items:
            con = it.constraint
            if not isinstance(con, (Pin, Clamp)) or not isinstance(con.motion, (Spin, Riding)) or \
                    getattr(con, "slide", None) is not None or getattr(con, "rotate", None) is not None:
                return None
            motions.add(con.motion)
            centers.append(it.points.positions[0] if con.position is None else np.asarray(con.position, dtype=float))
        if len(motions) != 1:
            return None
        motion = motions.pop()
        if isinstance(motion, Riding):
            return Carrier(motion.body, motion.origin)
        if any(not np.allclose(c, centers[0], rtol=0.0, atol=1e-12) for c in centers):
            return None
        return Carrier(motion, centers[0])

    def _blocks(self, n: int) -> list[tuple[np.ndarray, list[int]]]:
        """Groups of constraints that share DOFs: (DOFs, item indices), fixed for the model."""
        parent = np.arange(n)

        def find(x: int) -> int:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for it in self.items:
            for d in it.dofs[1:]:
                ra, rb = find(int(it.dofs[0])), find(int(d))
                if ra != rb:
                    parent[max(ra, rb)] = min(ra, rb)
        groups: dict[int, list[int]] = {}
        for k, it in enumerate(self.items):
            if len(it.dofs):
                groups.setdefault(find(int(it.dofs[0])), []).append(k)
        return [(np.unique(np.concatenate([self.items[k].dofs for k in ks])), ks) for ks in groups.values()]

    def rows(self, lam: float, time: float = 0.0, near: np.ndarray | None = None,
             chart=None) -> list[list[Row]]:
        """Rows of every constraint at load factor lam and time [s] (for drivers), with held
        rolls expressed in the frame chart `chart` (default: the reference chart).

        A held roll angle is defined modulo 2 pi; with `near` (a state) it is taken on the
        branch closest to that state's phi, so a spinning support winds the rod instead of
        jumping back.
        """
        chart = chart if chart is not None else self.model.mesh.reference_chart
        out = []
        for it in self.items:
            con, pts, tag = it.constraint, it.points, it.tag
            t0, r0, dofs = pts.frames[0], pts.positions[0], pts.dofs[0]
            rows: list[Row] = []
            if isinstance(con, (Pin, Clamp)):
                target = r0 if con.position is None else np.asarray(con.position, dtype=float)
                if con.motion is not None:
                    target = con.motion.position(time, target)
                if getattr(con, "slide", None) is None:
                    d = t0 @ (lam * (target - r0))
                    rows += [Row(dofs, pts.H[0, c], d[c], tag) for c in range(3)]
                else:  # free along `slide`: hold the two global components normal to it
                    for n in _normals(con.slide):
                        rows.append(Row(dofs, (t0 @ n) @ pts.H[0], float(n @ (lam * (target - r0))), tag))
            if isinstance(con, Clamp):
                held = it.held
                if con.motion is not None:
                    held = held @ con.motion.matrix(time).T  # rows turned by the motion
                if lam != 1.0 and not np.array_equal(held, t0):
                    rot = _rotation().from_matrix(held.T @ t0)  # the rotation taking t0's rows to held's
                    held = _rotation().from_rotvec(lam * rot.as_rotvec()).apply(t0)
                if con.rotate is not None:
                    held = held @ con.rotate.matrix(lam).T  # rows turned by lam * angle
                local = held @ t0.T  # held frame in reference components, rows
                g_a = pts.G[0, 0:3]
                # tangent direction: a . n = 0 for the two section axes of the held frame
                rows += [Row(dofs, n @ g_a, -float(n @ G0[0:3]), tag) for n in (local[1], local[2])]
                phi = _roll(local[0], local[1], chart.at(pts.element)[0])
                if near is not None:
                    current = float(pts.G[0, 6] @ near[dofs])
                    phi += 2.0 * np.pi * np.round((current - phi) / (2.0 * np.pi))
                rows.append(Row(dofs, pts.G[0, 6], phi, tag))
            if isinstance(con, Fix):
                for name, value in con.values.items():
                    k = DOF_NAMES.index(name)
                    rows.append(Row(it.node_dofs[k: k + 1], np.ones(1), lam * float(value), tag))
            if isinstance(con, Joint):
                other = it.other
                gap = other.positions[0] - r0
                a, b = t0.T @ pts.H[0], other.frames[0].T @ other.H[0]
                both = np.concatenate([dofs, other.dofs[0]])
                rows += [Row(both, np.concatenate([a[c], -b[c]]), lam * gap[c], tag) for c in range(3)]
            out.append(rows)
        return out

    def reduce(self, lam: float, time: float = 0.0, near: np.ndarray | None = None,
               chart=None) -> Reduction:
        """Null-space basis and particular solution at load factor lam and time (roll angles in
        `chart`, on the branch nearest the state `near`). Cached by lam and chart when no
        support moves."""
        chart = chart if chart is not None else self.model.mesh.reference_chart
        key = (lam, chart.key) if not self.moving else None
        if key is not None and key in self._cache:
            return self._cache[key]
        red = self._reduce(self.rows(lam, time, near, chart))
        if key is not None:
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = red
        return red

    def _block_systems(self, rows_per_item: list[list[Row]]):
        """Per block: (DOFs, dense C (rows x DOFs), c, the rows) of C q_S = c."""
        out = []
        for dofs, members in self.blocks:
            where = {int(d): k for k, d in enumerate(dofs)}
            block_rows = [r for k in members for r in rows_per_item[k]]
            c = np.zeros((len(block_rows), len(dofs)))
            rhs = np.array([r.value for r in block_rows])
            for k, r in enumerate(block_rows):
                for d, coef in zip(r.dofs, r.coefficients):
                    if coef != 0.0:
                        c[k, where[int(d)]] += coef
            out.append((dofs, c, rhs, block_rows))
        return out

    def consistent_rates(self, q: np.ndarray, v: np.ndarray, a: np.ndarray, time: float,
                         chart=None, step: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
        """v, a with their constrained components replaced by the supports' own motion.

        Differentiating C(t) q = c(t): C v = c' - C' q and C a = c'' - C'' q - 2 C' v. The
        components of v and a in range(C^T) are set to satisfy these (C' and c' by central
        differences in t, the drivers being smooth); the components along the free directions
        are kept. Newmark's own update of prescribed unknowns, (x - predictor) / (beta dt^2),
        is noise that grows as dt shrinks; this keeps it out of the next step.
        """
        v, a = v.copy(), a.copy()
        now = self._block_systems(self.rows(1.0, time, q, chart))
        if not self.moving:
            before = after = now
        else:
            before = self._block_systems(self.rows(1.0, time - step, q, chart))
            after = self._block_systems(self.rows(1.0, time + step, q, chart))
        for (dofs, c, rhs, _), (_, cm, rm, _), (_, cp, rp, _) in zip(now, before, after):
            dc, drhs = (cp - cm) / (2 * step), (rp - rm) / (2 * step)
            ddc, ddrhs = (cp - 2 * c + cm) / step**2, (rp - 2 * rhs + rm) / step**2
            pinv = np.linalg.pinv(c, rcond=1e-10)
            qs, vs = q[dofs], v[dofs]
            vs = vs + pinv @ (drhs - dc @ qs - c @ vs)
            a[dofs] += pinv @ (ddrhs - ddc @ qs - 2.0 * dc @ vs - c @ a[dofs])
            v[dofs] = vs
        return v, a

    def _reduce(self, rows_per_item: list[list[Row]]) -> Reduction:
        n = self.model.mesh.dof_count
        particular = np.zeros(n)
        constrained = np.zeros(n, dtype=bool)
        anchors, row_parts, value_parts, lengths = [], [], [], []
        for dofs, c, rhs, block_rows in self._block_systems(rows_per_item):
            u, sv, vt = np.linalg.svd(c)
            rank = int(np.sum(sv > 1e-10 * sv[0])) if sv.size and sv[0] > 0 else 0
            qs = vt[:rank].T @ ((u[:, :rank].T @ rhs) / sv[:rank])
            if np.linalg.norm(c @ qs - rhs) > 1e-8 * (1.0 + np.linalg.norm(rhs)):
                sources = sorted({r.source for r in block_rows})
                raise ConstraintError(f"conflicting constraints: {', '.join(sources)}")
            particular[dofs] = qs
            constrained[dofs] = True
            for vec in vt[rank:]:
                keep = np.abs(vec) > 1e-14
                anchors.append(int(dofs[0]))
                row_parts.append(dofs[keep])
                value_parts.append(vec[keep])
                lengths.append(int(keep.sum()))
        # free DOFs are identity columns; every column is ordered by its first DOF so that the
        # reduced tangent keeps the band structure of the full one
        free = np.flatnonzero(~constrained)
        order = np.argsort(np.concatenate([free, np.array(anchors, dtype=int)]), kind="stable")
        rank_of = np.empty(len(order), dtype=int)
        rank_of[order] = np.arange(len(order))
        row_index = np.concatenate([free] + row_parts).astype(int)
        col_index = np.concatenate([rank_of[: len(free)], np.repeat(rank_of[len(free):], lengths)])
        values = np.concatenate([np.ones(len(free))] + value_parts)
        # CSR straight from the entries (unique, sorted by row then column): scipy's coordinate
        # path costs more than the whole SVD for a moving clamp, which is reduced every step
        entry = np.lexsort((col_index, row_index))
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(row_index, minlength=n), out=indptr[1:])
        basis = sp.csr_matrix((values[entry], col_index[entry], indptr), shape=(n, len(order)))
        basis.has_sorted_indices = True
        return Reduction(basis, particular)


def reduce(model, lam: float, time: float = 0.0, near: np.ndarray | None = None, chart=None) -> Reduction:
    """Null-space basis and particular solution of the model's constraints (see ConstraintSystem)."""
    return model.constraint_system.reduce(lam, time, near, chart)

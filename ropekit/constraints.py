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
from .fem.element import roll_angle
from .fem.shape import G0
from .model.model import DOF_NAMES, Clamp, Fix, Joint, Pin
from .model.motion import Riding, Spin


def _rotation():
    """scipy's Rotation, imported on use (scipy.spatial takes 0.2 s to import)."""
    from scipy.spatial.transform import Rotation

    return Rotation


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


class Stack(NamedTuple):
    """Blocks of constraint equations of one shape: matrix[b] @ q[dofs[b]] = values[b]."""

    dofs: np.ndarray  # (m, k) global DOFs of each block
    matrix: np.ndarray  # (m, r, k)
    values: np.ndarray  # (m, r)
    sources: list[str]  # (m,) the constraints of each block, for error messages


class _Supports:
    """Pins and clamps of one kind and motion, their rows evaluated for all at once (the roots
    of a groom are thousands of clamps riding on one head): rows over each item's 14 element
    DOFs, (m, 3 or 2 position rows [+ 3 frame rows], 14)."""

    def __init__(self, items: list[_Item]) -> None:
        first = items[0].constraint
        self.clamp = isinstance(first, Clamp)
        self.motion = first.motion
        self.slide = getattr(first, "slide", None) is not None
        self.rotates = [getattr(it.constraint, "rotate", None) for it in items]
        self.tags = [it.tag for it in items]
        pts = [it.points for it in items]
        self.element = np.array([p.element[0] for p in pts])
        self.dofs = np.array([p.dofs[0] for p in pts])  # (m, 14)
        self.t0 = np.array([p.frames[0] for p in pts])  # (m, 3, 3)
        self.r0 = np.array([p.positions[0] for p in pts])
        self.H = np.array([p.H[0] for p in pts])  # (m, 3, 14)
        self.Ga = np.array([p.G[0, 0:3] for p in pts])  # (m, 3, 14)
        self.Gphi = np.array([p.G[0, 6] for p in pts])  # (m, 14)
        self.base = np.array([p.positions[0] if it.constraint.position is None else it.constraint.position
                              for p, it in zip(pts, items)], dtype=float)
        if self.slide:  # the two global directions held, normal to each item's slide
            self.normals = np.array([_normals(np.asarray(it.constraint.slide, dtype=float)) for it in items])
        if self.clamp:
            self.held = np.array([it.held for it in items])
        self._rotated = any(r is not None for r in self.rotates)
        self._last: tuple | None = None  # (lam, time, chart, rows before the roll's branch)

    def rows(self, lam: float, time: float, near: np.ndarray | None, chart) -> tuple[np.ndarray, np.ndarray]:
        """(coefficients (m, r, 14), values (m, r)) at load factor lam and time [s], held rolls
        on the branch nearest the state `near` (if given). The rows of the last lam, time and
        chart are kept: a dynamic step reduces its constraints at its end time and then makes
        its rates consistent there (1,000 riding clamps: 1 ms a call)."""
        last = self._last
        if last is None or last[0] != lam or last[1] != time or last[2] is not chart:
            last = self._last = (lam, time, chart, self._rows(lam, time, chart))
        coef, value = last[3]
        if near is None or not self.clamp:
            return coef, value
        phi = value[:, -1]
        current = np.sum(self.Gphi * near[self.dofs], axis=1)
        value = value.copy()
        value[:, -1] = phi + 2.0 * np.pi * np.round((current - phi) / (2.0 * np.pi))
        return coef, value

    def _rows(self, lam: float, time: float, chart) -> tuple[np.ndarray, np.ndarray]:
        """rows, with held rolls on the chart's own branch."""
        target = self.base if self.motion is None else np.broadcast_to(self.motion.position(time, self.base),
                                                                       self.base.shape)
        move = lam * (target - self.r0)  # (m, 3) global
        if self.slide:
            coef = np.einsum("mij,mnj,mik->mnk", self.t0, self.normals, self.H)  # (T0 n) . d
            value = np.einsum("mni,mi->mn", self.normals, move)
        else:
            coef, value = self.H, _apply(self.t0, move)
        if not self.clamp:
            return coef, value
        held = self.held
        if self.motion is not None:
            held = held @ self.motion.matrix(time).T  # rows turned by the motion
        if lam != 1.0:
            moved = np.array([not np.array_equal(h, t) for h, t in zip(held, self.t0)])
            if moved.any():  # the rotation taking t0's rows to held's, scaled by lam
                rot = _rotation().from_matrix(np.einsum("mji,mjk->mik", held[moved], self.t0[moved]))
                turn = _rotation().from_rotvec(lam * rot.as_rotvec()).as_matrix()
                held = held.copy()
                held[moved] = np.einsum("mkj,mij->mki", self.t0[moved], turn)  # each row turned
        if self._rotated:
            held = np.array([h if r is None else h @ r.matrix(lam).T for h, r in zip(held, self.rotates)])
        local = held @ self.t0.transpose(0, 2, 1)  # held frame in reference components, rows
        # tangent direction: a . n = 0 for the two section axes of the held frame; roll by phi
        tangent = local[:, 1:3] @ self.Ga
        phi = roll_angle(local[:, 0], local[:, 1], chart.at(self.element))
        coef = np.concatenate([coef, tangent, self.Gphi[:, None]], axis=1)
        value = np.concatenate([value, -local[:, 1:3] @ G0[0:3], phi[:, None]], axis=1)
        return coef, value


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
    """The affine constraints of a model, evaluated at (load factor, time) and eliminated.

    Constraints that share DOFs form a block. A pin or clamp alone in its block (every root of
    a groom, the ends of most ropes) is evaluated with the others of its kind and motion as one
    array (_Supports) and its block solved in a batch (Stack); the other blocks (fixes, joints,
    supports that share a node) are gathered row by row.
    """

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
        self._group(self.blocks)
        self._cache: dict = {}
        self._factors: list = []  # (matrix, its factorization) of each stack of the last reduction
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

    def _group(self, blocks: list[tuple[np.ndarray, list[int]]]) -> None:
        """Sort the items into _Supports (every pin and clamp) and the blocks into batches of
        lone supports (one Stack per _Supports and column pattern) and the rest."""
        keyed: dict[tuple, list[int]] = {}
        for k, it in enumerate(self.items):
            con = it.constraint
            if isinstance(con, (Pin, Clamp)):
                key = (type(con), getattr(con, "slide", None) is not None, id(con.motion))
                keyed.setdefault(key, []).append(k)
        self.supports = [_Supports([self.items[k] for k in ks]) for ks in keyed.values()]
        self._support_of = {k: (g, j) for g, ks in enumerate(keyed.values()) for j, k in enumerate(ks)}
        lone: dict[tuple, list[tuple[int, np.ndarray, np.ndarray]]] = {}
        self._mixed = []
        for dofs, members in blocks:
            k = members[0]
            if len(members) == 1 and k in self._support_of:
                g, j = self._support_of[k]
                element_dofs = self.items[k].points.dofs[0]
                cols = np.flatnonzero(np.isin(element_dofs, dofs))
                cols = cols[np.argsort(element_dofs[cols])]  # the block's DOFs in ascending order
                lone.setdefault((g, tuple(cols)), []).append((j, element_dofs[cols]))
            else:
                self._mixed.append((dofs, members))
        # per batch: its _Supports, the members' positions in it, their columns of the 14 element
        # DOFs, and the block DOFs (m, k)
        self._lone = [(g, np.array([j for j, _ in entries]), np.array(cols), np.array([d for _, d in entries]))
                      for (g, cols), entries in lone.items()]

    def stacks(self, lam: float, time: float = 0.0, near: np.ndarray | None = None, chart=None) -> list[Stack]:
        """Every block's equations at load factor lam and time [s] (for drivers), with held rolls
        expressed in the frame chart `chart` (default: the reference chart).

        A held roll angle is defined modulo 2 pi; with `near` (a state) it is taken on the
        branch closest to that state's phi, so a spinning support winds the rod instead of
        jumping back.
        """
        chart = chart if chart is not None else self.model.mesh.reference_chart
        rows = [group.rows(lam, time, near, chart) for group in self.supports]
        out = []
        for g, members, cols, dofs in self._lone:
            coef, value = rows[g]
            tags = self.supports[g].tags
            out.append(Stack(dofs, coef[members][:, :, cols], value[members], [tags[j] for j in members]))
        for dofs, members in self._mixed:
            where = {int(d): k for k, d in enumerate(dofs)}
            block_rows = [r for k in members for r in self._item_rows(k, lam, rows)]
            c = np.zeros((len(block_rows), len(dofs)))
            for k, (row_dofs, coefficients, _) in enumerate(block_rows):
                for d, coef in zip(row_dofs, coefficients):
                    if coef != 0.0:
                        c[k, where[int(d)]] += coef
            rhs = np.array([value for _, _, value in block_rows])
            sources = ", ".join(sorted({self.items[k].tag for k in members}))
            out.append(Stack(dofs[None], c[None], rhs[None], [sources]))
        return out

    def _item_rows(self, k: int, lam: float, support_rows) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """(DOFs, coefficients, value) of each row of item k."""
        it = self.items[k]
        con = it.constraint
        if k in self._support_of:
            g, j = self._support_of[k]
            coef, value = support_rows[g]
            return [(it.points.dofs[0], coef[j, r], float(value[j, r])) for r in range(coef.shape[1])]
        if isinstance(con, Fix):
            return [(it.node_dofs[DOF_NAMES.index(name):][:1], np.ones(1), lam * float(value))
                    for name, value in con.values.items()]
        # a joint: equal global positions of the two rods' points
        pts, other = it.points, it.other
        gap = other.positions[0] - pts.positions[0]
        a, b = pts.frames[0].T @ pts.H[0], other.frames[0].T @ other.H[0]
        both = np.concatenate([pts.dofs[0], other.dofs[0]])
        return [(both, np.concatenate([a[c], -b[c]]), lam * gap[c]) for c in range(3)]

    def reduce(self, lam: float, time: float = 0.0, near: np.ndarray | None = None,
               chart=None) -> Reduction:
        """Null-space basis and particular solution at load factor lam and time (roll angles in
        `chart`, on the branch nearest the state `near`). Cached by lam and chart when no
        support moves."""
        chart = chart if chart is not None else self.model.mesh.reference_chart
        key = (lam, chart.key) if not self.moving else None
        if key is not None and key in self._cache:
            return self._cache[key]
        red = self._reduce(self.stacks(lam, time, near, chart))
        if key is not None:
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = red
        return red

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
        now = self.stacks(1.0, time, q, chart)
        if not self.moving:
            before = after = now
        else:
            before = self.stacks(1.0, time - step, q, chart)
            after = self.stacks(1.0, time + step, q, chart)
        for st, sm, sp_ in zip(now, before, after):
            c, rhs, dofs = st.matrix, st.values, st.dofs
            dc, drhs = (sp_.matrix - sm.matrix) / (2 * step), (sp_.values - sm.values) / (2 * step)
            ddc, ddrhs = (sp_.matrix - 2 * c + sm.matrix) / step**2, (sp_.values - 2 * rhs + sm.values) / step**2
            pinv = self._pseudo_inverse(c)  # (m, k, r)
            qs, vs = q[dofs], v[dofs]
            vs = vs + _apply(pinv, drhs - _apply(dc, qs) - _apply(c, vs))
            a[dofs] += _apply(pinv, ddrhs - _apply(ddc, qs) - 2.0 * _apply(dc, vs) - _apply(c, a[dofs]))
            v[dofs] = vs
        return v, a

    def _pseudo_inverse(self, c: np.ndarray, rcond: float = 1e-10) -> np.ndarray:
        """Pseudo-inverses (m, k, r) of the stack of matrices c (m, r, k), singular values
        below rcond times each one's largest taken as zero (numpy's pinv), from the
        factorization that the last reduction made of the same matrices where there is one: a
        step reduces its constraints at its end time and then makes its rates consistent there.
        For blocks of full row rank, C^+ = Q1 R1^-T from C^T = Q1 R1."""
        for matrix, factors in self._factors:
            if matrix.shape == c.shape and np.array_equal(matrix, c):
                break
        else:
            return np.linalg.pinv(c, rcond=rcond)
        if factors[0] == "qr":
            _, q1, r1 = factors
            return q1 @ np.linalg.inv(np.swapaxes(r1, 1, 2))
        _, u, sv, vt = factors
        kept = sv > rcond * sv.max(axis=1, initial=0.0, keepdims=True)
        inverse = np.divide(1.0, sv, out=np.zeros_like(sv), where=kept)
        r = sv.shape[1]  # min(rows, columns): the singular vectors that pair with sv
        return np.swapaxes(vt[:, :r], 1, 2) @ (inverse[:, :, None] * np.swapaxes(u[:, :, :r], 1, 2))

    @staticmethod
    def _factor(c: np.ndarray) -> tuple:
        """("qr", Q1 (m, k, r), R1 (m, r, r)) and the null spaces (m, k - r, k) from the
        complete QR of C^T (m, k, r) when every block clearly has full row rank (a fifth of an
        SVD's cost; 1,000 riding clamps are reduced every step), else ("svd", u, sv, vt) and
        None: the SVD ranks each block itself."""
        m, r, k = c.shape
        if 0 < r <= QR_ROWS and r < k:
            q, rr = np.linalg.qr(np.swapaxes(c, 1, 2), mode="complete")  # (m, k, k), (m, k, r)
            diag = np.abs(np.diagonal(rr, axis1=1, axis2=2))
            # the smallest singular value is at least about 4^-r times |R|'s smallest diagonal
            # entry, so with few rows a clear diagonal means the SVD would find full rank too
            if np.all(diag.min(axis=1) > QR_RANK_MARGIN * diag.max(axis=1)):
                return ("qr", q[:, :, :r], rr[:, :r, :]), np.swapaxes(q[:, :, r:], 1, 2)
        u, sv, vt = np.linalg.svd(c)  # (m, r, r), (m, min(r, k)), (m, k, k)
        return ("svd", u, sv, vt), None

    def _reduce(self, stacks: list[Stack]) -> Reduction:
        n = self.model.mesh.dof_count
        self._factors = []
        particular = np.zeros(n)
        constrained = np.zeros(n, dtype=bool)
        anchors, row_parts, value_parts, lengths = [], [], [], []
        for st in stacks:
            factors, null = self._factor(st.matrix)
            self._factors.append((st.matrix, factors))
            if factors[0] == "qr":  # full row rank: q = Q1 R1^-T c, the minimum-norm solution
                _, q1, r1 = factors
                y = np.linalg.solve(np.swapaxes(r1, 1, 2), st.values[:, :, None])[:, :, 0]
                parts = [(np.arange(len(st.dofs)), _apply(q1, y), null)]
            else:
                _, u, sv, vt = factors
                top = sv[:, :1] if sv.shape[1] else np.zeros((len(sv), 1))
                rank = np.where(top[:, 0] > 0, np.sum(sv > 1e-10 * top, axis=1), 0)
                parts = []
                for rk in np.unique(rank):
                    sel = np.flatnonzero(rank == rk)
                    v = vt[sel]
                    qs = np.einsum("mik,mi->mk", v[:, :rk],
                                   np.einsum("mri,mr->mi", u[sel][:, :, :rk], st.values[sel]) / sv[sel][:, :rk])
                    parts.append((sel, qs, v[:, rk:]))
            for sel, qs, null in parts:
                dofs, c, rhs = st.dofs[sel], st.matrix[sel], st.values[sel]
                misfit = np.linalg.norm(_apply(c, qs) - rhs, axis=1) > 1e-8 * (1.0 + np.linalg.norm(rhs, axis=1))
                if misfit.any():
                    raise ConstraintError(f"conflicting constraints: {st.sources[sel[np.argmax(misfit)]]}")
                particular[dofs] = qs
                constrained[dofs] = True
                # null (m, k - rank, k): each row a basis column anchored at its first DOF
                keep = np.abs(null) > 1e-14
                anchors.append(np.repeat(dofs[:, 0], null.shape[1]))
                row_parts.append(np.broadcast_to(dofs[:, None, :], null.shape)[keep])
                value_parts.append(null[keep])
                lengths.append(keep.sum(axis=2).ravel())
        # free DOFs are identity columns; every column is ordered by its first DOF so that the
        # reduced tangent keeps the band structure of the full one
        free = np.flatnonzero(~constrained)
        anchors = np.concatenate([np.zeros(0, dtype=int)] + anchors).astype(int)
        order = np.argsort(np.concatenate([free, anchors]), kind="stable")
        rank_of = np.empty(len(order), dtype=int)
        rank_of[order] = np.arange(len(order))
        row_index = np.concatenate([free] + row_parts).astype(int)
        col_index = np.concatenate([rank_of[: len(free)],
                                    np.repeat(rank_of[len(free):], np.concatenate([np.zeros(0, dtype=int)] + lengths))])
        values = np.concatenate([np.ones(len(free))] + value_parts)
        # CSR straight from the entries (unique, sorted by row then column): scipy's coordinate
        # path costs more than the whole SVD for a moving clamp, which is reduced every step
        entry = np.lexsort((col_index, row_index))
        indptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(row_index, minlength=n), out=indptr[1:])
        basis = sp.csr_matrix((values[entry], col_index[entry], indptr), shape=(n, len(order)))
        basis.has_sorted_indices = True
        return Reduction(basis, particular)


QR_ROWS, QR_RANK_MARGIN = 8, 1e-6
"""A block of at most QR_ROWS constraints is factored by QR when its R's smallest diagonal
entry exceeds QR_RANK_MARGIN of its largest; otherwise by SVD, which ranks it (singular values
above 1e-10 of the largest)."""


def _apply(matrices: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """matrices[b] @ vectors[b] for stacks (m, r, k) and (m, k)."""
    return (matrices @ vectors[:, :, None])[:, :, 0]


def reduce(model, lam: float, time: float = 0.0, near: np.ndarray | None = None, chart=None) -> Reduction:
    """Null-space basis and particular solution of the model's constraints (see ConstraintSystem)."""
    return model.constraint_system.reduce(lam, time, near, chart)

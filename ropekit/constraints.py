"""Constraints as affine equations C(lam) q = c(lam) (DESIGN.md), eliminated by null spaces.

Every constraint of the model becomes a few rows over a few DOFs: a pin holds d(s) = H(s) q_e,
a clamp adds a . n1 = a . n2 = 0 for two unit vectors normal to the held tangent and prescribes
phi for the roll, a fix prescribes named unknowns, and a socket joint (Eq. 24) equates global
positions of two rods. Rows that share DOFs form a block; each block's solutions are
q_S = q_p + Z_S y_S with Z_S an orthonormal null-space basis from the SVD. All prescribed
motion scales with the load factor lam, so lam = 0 is the reference state.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.spatial.transform import Rotation

from .errors import ConstraintError
from .fem.element import roll_angle
from .fem.shape import G0
from .model.model import DOF_NAMES, Clamp, Fix, Joint, Pin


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
            rot = Rotation.from_rotvec(axis / sin * np.arctan2(sin, cos))
        elif cos < 0:
            rot = Rotation.from_rotvec(frame[2] * np.pi)
        else:
            rot = Rotation.identity()
        frame = rot.apply(frame)
    if clamp.roll:
        frame = Rotation.from_rotvec(frame[0] * clamp.roll).apply(frame)
    return frame


def constraint_rows(model, lam: float, time: float = 0.0, near: np.ndarray | None = None) -> list[Row]:
    """All constraint rows of the model at load factor lam and time [s] (for drivers).

    A held roll angle is defined modulo 2 pi; with `near` (a state) it is taken on the branch
    closest to that state's phi, so a spinning support winds the rod instead of jumping back.
    """
    mesh = model.mesh
    rows: list[Row] = []
    for index, con in enumerate(model.constraints):
        tag = f"constraints[{index}] ({type(con).__name__.lower()} on {con.rod!r})"
        i = model.rod_index(con.rod)
        rod = model.rods[i]
        s = rod.arc_length(con.at)
        pts = mesh.rod_points(i, s)
        t0, r0, dofs = pts.frames[0], pts.positions[0], pts.dofs[0]
        if isinstance(con, (Pin, Clamp)):
            target = r0 if con.position is None else np.asarray(con.position, dtype=float)
            if con.motion is not None:
                target = con.motion.position(time, target)
            d = t0 @ (lam * (target - r0))
            for c in range(3):
                rows.append(Row(dofs, pts.H[0, c], d[c], tag))
        if isinstance(con, Clamp):
            held = _clamp_frame(con, t0)
            if con.motion is not None:
                held = con.motion.rotation(time).apply(held)
            rot = Rotation.from_matrix(held.T @ t0)  # held^T = R t0^T
            frame = Rotation.from_rotvec(lam * rot.as_rotvec()).apply(t0)
            local = frame @ t0.T  # held frame in reference components, rows
            g_a = pts.G[0, 0:3]
            # tangent direction: a . n = 0 for the two section axes of the held frame
            for n in (local[1], local[2]):
                rows.append(Row(dofs, n @ g_a, -float(n @ G0[0:3]), tag))
            phi = roll_angle(local[0:1], local[1:2], mesh.poles[pts.element[0]][None])[0]
            if near is not None:
                current = float(pts.G[0, 6] @ near[dofs])
                phi += 2.0 * np.pi * np.round((current - phi) / (2.0 * np.pi))
            rows.append(Row(dofs, pts.G[0, 6], phi, tag))
        if isinstance(con, Fix):
            node = rod.node_at(s)
            nd = mesh.node_dofs(i, node)
            for name, value in con.values.items():
                rows.append(Row(nd[DOF_NAMES.index(name): DOF_NAMES.index(name) + 1], np.ones(1), lam * float(value), tag))
        if isinstance(con, Joint):
            j = model.rod_index(con.other)
            other = mesh.rod_points(j, model.rods[j].arc_length(con.other_at))
            gap = other.positions[0] - r0
            a = t0.T @ pts.H[0]
            b = other.frames[0].T @ other.H[0]
            both = np.concatenate([dofs, other.dofs[0]])
            for c in range(3):
                rows.append(Row(both, np.concatenate([a[c], -b[c]]), lam * gap[c], tag))
    return rows


def reduce(model, lam: float, time: float = 0.0, near: np.ndarray | None = None) -> Reduction:
    """Null-space basis and particular solution of the constraints at load factor lam and time
    (roll angles on the branch nearest the state `near`, see constraint_rows)."""
    n = model.mesh.dof_count
    rows = []
    for row in constraint_rows(model, lam, time, near):  # keep only the DOFs a row really involves
        live = np.abs(row.coefficients) > 1e-14 * max(np.abs(row.coefficients).max(), 1e-300)
        rows.append(row._replace(dofs=row.dofs[live], coefficients=row.coefficients[live]))
    parent = np.arange(n)

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for row in rows:
        for d in row.dofs[1:]:
            ra, rb = find(int(row.dofs[0])), find(int(d))
            if ra != rb:
                parent[max(ra, rb)] = min(ra, rb)
    blocks: dict[int, list[Row]] = {}
    for row in rows:
        if len(row.dofs) == 0:
            if abs(row.value) > 1e-12:
                raise ConstraintError(f"{row.source}: constraint cannot be met")
            continue
        blocks.setdefault(find(int(row.dofs[0])), []).append(row)

    particular = np.zeros(n)
    constrained = np.zeros(n, dtype=bool)
    # columns of the basis: (anchor DOF for ordering, dof indices, values)
    columns: list[tuple[int, np.ndarray, np.ndarray]] = []
    for block_rows in blocks.values():
        dofs = np.unique(np.concatenate([r.dofs for r in block_rows]))
        where = {d: k for k, d in enumerate(dofs)}
        c = np.zeros((len(block_rows), len(dofs)))
        rhs = np.array([r.value for r in block_rows])
        for k, r in enumerate(block_rows):
            for d, coef in zip(r.dofs, r.coefficients):
                c[k, where[d]] += coef
        u, sv, vt = np.linalg.svd(c)
        rank = int(np.sum(sv > 1e-10 * sv[0]))
        qs = vt[:rank].T @ ((u[:, :rank].T @ rhs) / sv[:rank])
        if np.linalg.norm(c @ qs - rhs) > 1e-8 * (1.0 + np.linalg.norm(rhs)):
            sources = sorted({r.source for r in block_rows})
            raise ConstraintError(f"conflicting constraints: {', '.join(sources)}")
        particular[dofs] = qs
        constrained[dofs] = True
        for vec in vt[rank:]:
            keep = np.abs(vec) > 1e-14
            columns.append((int(dofs[0]), dofs[keep], vec[keep]))
    # free DOFs are identity columns; every column is ordered by its first DOF so that the
    # reduced tangent keeps the band structure of the full one
    free = np.flatnonzero(~constrained)
    anchors = np.concatenate([free, np.array([c[0] for c in columns], dtype=int)])
    order = np.argsort(anchors, kind="stable")
    rank_of = np.empty(len(order), dtype=int)
    rank_of[order] = np.arange(len(order))
    lengths = np.array([len(c[1]) for c in columns], dtype=int)
    row_index = np.concatenate([free] + [c[1] for c in columns]).astype(int)
    col_index = np.concatenate([rank_of[: len(free)], np.repeat(rank_of[len(free):], lengths)])
    values = np.concatenate([np.ones(len(free))] + [c[2] for c in columns])
    basis = sp.csr_matrix((values, (row_index, col_index)), shape=(n, len(order)))
    return Reduction(basis, particular)

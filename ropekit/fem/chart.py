"""Frame charts: the pole p that defines î2 = normalize(p x i1), per element, re-anchored.

The paper's 3-2-1 Euler angles use one pole, the reference iz, everywhere; its frame is undefined
where the deformed tangent is parallel to it (Eq. 4-5, 1 - T13^2 = 0). Here every element has
its own constant unit pole (reference components). A node's phi is taken in the chart of its
home element, the element that starts at the node (an open rod's last node: its last element).
An element whose end node lives in another chart converts that phi into its own,

    phi_end = phi_node + delta(a),   delta = the angle about i1 from c2(p_e, a) to c2(p_node, a),

a nonlinear function of the node's tangent a whose first and second derivatives enter the
element's force and tangent exactly (element.py). Inside every element phi is linear in the
element's own chart, as in the paper, so the discretization is the paper's whatever the poles.

Between steps an element whose tangent has come within 30 degrees of its pole is re-anchored:
it takes the pole of the element before it, turned by the least angle that puts it 60 degrees
from its own tangent (so poles stay close along the rod and conversions small). The phi of
the re-anchored home nodes, their rates and accelerations are re-expressed so that the node
frames and angular velocities do not change; inside the element only the interpolation changes,
by a discretization-sized amount. After every step the conversions' branches follow the state,
so a conversion is a continuous function of the motion, never wrapped by 2 pi. A chart is
immutable.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ._kernels import roll_rate_jet
from .element import PARALLEL_ELEMENTS, conversion_angle
from .shape import G0

CHARTS = ("adaptive", "euler321")
"""`adaptive`: element poles re-anchored between steps (the default); `euler321`: the paper's
fixed pole iz (reference components) everywhere, which fails where a tangent becomes parallel
to it."""

REANCHOR_COSINE = float(np.cos(np.radians(30.0)))
"""An element is re-anchored when |cos| of the angle between a tangent in it and its pole
exceeds this: the paper's chart stays accurate well inside that angle, and every re-anchoring
changes phi's interpolation a little, so it should happen only when needed."""

TARGET_COSINE = 0.5
"""A new pole is turned to 60 degrees from the element's middle tangent: 30 degrees of
hysteresis, and at most 30 degrees between neighbouring poles."""


class Chart:
    """Element poles (E, 3), unit, in reference components, with the pole of each element's end
    node (that of its home element), which elements convert their end phi, and the branch of
    each conversion (E,) [rad]: the conversion is continued from it, so it never jumps by 2 pi
    (it may grow past pi as the rod winds). Branches start at the twist closed into rings
    (Rod.twist_turns), a constant conversion of the closing element."""

    def __init__(self, mesh, poles: np.ndarray, branches: np.ndarray | None = None) -> None:
        poles = np.array(poles, dtype=float)
        poles /= np.linalg.norm(poles, axis=1)[:, None]
        poles.setflags(write=False)
        self.poles = poles
        self.end_poles = np.ascontiguousarray(poles[mesh.end_home])
        self.converts = np.any(self.end_poles != poles, axis=1)
        self.node_poles = poles[mesh.node_home]
        branches = np.array(mesh.end_offset if branches is None else branches, dtype=float)
        branches.setflags(write=False)
        self.branches = branches
        self.key = hash(poles.tobytes())
        self.arrays = (poles, self.end_poles, self.converts, mesh.end_tangent, branches)
        """What the element kernels take (element.element_forces)."""

    def at(self, element: np.ndarray, xi: np.ndarray | None = None) -> np.ndarray:
        """The pole (n, 3) at points of the given elements (constant along each element)."""
        return self.poles[np.asarray(element, dtype=int)]

    def end_conversions(self, mesh, q: np.ndarray) -> np.ndarray:
        """delta (E,) [rad] added to each element's end phi at q: the conversion between the
        charts on the branch nearest `branches` (the branch itself where none converts)."""
        out = self.branches.copy()
        e = np.flatnonzero(self.converts)
        if e.size:
            a = _end_tangents(mesh.end_tangent, mesh.element_dofs, np.ascontiguousarray(q, dtype=float), e)
            out[e] = continued(conversion(a, self.end_poles[e], self.poles[e]), self.branches[e])
        return out

    def follow(self, mesh, q: np.ndarray) -> Chart:
        """The same chart with its branches moved to the conversions at q (called after every
        accepted step, so the conversions are continued step by step)."""
        if not np.any(self.converts):
            return self
        return Chart(mesh, self.poles, self.end_conversions(mesh, q))

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Chart) and np.array_equal(self.poles, other.poles) and \
            np.array_equal(self.branches, other.branches)

    def __hash__(self) -> int:
        return self.key


def reference_chart(mesh) -> Chart:
    """The paper's chart: the pole is the reference iz in every element."""
    return Chart(mesh, np.tile([0.0, 0.0, 1.0], (mesh.element_count, 1)))


def continued(angle: np.ndarray, branch: np.ndarray) -> np.ndarray:
    """angle + 2 pi k nearest `branch`."""
    return branch + np.remainder(angle - branch + np.pi, 2.0 * np.pi) - np.pi


def conversion(a: np.ndarray, p_from: np.ndarray, p_to: np.ndarray) -> np.ndarray:
    """delta (n,) with phi_to = phi_from + delta for the same section frame at tangents a (n, 3):
    the angle about a that turns c2(p_to) onto c2(p_from), in (-pi, pi]."""
    out = np.empty(len(a))
    _conversions(*(np.ascontiguousarray(x, dtype=float) for x in (a, p_from, p_to)), out)
    return out


@njit(cache=True, nogil=True)
def _conversions(a, p_from, p_to, out):
    """conversion, point by point (compiled: after every step for the elements that convert,
    and for all of them where the chart is re-anchored; 12,000 groom elements: 3 ms through
    numpy's temporaries)."""
    c_from, c_to = np.empty(3), np.empty(3)
    for i in range(a.shape[0]):
        out[i] = conversion_angle(a[i], p_from[i], p_to[i], c_from, c_to)


@njit(cache=True, nogil=True)
def _end_tangents(end_tangent, dofs, q, elements):
    """a = end_tangent[e] q_e + e1 (n, 3) at the end of each of `elements`, reference components."""
    a = np.empty((elements.size, 3))
    for n in range(elements.size):
        _tangent(end_tangent[elements[n]], dofs[elements[n]], q, a[n])
    return a


@njit(cache=True)
def roll_rates(a: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """w (n, 3) and dw/da (n, 3, 3) of roll_rate_jet at tangents a and unit poles p (n, 3)."""
    n = a.shape[0]
    w, dw = np.empty((n, 3)), np.empty((n, 3, 3))
    for i in range(n):
        roll_rate_jet(a[i], p[i], w[i], dw[i])
    return w, dw


class Reanchored(NamedTuple):
    chart: Chart
    q: np.ndarray
    v: np.ndarray | None
    a: np.ndarray | None
    elements: np.ndarray  # the re-anchored elements


@njit(cache=True, nogil=True, parallel=True)
def _unit_tangents_parallel(checks, dofs, q, out):
    for e in prange(checks.shape[0]):
        _unit_tangents(e, e + 1, checks, dofs, q, out)


@njit(cache=True, nogil=True)
def _unit_tangents(first, last, checks, dofs, q, out):
    """out[e, p] = normalize(checks[e, p] q_e + e1) for elements first to last - 1: compiled,
    it runs after every time step (12,000 groom elements on 2 cores: 1.6 ms; 6.3 through numpy)."""
    for e in range(first, last):
        for p in range(checks.shape[1]):
            a = out[e, p]
            _tangent(checks[e, p], dofs[e], q, a)
            size = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
            for i in range(3):
                a[i] /= size


@njit(cache=True, nogil=True, inline="always")
def _tangent(operator, dofs, q, out):
    """out = operator q_e + e1 (3,): an element's tangent a at a point, reference components."""
    for i in range(3):
        acc = 0.0
        for j in range(14):
            acc += operator[i, j] * q[dofs[j]]
        out[i] = acc + (1.0 if i == 0 else 0.0)


class Anchoring:
    """Re-anchors the charts of one model (`reanchor`); holds what it checks, computed once:
    tangent operators at the ends and middle of every element, and the elements whose pole may
    not change on its own (an interior clamp or point moment makes its end phi enter an affine
    row or a load jet, which must not carry a conversion; a Fix on phi holds a chart value)."""

    def __init__(self, model) -> None:
        from ..model.model import Clamp, Fix, PointMoment  # the model imports fem lazily

        mesh = model.mesh
        self.mesh = mesh
        # the tangent operators at xi = 0 and 1 are the mesh's own: each element's start node is
        # evaluated in that element (Mesh.nodes), and its end is end_tangent; only the middles
        # are new (evaluating all three took 0.5 s for 1,000 groom strands)
        count = mesh.element_count
        middle = mesh.points(np.arange(count), np.full(count, 0.5)).G[:, 0:3]
        start = mesh.nodes.G[mesh.connectivity[:, 0], 0:3]
        self._checks = np.ascontiguousarray(np.stack([start, middle, mesh.end_tangent], axis=1))  # (E, 3, 3, 14)
        self.frozen = np.zeros(mesh.element_count, dtype=bool)
        ties = []
        for item in [*model.constraints, *model.loads]:
            if not isinstance(item, (Clamp, Fix, PointMoment)):
                continue
            i = model.rod_index(item.rod)
            rod = model.rods[i]
            s = rod.arc_length(item.at)
            if isinstance(item, Fix):
                if "phi" in item.values:
                    self.frozen[mesh.node_home[mesh.node_offset[i] + rod.node_at(s)]] = True
                continue
            element, xi = mesh.element_at(i, s)
            if 0.0 < xi[0] < 1.0:
                ties.append((int(element[0]), int(mesh.end_home[element[0]])))
        self.ties = ties
        previous = np.full(mesh.node_count, -1)
        previous[mesh.connectivity[:, 1]] = np.arange(mesh.element_count)
        self._previous = previous[mesh.connectivity[:, 0]]  # the element ending where e starts

    def tangents(self, q: np.ndarray) -> np.ndarray:
        """Unit tangents (E, 3, 3) at xi = 0, 1/2, 1 of every element, reference components."""
        out = np.empty(self._checks.shape[:3])
        args = (self._checks, self.mesh.element_dofs, np.ascontiguousarray(q, dtype=float), out)
        if len(out) >= PARALLEL_ELEMENTS:  # and never in the workers' fork server (batch/warm.py)
            _unit_tangents_parallel(*args)
        else:
            _unit_tangents(0, len(out), *args)
        return out

    def reanchor(self, chart: Chart, q: np.ndarray, v: np.ndarray | None = None,
                 a: np.ndarray | None = None, cosine: float = REANCHOR_COSINE) -> Reanchored:
        """The chart with every element whose tangents come within arccos(cosine) of its pole
        re-anchored, and q (v, a when given) with the home nodes' phi re-expressed."""
        mesh = self.mesh
        t = self.tangents(q)
        old = chart.poles

        def worst(poles: np.ndarray) -> np.ndarray:
            return np.abs(np.einsum("epi,ei->ep", t, poles)).max(axis=1)

        bad = (worst(old) > cosine) & ~self.frozen
        if not np.any(bad):
            return Reanchored(chart, q, v, a, np.flatnonzero(bad))
        poles = old.copy()
        # in order along each rod, so each new pole is turned from the (new) one before it
        for e in np.flatnonzero(bad):
            poles[e] = self._new_pole(e, poles, t[e])
        for e, f in self.ties:
            if bad[e] or bad[f]:
                poles[f] = poles[e]
        changed = np.flatnonzero(np.any(poles != old, axis=1))
        new_chart = Chart(mesh, poles, self._branches(chart, poles, t[:, 2], q))
        q, v, a = self.reexpress(chart, new_chart, q, v, a)
        return Reanchored(new_chart, q, v, a, changed)

    def _branches(self, old: Chart, poles: np.ndarray, end_tangents: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Branches of the new chart's conversions that keep every element's end phi where it
        was: delta_new = delta_old + conv(p_e, old -> new) - conv(p_home, old -> new) at the end
        tangent (phi in a chart = phi in another + their conversion)."""
        mesh = self.mesh
        end_old, end_new = old.end_poles, poles[mesh.end_home]
        target = old.end_conversions(mesh, q) + conversion(end_tangents, old.poles, poles) - \
            conversion(end_tangents, end_old, end_new)
        return target

    def _new_pole(self, e: int, poles: np.ndarray, t: np.ndarray) -> np.ndarray:
        """The pole of the element before e (else e's own), turned away from e's tangents t
        (3, 3) by the least angle that puts it TARGET_COSINE from the middle tangent: close
        poles along the rod keep the conversions between them small. If the turned pole still
        comes near an end tangent (a strongly bent element), the normal of the element's bending
        plane, else the reference axis most normal to the middle tangent."""
        previous = self._previous[e]
        mid = t[1]
        for ref in ((poles[previous],) if previous >= 0 else ()) + (poles[e],):
            c = float(mid @ ref)
            if abs(c) <= TARGET_COSINE and np.abs(t @ ref).max() <= REANCHOR_COSINE:
                return ref.copy()
            normal = ref - c * mid
            size = np.linalg.norm(normal)
            if size < 1e-6:
                continue
            p = np.copysign(TARGET_COSINE, c) * mid + np.sqrt(1.0 - TARGET_COSINE**2) * normal / size
            if np.abs(t @ p).max() <= REANCHOR_COSINE:
                return p
        # a strongly bent element: the normal of its bending plane is far from all its tangents
        bend = np.cross(t[0], t[2])
        if np.linalg.norm(bend) > 0.1:
            bend /= np.linalg.norm(bend)
            return np.copysign(1.0, bend @ poles[e]) * bend
        axis = np.eye(3)[np.argmin(np.abs(mid))]
        p = axis - mid * (mid @ axis)
        return p / np.linalg.norm(p)

    def reexpress(self, old: Chart, new: Chart, q: np.ndarray, v: np.ndarray | None = None,
                  a: np.ndarray | None = None):
        """phi, phi', phi'' of the nodes whose home pole changed, in the new chart: phi by
        `conversion`; rates from the invariance of the physical roll rate phi' + w(p, a) . a'."""
        mesh = self.mesh
        nodes = np.flatnonzero(np.any(old.node_poles != new.node_poles, axis=1))
        if nodes.size == 0:
            return q, v, a
        pts = mesh.nodes
        take = pts.G[nodes, 0:3]
        dofs = pts.dofs[nodes]
        tangent = np.einsum("nij,nj->ni", take, q[dofs]) + G0[0:3]
        p_old, p_new = old.node_poles[nodes], new.node_poles[nodes]
        phi = 7 * nodes + 6
        q = q.copy()
        q[phi] += conversion(tangent, p_old, p_new)
        if v is None:
            return q, v, a
        w_old, dw_old = roll_rates(tangent, p_old)
        w_new, dw_new = roll_rates(tangent, p_new)
        rate = np.einsum("nij,nj->ni", take, v[dofs])
        v = v.copy()
        v[phi] += np.einsum("ni,ni->n", w_old - w_new, rate)
        if a is not None:
            accel = np.einsum("nij,nj->ni", take, a[dofs])
            a = a.copy()
            a[phi] += np.einsum("ni,ni->n", w_old - w_new, accel) + \
                np.einsum("ni,nij,nj->n", rate, dw_old - dw_new, rate)
        return q, v, a

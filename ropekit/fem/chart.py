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

Between steps an element whose tangent has come within 45 degrees of its pole, or whose start
node's conversion in the element before it nears the branch cut at pi, is re-anchored: it takes
the pole of the element before it made normal to its own middle tangent (so poles stay close
along the rod and conversions small), or another direction far from its tangents. The phi of
the re-anchored home nodes, their rates and accelerations are re-expressed so that the node
frames and angular velocities do not change; inside the element only the interpolation changes,
by a discretization-sized amount. A chart is immutable.
"""

from __future__ import annotations

import heapq
from typing import NamedTuple

import numpy as np
from numba import njit

from ._kernels import roll_rate_jet
from .shape import G0

CHARTS = ("adaptive", "euler321")
"""`adaptive`: element poles re-anchored between steps (the default); `euler321`: the paper's
fixed pole iz (reference components) everywhere, which fails where a tangent becomes parallel
to it."""

REANCHOR_COSINE = 0.866
"""An element is re-anchored when |cos| of the angle between a tangent in it and its pole
exceeds this."""

CONVERSION_LIMIT = 0.5 * np.pi
"""An element whose end phi conversion exceeds this [rad] re-anchors the element after it: the
conversion's branch cut is at pi, and a step must not carry it across."""


class Chart:
    """Element poles (E, 3), unit, in reference components, with the pole of each element's end
    node (that of its home element) and which elements convert their end phi."""

    def __init__(self, mesh, poles: np.ndarray) -> None:
        poles = np.array(poles, dtype=float)
        poles /= np.linalg.norm(poles, axis=1)[:, None]
        poles.setflags(write=False)
        self.poles = poles
        self.end_poles = np.ascontiguousarray(poles[mesh.end_home])
        self.converts = np.any(self.end_poles != poles, axis=1)
        self.node_poles = poles[mesh.node_home]
        self.key = hash(poles.tobytes())
        self.arrays = (poles, self.end_poles, self.converts, mesh.end_tangent, mesh.end_offset)
        """What the element kernels take (element.element_forces)."""

    def at(self, element: np.ndarray, xi: np.ndarray | None = None) -> np.ndarray:
        """The pole (n, 3) at points of the given elements (constant along each element)."""
        return self.poles[np.asarray(element, dtype=int)]

    def end_conversions(self, mesh, q: np.ndarray) -> np.ndarray:
        """delta (E,) [rad] added to each element's end phi at q (zero where none converts)."""
        out = np.zeros(mesh.element_count)
        e = np.flatnonzero(self.converts)
        if e.size:
            a = np.einsum("eij,ej->ei", mesh.end_tangent[e], q[mesh.element_dofs[e]]) + G0[0:3]
            out[e] = conversion(a, self.end_poles[e], self.poles[e])
        return out

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Chart) and np.array_equal(self.poles, other.poles)

    def __hash__(self) -> int:
        return self.key


def reference_chart(mesh) -> Chart:
    """The paper's chart: the pole is the reference iz in every element."""
    return Chart(mesh, np.tile([0.0, 0.0, 1.0], (mesh.element_count, 1)))


def _c2(a: np.ndarray, p: np.ndarray) -> np.ndarray:
    c = np.cross(p, a)
    return c / np.linalg.norm(c, axis=1)[:, None]


def conversion(a: np.ndarray, p_from: np.ndarray, p_to: np.ndarray) -> np.ndarray:
    """delta (n,) with phi_to = phi_from + delta for the same section frame at tangents a (n, 3):
    the angle about a that turns c2(p_to) onto c2(p_from), in (-pi, pi]."""
    t = a / np.linalg.norm(a, axis=1)[:, None]
    c_from, c_to = _c2(a, p_from), _c2(a, p_to)
    return np.arctan2(np.einsum("ij,ij->i", t, np.cross(c_to, c_from)), np.einsum("ij,ij->i", c_to, c_from))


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


class Anchoring:
    """Re-anchors the charts of one model (`reanchor`); holds what it checks, computed once:
    tangent operators at the ends and middle of every element, and the elements whose pole may
    not change on its own (an interior clamp or point moment makes its end phi enter an affine
    row or a load jet, which must not carry a conversion; a Fix on phi holds a chart value)."""

    def __init__(self, model) -> None:
        from ..model.model import Clamp, Fix, PointMoment  # the model imports fem lazily

        mesh = model.mesh
        self.mesh = mesh
        e = np.repeat(np.arange(mesh.element_count), 3)
        xi = np.tile([0.0, 0.5, 1.0], mesh.element_count)
        self._checks = mesh.points(e, xi).G[:, 0:3].reshape(mesh.element_count, 3, 3, 14)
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
        a = np.einsum("epij,ej->epi", self._checks, q[self.mesh.element_dofs]) + G0[0:3]
        return a / np.linalg.norm(a, axis=2)[..., None]

    def reanchor(self, chart: Chart, q: np.ndarray, v: np.ndarray | None = None,
                 a: np.ndarray | None = None, cosine: float = REANCHOR_COSINE) -> Reanchored:
        """The chart with every element whose tangents come within arccos(cosine) of its pole
        re-anchored, and q (v, a when given) with the home nodes' phi re-expressed."""
        mesh = self.mesh
        t = self.tangents(q)
        old = chart.poles

        def worst(poles: np.ndarray) -> np.ndarray:
            return np.abs(np.einsum("epi,ei->ep", t, poles)).max(axis=1)

        bad = worst(old) > cosine
        bad[mesh.end_home[np.abs(chart.end_conversions(mesh, q)) > CONVERSION_LIMIT]] = True
        bad &= ~self.frozen
        if not np.any(bad):
            return Reanchored(chart, q, v, a, np.flatnonzero(bad))
        poles = old.copy()
        # along each rod in order, so each new pole is transported from the (new) one before it
        queue = [int(e) for e in np.flatnonzero(bad)]
        heapq.heapify(queue)
        done = set()
        while queue:
            e = heapq.heappop(queue)
            if e in done:
                continue
            done.add(e)
            poles[e] = self._new_pole(e, poles, t[e])
            f = int(mesh.end_home[e])
            if f > e and not self.frozen[f] and f not in done:
                a_end = t[e, 2:3]
                if abs(conversion(a_end, poles[f][None], poles[e][None])[0]) > CONVERSION_LIMIT:
                    heapq.heappush(queue, f)
        for e, f in self.ties:
            if e in done or f in done:
                poles[f] = poles[e]
        changed = np.flatnonzero(np.any(poles != old, axis=1))
        new_chart = Chart(mesh, poles)
        q, v, a = self.reexpress(chart, new_chart, q, v, a)
        return Reanchored(new_chart, q, v, a, changed)

    def _new_pole(self, e: int, poles: np.ndarray, t: np.ndarray) -> np.ndarray:
        """A pole far from the tangents t (3, 3) of element e, close to its neighbour's.

        Candidates, in order of preference: the pole of the element before e, then e's own, each
        with the middle tangent removed (a pole normal to the tangent changes the section axes
        least, and one close to the neighbour's keeps the conversion between them small); the
        normal of the plane of e's end tangents (when e bends); the reference axis most normal
        to the middle tangent. The first one that keeps every tangent beyond 60 degrees wins,
        else the one that keeps them farthest.
        """
        previous = self._previous[e]
        mid = t[1]
        candidates = [ref - mid * (mid @ ref) for ref in ((poles[previous],) if previous >= 0 else ()) + (poles[e],)]
        candidates.append(np.cross(t[0], t[2]))
        axis = np.eye(3)[np.argmin(np.abs(mid))]
        candidates.append(axis - mid * (mid @ axis))
        best, best_worst = None, np.inf
        for p in candidates:
            size = np.linalg.norm(p)
            if size < 0.3:
                continue
            p = p / size
            worst = float(np.abs(t @ p).max())
            if worst < 0.5:
                return p
            if worst < best_worst:
                best, best_worst = p, worst
        return best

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

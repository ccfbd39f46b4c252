"""A state moved rigidly: the unknowns of the same deformed shape, turned and translated.

At a node the displacement components are d = T0 (r - R), the deformed tangent in reference
components a = e1 + d' + k x d = T0 r', and phi the roll that turns the chart's
î2 = normalize(p x a) onto the section axis i2 (DESIGN.md section 2). A rigid motion
r -> c1 + Q (r - c0) turns r' and i2 by Q; the nodal unknowns follow in closed form. The strain
energy is unchanged (rigid motions give zero strain), so this is a predictor for supports that
spin: the previous shape carried along by the hub.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .element import roll_of, section_axes


CHUNKS = 64
"""Parts of the nodes moved in parallel, each with its own scratch vectors."""

PARALLEL_NODES = 400
"""From this many nodes on, they are moved on every core (below, starting the threads costs
more; and the workers' fork server, which runs a small scene, must never start them)."""


@njit(cache=True, error_model="numpy", parallel=True)
def _moved_parallel(q, positions, frames, curvatures, poles, rotation, c0, c1, out):
    count = positions.shape[0]
    chunks = min(count, CHUNKS)
    for c in prange(chunks):
        _move_nodes(c * count // chunks, (c + 1) * count // chunks, q, positions, frames, curvatures, poles,
                    rotation, c0, c1, out)


@njit(cache=True, error_model="numpy", nogil=True)
def _move_nodes(first, last, q, positions, frames, curvatures, poles, rotation, c0, c1, out):
    # per node, with small scratch vectors: numpy temporaries would cost more than the arithmetic
    a, i2, c2, c3 = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    r, ga, gi = np.empty(3), np.empty(3), np.empty(3)
    mr, ma, mi = np.empty(3), np.empty(3), np.empty(3)
    d_new, a_new, i2_new = np.empty(3), np.empty(3), np.empty(3)
    for n in range(first, last):
        t0, k, p, base = frames[n], curvatures[n], poles[n], 7 * n
        d0, d1, d2 = q[base], q[base + 1], q[base + 2]
        phi = q[base + 6]
        # the tangent a = e1 + d' + k x d and the section axis i2, reference components
        a[0] = 1.0 + q[base + 3] + k[1] * d2 - k[2] * d1
        a[1] = q[base + 4] + k[2] * d0 - k[0] * d2
        a[2] = q[base + 5] + k[0] * d1 - k[1] * d0
        section_axes(a, p, c2, c3)
        cos, sin = math.cos(phi), math.sin(phi)
        for i in range(3):
            i2[i] = cos * c2[i] + sin * c3[i]
        # to global components (T0^T), moved, and back (T0)
        for i in range(3):
            r[i] = positions[n, i] - c0[i] + t0[0, i] * d0 + t0[1, i] * d1 + t0[2, i] * d2
            ga[i] = t0[0, i] * a[0] + t0[1, i] * a[1] + t0[2, i] * a[2]
            gi[i] = t0[0, i] * i2[0] + t0[1, i] * i2[1] + t0[2, i] * i2[2]
        for i in range(3):
            rr = c1[i] - positions[n, i]
            ra = 0.0
            ri = 0.0
            for j in range(3):
                rr += rotation[i, j] * r[j]
                ra += rotation[i, j] * ga[j]
                ri += rotation[i, j] * gi[j]
            mr[i], ma[i], mi[i] = rr, ra, ri
        for i in range(3):
            d_new[i] = t0[i, 0] * mr[0] + t0[i, 1] * mr[1] + t0[i, 2] * mr[2]
            a_new[i] = t0[i, 0] * ma[0] + t0[i, 1] * ma[1] + t0[i, 2] * ma[2]
            i2_new[i] = t0[i, 0] * mi[0] + t0[i, 1] * mi[1] + t0[i, 2] * mi[2]
        out[base: base + 3] = d_new
        out[base + 3] = a_new[0] - 1.0 - (k[1] * d_new[2] - k[2] * d_new[1])
        out[base + 4] = a_new[1] - (k[2] * d_new[0] - k[0] * d_new[2])
        out[base + 5] = a_new[2] - (k[0] * d_new[1] - k[1] * d_new[0])
        roll = roll_of(a_new, i2_new, p, c2, c3)
        # on the branch nearest the old phi: a turning support winds the rod continuously
        out[base + 6] = phi + (roll - phi + math.pi) % (2.0 * math.pi) - math.pi


def moved_rigidly(mesh, chart, q: np.ndarray, rotation: np.ndarray, center_from: np.ndarray,
                  center_to: np.ndarray) -> np.ndarray:
    """q (ndof,) of the shape of q (in `chart`) moved by r -> center_to + rotation (r - center_from)
    (global components), phi in the same chart."""
    nodes = mesh.nodes
    out = np.array(q, dtype=float)  # phi and the rest of a node's unknowns start as they were
    args = (np.ascontiguousarray(q, dtype=float), nodes.positions, np.ascontiguousarray(nodes.frames),
            nodes.curvatures, np.ascontiguousarray(chart.node_poles), np.ascontiguousarray(rotation, dtype=float),
            np.asarray(center_from, dtype=float), np.asarray(center_to, dtype=float), out)
    count = nodes.positions.shape[0]
    if count >= PARALLEL_NODES:
        _moved_parallel(*args)
    else:
        _move_nodes(0, count, *args)
    return out

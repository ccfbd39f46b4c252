"""The paper's element: strain energy, internal force and exact tangent (Eq. 13-23).

At each quadrature point z = G q_e + g0 (8 numbers, linear in the element's 14 unknowns), the
energy density and its derivatives come in closed form from `_kernels` (energy_jet_lanes), with

    psi = 1/2 (EA e^2 + GJ (rho1 - k1)^2 + EI2 (rho2 - k2)^2 + EI3 (rho3 - k3)^2)     (Eq. 13)
    f_e = sum_q w_q l G^T dpsi/dz,    K_e = sum_q w_q l G^T d2psi/dz2 G.

The reference curvatures k enter the strains (Eq. 5); the k_i of the energy are the natural
curvatures, the same unless the rod's rest shape is straight (Rod.rest_shape).
The paper differentiated part of the tangent by finite differences; here it is exact.

Each element has its own pole (chart.py). When its end node's phi lives in another chart the
element uses phi_end + delta(a_end), and the chain rule through delta (first and second
derivatives from roll_rate_jet) keeps force and tangent exact.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ._kernels import LANES, energy_grad_lanes, energy_jet_lanes, roll_rate_jet, strain_grad


POSITION = np.array([0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12])
"""The element unknowns that a and a' depend on (u, v, w and their slopes at both nodes); the
other two, phi at each node, enter only phi and phi' (shape.point_operator)."""


@njit(cache=True, nogil=True, error_model="numpy")
def _c2(p, a, out):
    """out = normalize(p x a)."""
    out[0] = p[1] * a[2] - p[2] * a[1]
    out[1] = p[2] * a[0] - p[0] * a[2]
    out[2] = p[0] * a[1] - p[1] * a[0]
    m = np.sqrt(out[0] * out[0] + out[1] * out[1] + out[2] * out[2])
    out[0] /= m
    out[1] /= m
    out[2] /= m


@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def conversion_angle(a, p_from, p_to, c_from, c_to):
    """chart.conversion at one tangent a (3,): the angle about a that turns c2(p_to) onto
    c2(p_from), with c_from and c_to (3,) written as those two axes."""
    _c2(p_from, a, c_from)
    _c2(p_to, a, c_to)
    size = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    cross = ((c_to[1] * c_from[2] - c_to[2] * c_from[1]) * a[0]
             + (c_to[2] * c_from[0] - c_to[0] * c_from[2]) * a[1]
             + (c_to[0] * c_from[1] - c_to[1] * c_from[0]) * a[2]) / size
    return np.arctan2(cross, c_to[0] * c_from[0] + c_to[1] * c_from[1] + c_to[2] * c_from[2])


@njit(cache=True, nogil=True, error_model="numpy")
def _end_conversion(e, end_tangent, qe, p_node, p_elem, u, hd, scratch3, w_a, dw_a, w_b, dw_b):
    """delta of chart.conversion at the element's end tangent, its gradient u (14,) and Hessian
    hd (3, 3) with respect to that tangent; scratch3 (3, 3) holds a, c2(p_node), c2(p_elem)."""
    a, c_from, c_to = scratch3[0], scratch3[1], scratch3[2]
    op = end_tangent[e]
    for i in range(3):
        acc = 0.0
        for j in range(14):
            acc += op[i, j] * qe[j]
        a[i] = acc
    a[0] += 1.0
    delta = conversion_angle(a, p_node, p_elem, c_from, c_to)
    # d delta = (w(p_node) - w(p_elem)) . da: the roll of the section is the same in both charts
    roll_rate_jet(a, p_node, w_a, dw_a)
    roll_rate_jet(a, p_elem, w_b, dw_b)
    for j in range(14):
        acc = 0.0
        for i in range(3):
            acc += op[i, j] * (w_a[i] - w_b[i])
        u[j] = acc
    for i in range(3):
        for m in range(3):
            hd[i, m] = 0.5 * (dw_a[i, m] - dw_b[i, m] + dw_a[m, i] - dw_b[m, i])
    return delta


@njit(cache=True, nogil=True, error_model="numpy")
def _tension(z, ea, mixed, kept):
    """The axial force [N] that weights the Hessian of e at a point (see _batch's `mixed`);
    with mixed, the point's unit tangent is kept in `kept` (3,) for the next iterate."""
    size = np.sqrt(z[0] * z[0] + z[1] * z[1] + z[2] * z[2])
    if mixed == 2:
        tension = ea * (kept[0] * z[0] + kept[1] * z[1] + kept[2] * z[2] - 1.0)
    else:
        tension = ea * (size - 1.0)
    if mixed:
        for i in range(3):
            kept[i] = z[i] / size
    return tension


@njit(cache=True, nogil=True, error_model="numpy")
def _chain_end_conversion(e, end_tangent, f, kk, u, hd, with_tangent, k13, hd_a):
    """f, K of phi_end + delta(q_e) from those of phi_end: f + f13 u and
    K + u K13^T + K13 u^T + K1313 u u^T + f13 A^T hd A with A the end-tangent operator;
    k13 (14,) and hd_a (3, 14) are scratch."""
    f13 = f[13]
    if with_tangent:
        op = end_tangent[e]
        for a in range(14):
            k13[a] = kk[13, a]
        k1313 = k13[13]
        for i in range(3):
            for b in range(14):
                hd_a[i, b] = hd[i, 0] * op[0, b] + hd[i, 1] * op[1, b] + hd[i, 2] * op[2, b]
        for a in range(14):
            o0, o1, o2 = op[0, a], op[1, a], op[2, a]
            for b in range(14):
                kk[a, b] += (u[a] * k13[b] + k13[a] * u[b] + k1313 * u[a] * u[b]
                             + f13 * (o0 * hd_a[0, b] + o1 * hd_a[1, b] + o2 * hd_a[2, b]))
    for a in range(14):
        f[a] += f13 * u[a]


_INPUTS, _OUTPUTS = 24, 73
"""Rows of the lane kernels' input (z, k, kn, p, s, tension, cos phi, sin phi) and output
(gradient, Hessian 8 x 8, energy) buffers (scripts/generate_kernels.py, emit_lanes)."""


@njit(cache=True, nogil=True)
def _work():
    """Work arrays of one batch of LANES elements, the lanes last."""
    L = LANES
    return (np.empty(_INPUTS * L), np.empty(_OUTPUTS * L), np.empty((8, 12, L)), np.empty((12, 12, L)),
            np.empty((12, 2, L)), np.empty((3, L)), np.empty((14, L)), np.empty((14, L)), np.empty(L), np.empty(L))


@njit(cache=True, nogil=True, error_model="numpy")
def _batch(e0, positions, rolls, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed,
           tangents, energy, degenerate, work, scratch):
    """Elements e0 to e0 + LANES - 1 (fewer at the end): energies into energy[e], forces and
    (optionally) tangents into fe[e], ke[e], and degenerate[e] where a point's deformed tangent
    is parallel to the element's pole or vanishes (1 - T13^2 = 0 in Eq. 4-5: the strains divide
    by zero there).

    G splits into P = G[0:6, POSITION] (a and a' from the positions and slopes) and the 2 x 2
    R = G[6:8, (6, 13)] (phi and phi' from the two rolls), so G^T H G is formed from P^T H P
    (dense for a curved element), P^T H R and R^T H R without testing G's zeros one by one;
    `positions` and `rolls` hold them for the batches, the lanes last (lane_operators).
    Every work array holds the batch's lanes in its last index, and each loop over them is one
    vector loop; the gather of each element's unknowns and point data and the end conversions go
    lane by lane.
    No floating-point contraction: an element's result does not depend on its lane or on the
    processor (with fused multiply-adds the forces differed from these by 6e-11 of the largest,
    the round-off of e = |a| - 1 times EA, for 8% less time a tangent).

    `mixed` (tangent evaluations only): 0 the exact tangent; 1 also keep each point's unit
    tangent a/|a| in `tangents` (E, Q, 3); 2 weight the Hessian of e by the axial force of the
    strain linearized at the kept tangents, EA (a_kept . a - 1), instead of EA (|a| - 1), and
    keep the new ones (Newton's mixed iterates, MIXED_NEWTON)."""
    inputs, outputs, T, kpp, kpr, krr, f, qe, w, en = work
    qe1, z3, u, hd, s33, w_a, dw_a, w_b, dw_b, f1, kk, k13, hd_a = scratch
    poles, end_poles, converts, end_tangent, branches = chart
    L = LANES
    n = min(L, weights.shape[0] - e0)
    n_q = weights.shape[1]
    f[:, :] = 0.0
    en[:] = 0.0
    if with_tangent:
        kpp[:, :, :] = 0.0
        kpr[:, :, :] = 0.0
        krr[:, :] = 0.0
    for l in range(n):  # the element unknowns, with the end conversion's roll
        e = e0 + l
        degenerate[e] = False
        for j in range(14):
            qe1[j] = q[element_dofs[e, j]]
        if converts[e]:
            raw = _end_conversion(e, end_tangent, qe1, end_poles[e], poles[e], u[l], hd[l], s33, w_a, dw_a,
                                  w_b, dw_b)
            qe1[13] += branches[e] + (raw - branches[e] + np.pi) % (2.0 * np.pi) - np.pi  # chart.continued
        else:
            qe1[13] += branches[e]  # constant: a ring's closed-in twist (Rod.twist_turns) or zero
        for j in range(14):
            qe[j, l] = qe1[j]
    for iq in range(n_q):
        P, R = positions[e0 // L, iq], rolls[e0 // L, iq]
        for i in range(6):  # the point's z = G q_e + g0, lanes innermost
            for l in range(n):
                acc = 0.0
                for j in range(12):
                    acc += P[i, j, l] * qe[POSITION[j], l]
                inputs[i * L + l] = acc
        for l in range(n):
            inputs[l] += 1.0
            inputs[6 * L + l] = R[0, l] * qe[6, l] + R[1, l] * qe[13, l]
            inputs[7 * L + l] = R[2, l] * qe[6, l] + R[3, l] * qe[13, l]
        for l in range(n):  # the energy kernel's other inputs, lane by lane
            e = e0 + l
            phi = inputs[6 * L + l]
            for c in range(3):
                inputs[(8 + c) * L + l] = kq[e, iq, c]
                inputs[(11 + c) * L + l] = kn[e, iq, c]
                inputs[(14 + c) * L + l] = poles[e, c]
                z3[c] = inputs[c * L + l]
            for c in range(4):
                inputs[(17 + c) * L + l] = stiffness[e, c]
            a0, a1, a2 = z3[0], z3[1], z3[2]
            pa = poles[e, 0] * a0 + poles[e, 1] * a1 + poles[e, 2] * a2
            if a0 * a0 + a1 * a1 + a2 * a2 - pa * pa <= 0.0:
                degenerate[e] = True
            if with_tangent:
                inputs[21 * L + l] = _tension(z3, stiffness[e, 0], mixed, tangents[e, iq] if mixed else tangents[0, 0])
            inputs[22 * L + l] = np.cos(phi)
            inputs[23 * L + l] = np.sin(phi)
            w[l] = weights[e, iq]
        if with_tangent:
            energy_jet_lanes(inputs, outputs, n)
            psi = 72
        else:
            energy_grad_lanes(inputs, outputs, n)
            psi = 8
        for l in range(n):
            en[l] += w[l] * outputs[psi * L + l]
        for j in range(12):  # f += w P^T dpsi/da..., and the rolls' share through R
            pj = POSITION[j]
            for l in range(n):
                acc = 0.0
                for i in range(6):
                    acc += P[i, j, l] * outputs[i * L + l]
                f[pj, l] += w[l] * acc
        for l in range(n):
            f[6, l] += w[l] * (R[0, l] * outputs[6 * L + l] + R[2, l] * outputs[7 * L + l])
            f[13, l] += w[l] * (R[1, l] * outputs[6 * L + l] + R[3, l] * outputs[7 * L + l])
        if not with_tangent:
            continue
        for i in range(8):  # T = w H[:, 0:6] P
            for b in range(12):
                for l in range(n):
                    acc = 0.0
                    for m in range(6):
                        acc += outputs[(8 + 8 * i + m) * L + l] * P[m, b, l]
                    T[i, b, l] = w[l] * acc
        for a in range(12):
            for b in range(a, 12):
                for l in range(n):
                    acc = 0.0
                    for i in range(6):
                        acc += P[i, a, l] * T[i, b, l]
                    kpp[a, b, l] += acc
            for l in range(n):  # P^T H R, from the rows of T that belong to phi and phi'
                kpr[a, 0, l] += R[0, l] * T[6, a, l] + R[2, l] * T[7, a, l]
                kpr[a, 1, l] += R[1, l] * T[6, a, l] + R[3, l] * T[7, a, l]
        for l in range(n):
            h66, h67, h77 = w[l] * outputs[62 * L + l], w[l] * outputs[63 * L + l], w[l] * outputs[71 * L + l]
            r00, r01, r10, r11 = R[0, l], R[1, l], R[2, l], R[3, l]
            krr[0, l] += r00 * (h66 * r00 + h67 * r10) + r10 * (h67 * r00 + h77 * r10)
            krr[1, l] += r00 * (h66 * r01 + h67 * r11) + r10 * (h67 * r01 + h77 * r11)
            krr[2, l] += r01 * (h66 * r01 + h67 * r11) + r11 * (h67 * r01 + h77 * r11)
    for l in range(n):  # each element's force and tangent, through its end conversion
        e = e0 + l
        energy[e] = en[l]
        for j in range(14):
            f1[j] = f[j, l]
        if with_tangent:
            for a in range(12):
                pa = POSITION[a]
                for b in range(a, 12):
                    pb = POSITION[b]
                    kk[pa, pb] = kpp[a, b, l]
                    kk[pb, pa] = kpp[a, b, l]
                kk[pa, 6] = kk[6, pa] = kpr[a, 0, l]
                kk[pa, 13] = kk[13, pa] = kpr[a, 1, l]
            kk[6, 6], kk[13, 13] = krr[0, l], krr[2, l]
            kk[6, 13] = kk[13, 6] = krr[1, l]
        if converts[e]:
            _chain_end_conversion(e, end_tangent, f1, kk, u[l], hd[l], with_tangent, k13, hd_a)
        fe[e] = f1
        if with_tangent:
            ke[e] = kk


@njit(cache=True, nogil=True)
def _scratch():
    """Work arrays of one batch's element-by-element steps (the end conversions, the gather of
    the unknowns, each element's force and tangent)."""
    L = LANES
    return (np.empty(14), np.empty(3), np.empty((L, 14)), np.empty((L, 3, 3)), np.empty((3, 3)), np.empty(3),
            np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty(14), np.empty((14, 14)), np.empty(14),
            np.empty((3, 14)))


CHUNKS = 64
"""Parts of a parallel evaluation, each a run of batches that allocates its work arrays once:
enough for any core count to share out evenly (an allocation per batch, where the threads
contended for the allocator, made two threads only 1.35 times faster than one)."""


@njit(parallel=True, cache=True, nogil=True)
def _batches_parallel(positions, rolls, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed,
                      tangents):
    E = weights.shape[0]
    energy = np.zeros(E)
    degenerate = np.zeros(E, dtype=np.bool_)
    batches = (E + LANES - 1) // LANES
    chunks = min(batches, CHUNKS)
    for c in prange(chunks):
        work, scratch = _work(), _scratch()
        for b in range(c * batches // chunks, (c + 1) * batches // chunks):
            _batch(b * LANES, positions, rolls, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke,
                   with_tangent, mixed, tangents, energy, degenerate, work, scratch)
    return energy, degenerate


@njit(cache=True, nogil=True)
def _batches_serial(positions, rolls, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed,
                    tangents):
    E = weights.shape[0]
    energy = np.zeros(E)
    degenerate = np.zeros(E, dtype=np.bool_)
    work, scratch = _work(), _scratch()
    for b in range((E + LANES - 1) // LANES):
        _batch(b * LANES, positions, rolls, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke,
               with_tangent, mixed, tangents, energy, degenerate, work, scratch)
    return energy, degenerate


PARALLEL_ELEMENTS = 400
"""Below this many elements the thread start-up costs more than it saves."""


def lane_operators(G: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """G (E, Q, 8, 14) laid out for the kernel's batches of LANES elements: P = G[:, :, 0:6,
    POSITION] as (B, Q, 6, 12, LANES) and R = G[:, :, 6:8, (6, 13)] as (B, Q, 4, LANES), the
    last batch padded with zeros. The operators are constant, and gathering them into lanes at
    every evaluation took a tenth of a tangent's time and a third of a force's."""
    count, points = G.shape[:2]
    batches = -(-count // LANES)
    positions = np.zeros((batches * LANES, points, 6, 12))
    positions[:count] = G[:, :, 0:6][:, :, :, POSITION]
    rolls = np.zeros((batches * LANES, points, 4))
    rolls[:count] = G[:, :, [6, 6, 7, 7], [6, 13, 6, 13]]
    return (np.ascontiguousarray(positions.reshape(batches, LANES, points, 6, 12).transpose(0, 2, 3, 4, 1)),
            np.ascontiguousarray(rolls.reshape(batches, LANES, points, 4).transpose(0, 2, 3, 1)))


def element_forces(G, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed=0,
                   tangents=None, lanes=None):
    """Element energies (E,), forces fe (E, 14) and tangents ke (E, 14, 14), in place.

    G (E, Q, 8, 14), weights (E, Q) = Gauss weight times element length [m], kq (E, Q, 3) the
    reference curvatures and kn (E, Q, 3) the natural ones [1/m],
    chart = (poles (E, 3) in reference components, end_poles (E, 3) the pole of each end
    node's chart, converts (E,) whether they differ, end_tangent (E, 3, 14) with
    a_end = end_tangent q_e + e1, branches (E,) [rad] where each conversion is continued from)
    as Chart.arrays gives it, stiffness (E, 4) = (EA, GJ, EI2, EI3); `mixed` and the unit
    tangents kept between Newton iterates, `tangents` (E, Q, 3), as in _batch; `lanes`:
    lane_operators(G), when the caller keeps them. Raises ZeroDivisionError where a deformed
    tangent is parallel to its element's pole or vanishes.
    """
    if tangents is None:
        tangents = _NO_TANGENTS
    if lanes is None:
        lanes = lane_operators(G)
    kernel = _batches_parallel if weights.shape[0] >= PARALLEL_ELEMENTS else _batches_serial
    energy, degenerate = kernel(*lanes, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent,
                                mixed if with_tangent else 0, tangents)
    if degenerate.any():
        raise ZeroDivisionError(f"element {int(np.argmax(degenerate))}: the strains divide by 1 - T13^2 = 0")
    return energy


_NO_TANGENTS = np.zeros((1, 1, 3))


@njit(cache=True, nogil=True, error_model="numpy")
def point_strains(z, k, p):
    """Strains (n, 4) = (e, rho1, rho2, rho3) and their z-gradients (n, 4, 8) at points."""
    n = z.shape[0]
    eps = np.empty((n, 4))
    jac = np.empty((n, 4, 8))
    for i in range(n):
        strain_grad(z[i], k[i], p[i], eps[i], jac[i])
    return eps, jac


def section_frames(a: np.ndarray, phi: np.ndarray, pole: np.ndarray) -> np.ndarray:
    """Deformed frames (n, 3, 3), rows (i1, i2, i3) in reference components (Eq. 4).

    i1 = a/|a|; î2 = normalize(p x i1); î3 = i1 x î2; (i2, i3) = (î2, î3) turned by phi about i1.
    """
    i1 = a / np.linalg.norm(a, axis=1)[:, None]
    c2 = np.cross(pole, i1)
    c2 /= np.linalg.norm(c2, axis=1)[:, None]
    c3 = np.cross(i1, c2)
    c, s = np.cos(phi)[:, None], np.sin(phi)[:, None]
    return np.stack([i1, c * c2 + s * c3, -s * c2 + c * c3], axis=1)


def roll_angle(a: np.ndarray, i2: np.ndarray, pole: np.ndarray) -> np.ndarray:
    """The phi (n,) that turns î2 = normalize(p x a) onto the unit vector i2 (normal to a)."""
    out = np.empty(len(a))
    _roll_angles(np.ascontiguousarray(a, dtype=float), np.ascontiguousarray(i2, dtype=float),
                 np.ascontiguousarray(pole, dtype=float), out)
    return out


@njit(cache=True, nogil=True)
def _roll_angles(a, i2, pole, out):
    """roll_angle point by point (compiled: it runs for every clamp at every step, mostly on a
    handful of points, where numpy's per-call cost is the whole cost)."""
    c2, c3 = np.empty(3), np.empty(3)
    for n in range(a.shape[0]):
        out[n] = roll_of(a[n], i2[n], pole[n], c2, c3)


@njit(cache=True, nogil=True, error_model="numpy")
def section_axes(a, p, c2, c3):
    """c2 = normalize(p x a), c3 = normalize(a) x c2 (Eq. 4: the chart's section axes before
    the roll), written in place."""
    _c2(p, a, c2)
    size = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    t0, t1, t2 = a[0] / size, a[1] / size, a[2] / size
    c3[0] = t1 * c2[2] - t2 * c2[1]
    c3[1] = t2 * c2[0] - t0 * c2[2]
    c3[2] = t0 * c2[1] - t1 * c2[0]


@njit(cache=True, nogil=True, error_model="numpy")
def roll_of(a, i2, p, c2, c3):
    """The roll (roll_angle) of one tangent a (3,) and section axis i2 (3,) about pole p;
    c2, c3 (3,) are scratch."""
    section_axes(a, p, c2, c3)
    return np.arctan2(i2[0] * c3[0] + i2[1] * c3[1] + i2[2] * c3[2], i2[0] * c2[0] + i2[1] * c2[1] + i2[2] * c2[2])

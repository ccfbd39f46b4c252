"""The paper's element: strain energy, internal force and exact tangent (Eq. 13-23).

At each quadrature point z = G q_e + g0 (8 numbers, linear in the element's 14 unknowns), the
energy density and its derivatives come in closed form from `_kernels` (energy_jet), with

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

from ._kernels import energy_grad, energy_jet, roll_rate_jet, strain_grad


POSITION = np.array([0, 1, 2, 3, 4, 5, 7, 8, 9, 10, 11, 12])
"""The element unknowns that a and a' depend on (u, v, w and their slopes at both nodes); the
other two, phi at each node, enter only phi and phi' (shape.point_operator)."""


@njit(cache=True, nogil=True)
def _scratch():
    """Work arrays of one element evaluation, allocated once per thread of work."""
    return (np.empty(14), np.empty(12), np.empty(8), np.empty(8), np.empty((8, 8)), np.empty((6, 12)),
            np.empty((8, 12)), np.empty(14), np.empty((14, 14)), np.empty((12, 12)), np.empty((12, 2)),
            np.empty(14), np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty(3), np.empty((3, 3)))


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
    _c2(p_node, a, c_from)
    _c2(p_elem, a, c_to)
    n = np.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])
    cross = ((c_to[1] * c_from[2] - c_to[2] * c_from[1]) * a[0]
             + (c_to[2] * c_from[0] - c_to[0] * c_from[2]) * a[1]
             + (c_to[0] * c_from[1] - c_to[1] * c_from[0]) * a[2]) / n
    dot = c_to[0] * c_from[0] + c_to[1] * c_from[1] + c_to[2] * c_from[2]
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
    return np.arctan2(cross, dot)


@njit(cache=True, nogil=True, error_model="numpy")
def _tension(z, ea, mixed, kept):
    """The axial force [N] that weights the Hessian of e at a point (see _element's `mixed`);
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
def _element(e, G, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed, tangents,
             scratch):
    """Energy of element e; its force and (optionally) tangent written into fe[e], ke[e].

    G splits into P = G[0:6, POSITION] (a and a' from the positions and slopes) and the 2 x 2
    R = G[6:8, (6, 13)] (phi and phi' from the two rolls), so G^T H G is formed from P^T H P
    (dense for a curved element), P^T H R and R^T H R without testing G's zeros one by one.

    `mixed` (tangent evaluations only): 0 the exact tangent; 1 also keep each point's unit
    tangent a/|a| in `tangents` (E, Q, 3); 2 weight the Hessian of e by the axial force of the
    strain linearized at the kept tangents, EA (a_kept . a - 1), instead of EA (|a| - 1), and
    keep the new ones (Newton's mixed iterates, MIXED_NEWTON)."""
    (qe, qp, z, grad, hess, P, T, f, kk, kpp, kpr, u, hd, w_a, dw_a, w_b, dw_b) = scratch
    poles, end_poles, converts, end_tangent, branches = chart
    n_q = weights.shape[1]
    for j in range(14):
        qe[j] = q[element_dofs[e, j]]
    convert = converts[e]
    if convert:
        raw = _end_conversion(e, end_tangent, qe, end_poles[e], poles[e], u, hd, T[0:3, 0:3],
                              w_a, dw_a, w_b, dw_b)
        qe[13] += branches[e] + (raw - branches[e] + np.pi) % (2.0 * np.pi) - np.pi  # chart.continued
    else:
        qe[13] += branches[e]  # constant: a ring's closed-in twist (Rod.twist_turns) or zero
    for j in range(12):
        qp[j] = qe[POSITION[j]]
    f[:] = 0.0
    if with_tangent:
        kpp[:, :] = 0.0
        kpr[:, :] = 0.0
    k66 = k613 = k1313 = 0.0
    en = 0.0
    for iq in range(n_q):
        g = G[e, iq]
        for i in range(6):
            for j in range(12):
                P[i, j] = g[i, POSITION[j]]
        r00, r01, r10, r11 = g[6, 6], g[6, 13], g[7, 6], g[7, 13]
        for i in range(6):
            acc = 0.0
            for j in range(12):
                acc += P[i, j] * qp[j]
            z[i] = acc
        z[0] += 1.0
        z[6] = r00 * qe[6] + r01 * qe[13]
        z[7] = r10 * qe[6] + r11 * qe[13]
        w = weights[e, iq]
        if with_tangent:
            tension = _tension(z, stiffness[e, 0], mixed, tangents[e, iq] if mixed else tangents[0, 0])
            en += w * energy_jet(z, kq[e, iq], kn[e, iq], poles[e], stiffness[e], tension, grad, hess)
        else:
            en += w * energy_grad(z, kq[e, iq], kn[e, iq], poles[e], stiffness[e], grad)
        for j in range(12):
            acc = 0.0
            for i in range(6):
                acc += P[i, j] * grad[i]
            f[POSITION[j]] += w * acc
        f[6] += w * (r00 * grad[6] + r10 * grad[7])
        f[13] += w * (r01 * grad[6] + r11 * grad[7])
        if not with_tangent:
            continue
        for j in range(8):  # energy_jet writes the upper triangle
            for m in range(j + 1, 8):
                hess[m, j] = hess[j, m]
        for i in range(8):  # T = w H[:, 0:6] P
            for b in range(12):
                acc = 0.0
                for m in range(6):
                    acc += hess[i, m] * P[m, b]
                T[i, b] = w * acc
        for a in range(12):
            for b in range(a, 12):
                acc = 0.0
                for i in range(6):
                    acc += P[i, a] * T[i, b]
                kpp[a, b] += acc
            # P^T H R, from the rows of T that belong to phi and phi'
            kpr[a, 0] += r00 * T[6, a] + r10 * T[7, a]
            kpr[a, 1] += r01 * T[6, a] + r11 * T[7, a]
        h66, h67, h77 = w * hess[6, 6], w * hess[6, 7], w * hess[7, 7]
        k66 += r00 * (h66 * r00 + h67 * r10) + r10 * (h67 * r00 + h77 * r10)
        k613 += r00 * (h66 * r01 + h67 * r11) + r10 * (h67 * r01 + h77 * r11)
        k1313 += r01 * (h66 * r01 + h67 * r11) + r11 * (h67 * r01 + h77 * r11)
    if with_tangent:
        for a in range(12):
            pa = POSITION[a]
            for b in range(a, 12):
                pb = POSITION[b]
                kk[pa, pb] = kpp[a, b]
                kk[pb, pa] = kpp[a, b]
            kk[pa, 6] = kk[6, pa] = kpr[a, 0]
            kk[pa, 13] = kk[13, pa] = kpr[a, 1]
        kk[6, 6], kk[13, 13] = k66, k1313
        kk[6, 13] = kk[13, 6] = k613
    if convert:
        _chain_end_conversion(e, end_tangent, f, kk, u, hd, with_tangent)
    fe[e] = f
    if with_tangent:
        ke[e] = kk
    return en


@njit(cache=True, nogil=True, error_model="numpy")
def _chain_end_conversion(e, end_tangent, f, kk, u, hd, with_tangent):
    """f, K of phi_end + delta(q_e) from those of phi_end: f + f13 u and
    K + u K13^T + K13 u^T + K1313 u u^T + f13 A^T hd A with A the end-tangent operator."""
    f13 = f[13]
    if with_tangent:
        k13 = kk[13].copy()
        k1313 = k13[13]
        op = end_tangent[e]
        for a in range(14):
            for b in range(14):
                acc = 0.0
                for i in range(3):
                    if op[i, a] != 0.0:
                        for m in range(3):
                            acc += op[i, a] * hd[i, m] * op[m, b]
                kk[a, b] += u[a] * k13[b] + k13[a] * u[b] + k1313 * u[a] * u[b] + f13 * acc
    for a in range(14):
        f[a] += f13 * u[a]


@njit(parallel=True, cache=True, nogil=True, error_model="numpy")
def _elements_parallel(G, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed, tangents):
    energy = np.zeros(weights.shape[0])
    for e in prange(weights.shape[0]):
        energy[e] = _element(e, G, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed,
                             tangents, _scratch())
    return energy


@njit(cache=True, nogil=True, error_model="numpy")
def _elements_serial(G, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed, tangents):
    energy = np.zeros(weights.shape[0])
    scratch = _scratch()
    for e in range(weights.shape[0]):
        energy[e] = _element(e, G, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed,
                             tangents, scratch)
    return energy


PARALLEL_ELEMENTS = 400
"""Below this many elements the thread start-up costs more than it saves."""


def element_forces(G, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent, mixed=0,
                   tangents=None):
    """Element energies (E,), forces fe (E, 14) and tangents ke (E, 14, 14), in place.

    G (E, Q, 8, 14), weights (E, Q) = Gauss weight times element length [m], kq (E, Q, 3) the
    reference curvatures and kn (E, Q, 3) the natural ones [1/m],
    chart = (poles (E, 3) in reference components, end_poles (E, 3) the pole of each end
    node's chart, converts (E,) whether they differ, end_tangent (E, 3, 14) with
    a_end = end_tangent q_e + e1, branches (E,) [rad] where each conversion is continued from)
    as Chart.arrays gives it, stiffness (E, 4) = (EA, GJ, EI2, EI3); `mixed` and the unit
    tangents kept between Newton iterates, `tangents` (E, Q, 3), as in _element.
    """
    if tangents is None:
        tangents = _NO_TANGENTS
    kernel = _elements_parallel if weights.shape[0] >= PARALLEL_ELEMENTS else _elements_serial
    return kernel(G, weights, kq, kn, chart, stiffness, element_dofs, q, fe, ke, with_tangent,
                  mixed if with_tangent else 0, tangents)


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

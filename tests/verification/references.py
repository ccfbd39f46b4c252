"""Independent reference solutions for the verification tests (closed forms and scipy ODE
solutions; nothing here calls ropekit)."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc


def elastica_tip_load(alpha: float) -> dict:
    """Inextensible cantilever under a dead tip load P normal to its clamped direction,
    alpha = P L^2 / EI (Bisshopp & Drucker 1945; Mattiasson 1981, elliptic-integral form).

    With theta the tangent angle from the clamped direction, EI theta'' = -P cos(theta),
    theta(0) = 0, theta'(L) = 0. The substitution 1 + sin(theta) = 2 k^2 sin^2(psi) with
    k^2 = (1 + sin theta0) / 2 (theta0 the tip angle) gives

        sqrt(alpha) = K(k) - F(psi1, k),                   sin(psi1) = 1 / (sqrt(2) k),
        x_tip / L = sqrt(2 sin(theta0) / alpha)            (horizontal projection),
        v / L = 1 - 2 (E(k) - E(psi1, k)) / sqrt(alpha)    (deflection along the load).

    Returns theta0 [rad], x_tip/L, the end shortening u/L = 1 - x_tip/L and v/L.
    (scipy's elliptic integrals take the parameter m = k^2.)
    """

    def parts(theta0):
        m = 0.5 * (1.0 + math.sin(theta0))
        psi1 = math.asin(1.0 / math.sqrt(2.0 * m))
        return m, psi1, ellipk(m) - ellipkinc(psi1, m)

    theta0 = brentq(lambda t: parts(t)[2] - math.sqrt(alpha), 1e-12, 0.5 * math.pi - 1e-12,
                    xtol=1e-15, rtol=1e-15)
    m, psi1, root = parts(theta0)
    x = math.sqrt(2.0 * math.sin(theta0) / alpha)
    v = 1.0 - 2.0 * (ellipe(m) - ellipeinc(psi1, m)) / root
    return {"theta0": theta0, "x": x, "u": 1.0 - x, "v": v}


def planar_cantilever(length: float, ei: float, ea: float, tip_force=(0.0, 0.0),
                      per_length=(0.0, 0.0), rtol: float = 1e-12, samples=None) -> dict:
    """Extensible planar elastica of a cantilever clamped at the origin along +x, by shooting.

    Dead loads in the (x, z) plane: `tip_force` [N] at s = L and `per_length` [N/m] per unit
    reference length. The section force n(s) (exerted by the part beyond s) is known in closed
    form, n(s) = P + q (L - s); the tangent is t = (cos theta, sin theta), the axial strain
    e = (n . t) / EA, r' = (1 + e) t, and with the bending moment m = EI theta' (per unit
    reference length) the moment balance is m' = -(r' x n) (2D cross product x_1 z_2 - z_1 x_2).
    Unknown m(0) is found by brentq so that m(L) = 0 (free end); DOP853 with rtol `rtol`.

    This is the continuum model the element discretizes (Euler-Bernoulli, e = |r'| - 1,
    curvature per reference length); EA -> infinity gives the inextensible elastica.
    Returns tip (x, z) [m], the tip angle, m(0), and (x, z) at `samples` (arc lengths) if given.
    """
    p = np.asarray(tip_force, dtype=float)
    w = np.asarray(per_length, dtype=float)

    def rhs(s, y):
        _, _, th, m = y
        n = p + w * (length - s)
        c, sn = math.cos(th), math.sin(th)
        stretch = 1.0 + (n[0] * c + n[1] * sn) / ea
        rp = (stretch * c, stretch * sn)
        return [rp[0], rp[1], m / ei, -(rp[0] * n[1] - rp[1] * n[0])]

    def shoot(m0, dense=False):
        return solve_ivp(rhs, (0.0, length), [0.0, 0.0, 0.0, m0], method="DOP853", rtol=rtol,
                         atol=rtol * 1e-3 * max(1.0, abs(m0)), dense_output=dense)

    # |m(0)| is at most the moment of the loads about the clamp with the rod straight and
    # stretched; m(L) changes sign over [-bound, bound]
    total = np.linalg.norm(p) * length + 0.5 * np.linalg.norm(w) * length**2
    bound = 1.1 * total * (1.0 + (np.linalg.norm(p) + np.linalg.norm(w) * length) / ea) + 1e-300
    m0 = brentq(lambda m: shoot(m).y[3, -1], -bound, bound, xtol=1e-15 * bound, rtol=1e-15)
    sol = shoot(m0, dense=True)
    out = {"x": sol.y[0, -1], "z": sol.y[1, -1], "theta": sol.y[2, -1], "m0": m0}
    if samples is not None:
        pts = sol.sol(np.asarray(samples, dtype=float))
        out["curve"] = np.stack([pts[0], pts[1]], axis=1)
    return out


def kirchhoff_rod_tip_force(frame0, curvature, length: float, stiffness, tip_force,
                            rtol: float = 1e-12, steps: int = 6) -> dict:
    """3D extensible Kirchhoff rod clamped at s = 0 with a dead force at the free end s = L,
    by shooting on the initial moment (an independent solution of the element's continuum).

    The section frame D = (d1, d2, d3) (rows, global) starts at `frame0`; the reference
    curvatures `curvature` = (k1, k2, k3) are constant. With stiffness = (EA, GJ, EI2, EI3):
    the section force is n(s) = P (no distributed load), the moment balance m' = -r' x n,
    the material curvatures kappa_i = k_i + (m . d_i) / (stiffness_i), d_i' = omega x d_i with
    omega = sum kappa_i d_i, the axial strain e = (n . d1) / EA and r' = (1 + e) d1. The three
    unknowns m(0) make m(L) = 0; they are found by scipy.optimize.root, continuing the load
    from zero in `steps` increments (DOP853, rtol `rtol`). Returns the tip position relative to
    the clamp (global) and m(0).
    """
    from scipy.optimize import root

    ea, gj, ei2, ei3 = stiffness
    stiff = np.array([gj, ei2, ei3])
    k0 = np.asarray(curvature, dtype=float)
    f0 = np.asarray(frame0, dtype=float)

    def rhs(s, y, n):
        d = y[3:12].reshape(3, 3)
        m = y[12:15]
        kappa = k0 + (d @ m) / stiff
        omega = kappa @ d
        rp = (1.0 + np.dot(n, d[0]) / ea) * d[0]
        dd = np.cross(omega[None, :], d)
        return np.concatenate([rp, dd.ravel(), -np.cross(rp, n)])

    def shoot(m0, n):
        y0 = np.concatenate([np.zeros(3), f0.ravel(), m0])
        return solve_ivp(rhs, (0.0, length), y0, args=(n,), method="DOP853", rtol=rtol,
                         atol=rtol * 1e-2)

    p = np.asarray(tip_force, dtype=float)
    m0 = np.zeros(3)
    scale = np.linalg.norm(p) * length
    for lam in np.linspace(0.0, 1.0, steps + 1)[1:]:
        n = lam * p
        sol = root(lambda m, n=n: shoot(m * scale, n).y[12:15, -1] / scale, m0 / scale, method="hybr",
                   options={"xtol": 1e-12})
        if np.linalg.norm(sol.fun) > 1e-9:
            raise RuntimeError(f"shooting failed at load factor {lam}: {sol.message}")
        m0 = sol.x * scale
    end = shoot(m0, p)
    return {"tip": end.y[0:3, -1], "frame": end.y[3:12, -1].reshape(3, 3), "m0": m0,
            "residual": np.linalg.norm(end.y[12:15, -1])}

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


# ----------------------------------------------------------------------------- dynamics


def cantilever_roots(count: int) -> np.ndarray:
    """The first `count` roots beta_n L of the clamped-free Euler-Bernoulli frequency equation
    cos(x) cosh(x) + 1 = 0 (1.8751, 4.6941, 7.8548, ...), by brentq on [(n - 1/2) pi -/+ 1];
    the bending frequencies are omega_n = (beta_n L)^2 sqrt(EI / (m L^4)) [rad/s]."""

    def f(x):
        return math.cos(x) * math.cosh(x) + 1.0

    return np.array([brentq(f, (n - 0.5) * math.pi - 1.0, (n - 0.5) * math.pi + 1.0, xtol=1e-15, rtol=1e-15)
                     for n in range(1, count + 1)])


def trapezoidal_true_frequency(apparent: np.ndarray, dt: float) -> np.ndarray:
    """Undamped Newmark average acceleration (beta = 1/4, gamma = 1/2) applied to x'' + w^2 x = 0
    has amplification roots exp(+/- i W dt) with tan(W dt / 2) = w dt / 2 (no amplitude error,
    period elongation only). Given the apparent frequencies W [rad/s] of a discrete history,
    returns the frequencies w of the system it integrated."""
    return 2.0 / dt * np.tan(0.5 * np.asarray(apparent, dtype=float) * dt)


def generalized_alpha_parameters(rho_inf: float) -> tuple[float, float, float, float]:
    """(alpha_m, alpha_f, beta, gamma) of Chung & Hulbert (1993) for a spectral radius rho_inf at
    infinite frequency (second-order accurate, maximal high-frequency dissipation), in the
    convention M a_{n+1-alpha_m} + K d_{n+1-alpha_f} = 0 with x_{n+1-alpha} = (1 - alpha)
    x_{n+1} + alpha x_n."""
    am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0)
    af = rho_inf / (rho_inf + 1.0)
    return am, af, 0.25 * (1.0 - am + af) ** 2, 0.5 - am + af


def alpha_method_amplification(omega_dt: float, alpha_m: float, alpha_f: float, beta: float, gamma: float,
                               zeta: float = 0.0) -> np.ndarray:
    """The 3x3 amplification matrix A of the generalized-alpha family for the single-degree-of-
    freedom oscillator x'' + 2 zeta w x' + w^2 x = 0 (Chung & Hulbert 1993, section 3), acting
    on (x, dt v, dt^2 a): (x, dt v, dt^2 a)_{n+1} = A (x, dt v, dt^2 a)_n. Built here from the
    three defining equations (balance at the alpha points and the Newmark updates of x and v)
    for the scaled step W = w dt; Newmark average acceleration is alpha_m = alpha_f = 0."""
    w2, c = omega_dt**2, 2.0 * zeta * omega_dt
    # unknowns (x1, y1 = dt v1, z1 = dt^2 a1) given (x0, y0, z0):
    #   (1 - am) z1 + am z0 + c ((1 - af) y1 + af y0) + w2 ((1 - af) x1 + af x0) = 0
    #   x1 = x0 + y0 + (1/2 - beta) z0 + beta z1
    #   y1 = y0 + (1 - gamma) z0 + gamma z1
    lhs = np.array([[w2 * (1.0 - alpha_f), c * (1.0 - alpha_f), 1.0 - alpha_m],
                    [1.0, 0.0, -beta],
                    [0.0, 1.0, -gamma]])
    rhs = np.array([[-w2 * alpha_f, -c * alpha_f, -alpha_m],
                    [1.0, 1.0, 0.5 - beta],
                    [0.0, 1.0, 1.0 - gamma]])
    return np.linalg.solve(lhs, rhs)


def principal_roots(amplification: np.ndarray) -> tuple[float, float]:
    """(spectral radius of the principal pair, its phase per step [rad]) of an amplification
    matrix whose principal roots are the complex pair (the oscillatory regime)."""
    lam = np.linalg.eigvals(amplification)
    pair = lam[np.argmax(np.abs(lam.imag))]
    return float(abs(pair)), float(abs(np.angle(pair)))


def rayleigh_coefficients(ratios, omegas) -> tuple[float, float]:
    """alpha [1/s], beta [s] of C = alpha M + beta K with damping ratios zeta_i = alpha / (2 w_i)
    + beta w_i / 2 at the two circular frequencies w_i (the 2x2 system solved by hand):
    beta = 2 (z2 w2 - z1 w1) / (w2^2 - w1^2), alpha = 2 w1 w2 (z1 w2 - z2 w1) /
    (w2^2 - w1^2)."""
    (z1, z2), (w1, w2) = ratios, omegas
    d = w2 * w2 - w1 * w1
    return 2.0 * w1 * w2 * (z1 * w2 - z2 * w1) / d, 2.0 * (z2 * w2 - z1 * w1) / d


def cantilever_triangular_load(q0: float, length: float, ei: float) -> dict:
    """Euler-Bernoulli cantilever under a load per length rising linearly from 0 at the clamp to
    q0 at the free end: the bending moment is M(s) = q0 (L^3 / 3 - s L^2 / 2 + s^3 / 6) / L, and
    integrating M / EI once and twice from the clamp gives the tip slope q0 L^3 / (8 EI) and the
    tip deflection 11 q0 L^4 / (120 EI); the clamp curvature is M(0) / EI = q0 L^2 / (3 EI)."""
    return {"deflection": 11.0 * q0 * length**4 / (120.0 * ei), "slope": q0 * length**3 / (8.0 * ei),
            "curvature": q0 * length**2 / (3.0 * ei)}

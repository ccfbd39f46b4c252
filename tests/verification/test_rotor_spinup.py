"""Spin-up of the paper's flexible rotor blade (Duan, Li & Pai 2013, Section 5.2, Figs. 7-8).

The dynamic tests run the shipped scene assets/scenes/rotor_spinup.toml in full, as the paper
does: the 479 x 50.8 x 0.45 mm titanium blade (20 elements) starts from its static sag under
gravity and its hub spins up about +z with Omega = 2 pi t rad/s for 4 s (8 revolutions;
about 2800 adaptive steps, ~5 s here). The run is shared by the tests of this module. The
tip's vertical position is recorded at every accepted step (an on_step callback).

Everything the results are compared with is computed here without ropekit: the quasi-static
rotating elastica (shooting), Southwell's formula, the Euler-Bernoulli roots and the exact
linear rotating cantilever (an independent cubic Hermite Rayleigh-Ritz model in numpy).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from references import cantilever_roots
from scipy import signal
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline
from scipy.linalg import eigh
from scipy.optimize import root

from ropekit.fem.blocks import BlockMatrix
from ropekit.fem.mass import element_mass
from ropekit.scene import load_scene
from ropekit.solvers.dynamic import solve_dynamic
from ropekit.solvers.modal import natural_frequencies

SCENE = Path(__file__).resolve().parents[2] / "assets" / "scenes" / "rotor_spinup.toml"
SOUTHWELL = np.array([1.1933, 6.4782])  # K_1, K_2: uniform cantilever, no hub offset
FS = 1000.0  # Hz, resampling of the tip signal
BANDS = ((1.0, 7.0), (7.0, 22.0))  # Hz, pass bands of flap modes 1 and 2
WINDOW = 0.5  # s


# ----------------------------------------------------------------------------- the blade
MODEL = load_scene(SCENE).model
ROD = MODEL.rods[0]
L = ROD.length
EI = ROD.material.youngs_modulus * ROD.section.i2  # flap: bending about the width axis iy
EA = ROD.material.youngs_modulus * ROD.section.area
MASS = ROD.material.density * ROD.section.area  # kg/m
G = float(np.linalg.norm(MODEL.gravity))
SPIN = MODEL.constraints[0].motion
OMEGA0 = math.sqrt(EI / (MASS * L**4))  # rad/s


def spin(t):
    """Hub speed [rad/s]."""
    return SPIN.omega0 + SPIN.alpha * np.asarray(t, dtype=float)


def revolution(n: int) -> tuple[float, float]:
    """Times [s] at which revolution n starts and ends (angle = alpha t^2 / 2, omega0 = 0)."""
    return math.sqrt(4 * math.pi * (n - 1) / SPIN.alpha), math.sqrt(4 * math.pi * n / SPIN.alpha)


# ----------------------------------------------------------------------------- references
def southwell(speed) -> np.ndarray:
    """(2, n) flap frequencies [Hz]: omega_i^2 = omega_i0^2 + K_i Omega^2."""
    w0 = cantilever_roots(2) ** 2 * OMEGA0
    speed = np.atleast_1d(speed)
    return np.sqrt(w0[:, None] ** 2 + SOUTHWELL[:, None] * speed[None] ** 2) / (2 * math.pi)


def rotating_cantilever(speed, count: int = 2, elements: int = 50) -> np.ndarray:
    """(count, n) flap frequencies [Hz] of the linear Euler-Bernoulli cantilever with the
    centrifugal tension N = m Omega^2 (L^2 - x^2) / 2: EI w'''' - (N w')' = m omega^2 w, by
    cubic Hermite elements (consistent mass and geometric stiffness, 4-point Gauss)."""
    h = L / elements
    gx, gw = np.polynomial.legendre.leggauss(4)
    xi, gw = 0.5 * (gx + 1.0), 0.5 * gw * h
    n = np.stack([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, h * (xi**3 - xi**2)])
    dn = np.stack([6 * xi**2 - 6 * xi, h * (1 - 4 * xi + 3 * xi**2), 6 * xi - 6 * xi**2, h * (3 * xi**2 - 2 * xi)]) / h
    ddn = np.stack([12 * xi - 6, h * (6 * xi - 4), 6 - 12 * xi, h * (6 * xi - 2)]) / h**2
    size = 2 * (elements + 1)
    k, m, g = (np.zeros((size, size)) for _ in range(3))
    for e in range(elements):
        x = (e + xi) * h
        block = slice(2 * e, 2 * e + 4)
        k[block, block] += EI * np.einsum("iq,jq,q->ij", ddn, ddn, gw)
        m[block, block] += MASS * np.einsum("iq,jq,q->ij", n, n, gw)
        g[block, block] += np.einsum("iq,jq,q->ij", dn, dn, gw * 0.5 * MASS * (L**2 - x**2))
    k, m, g = k[2:, 2:], m[2:, 2:], g[2:, 2:]  # clamped: w = w' = 0 at the hub
    return np.array([np.sqrt(eigh(k + w * w * g, m, eigvals_only=True, subset_by_index=[0, count - 1]))
                     for w in np.atleast_1d(speed)]).T / (2 * math.pi)


def rotating_elastica_tip_z(speed: float, guess=None):
    """Tip z [m] of the blade in steady rotation at `speed` [rad/s] under gravity: the planar
    extensible elastica in the rotating (radial, vertical) plane, loaded per reference length
    by the centrifugal force m Omega^2 x(s) and the weight -m g, clamped horizontally at the
    hub, free at the tip; shooting on (n_x(0), m(0)) (DOP853, rtol 1e-11)."""

    def rhs(s, y):
        x, _z, th, nx, nz, mo = y
        c, sn = math.cos(th), math.sin(th)
        stretch = 1.0 + (nx * c + nz * sn) / EA
        rx, rz = stretch * c, stretch * sn
        return [rx, rz, mo / EI, -MASS * speed**2 * x, MASS * G, -(rx * nz - rz * nx)]

    scale = np.array([MASS * G * L, MASS * G * L * L])

    def shoot(p):
        return solve_ivp(rhs, (0.0, L), [0.0, 0.0, 0.0, p[0], -MASS * G * L, p[1]], method="DOP853",
                         rtol=1e-11, atol=1e-14).y[:, -1]

    guess = np.array([0.5 * MASS * speed**2 * L**2, -0.5 * MASS * G * L**2]) if guess is None else guess
    sol = root(lambda p: shoot(p * scale)[[3, 5]] / scale, guess / scale, method="hybr", options={"xtol": 1e-12})
    end = shoot(sol.x * scale)
    assert np.abs(end[[3, 5]] / scale).max() < 1e-9, sol.message
    return end[1], sol.x * scale


def quasi_static_tip_z(times) -> np.ndarray:
    grid = np.arange(0.0, np.max(times) + 0.0500001, 0.05)
    z, guess = [], None
    for t in grid:
        zt, guess = rotating_elastica_tip_z(float(spin(t)), guess)
        z.append(zt)
    return CubicSpline(grid, z)(times)


# ----------------------------------------------------------------------------- ropekit side
@pytest.fixture(scope="module")
def spinup():
    scene = load_scene(SCENE)
    tip_dof = scene.model.mesh.node_dofs(0, ROD.node_count - 1)[2]  # w of the tip; reference frame = global
    record = []
    traj = solve_dynamic(scene.model, scene.analysis.settings,
                         on_step=lambda state, info: record.append((state.t, state.q[tip_dof])))
    assert traj.status == "completed"
    t, z = np.array([(0.0, traj.q[0][tip_dof])] + record).T
    keep = np.concatenate([[True], np.diff(t) > 1e-12])
    grid = np.arange(0.0, t[-1] + 0.5 / FS, 1.0 / FS)
    tip_z = np.array([traj.sample(ROD.name, [L], frame=i).positions[0, 2] for i in range(len(traj))])
    print(f"\nrotor spin-up, {scene.analysis.settings.duration} s: {len(traj.steps)} steps "
          f"({traj.failed_steps} failed and retried), "
          f"{np.mean([s['iterations'] for s in traj.steps]):.2f} Newton iterations per step, "
          f"{traj.wall_seconds:.1f} s")
    return {"traj": traj, "frame_z": tip_z, "t": grid, "z": CubicSpline(t[keep], z[keep])(grid)}


def flap_frequencies(q, t: float, count: int = 6) -> np.ndarray:
    """natural_frequencies about (q, t), keeping the modes with more than half their kinetic
    energy in vertical translation (phi_z^T M phi_z of the mass-normalized mode, phi_z its w,
    w' unknowns): the flap modes, not the lead-lag, lateral-torsional or torsion modes."""
    freq, modes = natural_frequencies(MODEL, q, count=count, time=t)
    mesh = MODEL.mesh
    mass = BlockMatrix(element_mass(mesh), mesh.element_dofs, mesh.dof_count).tocsr()
    keep = np.zeros(mesh.dof_count, dtype=bool)
    keep[2::7] = keep[5::7] = True
    phi = np.where(keep[:, None], modes, 0.0)
    return freq[np.einsum("ik,ik->k", phi, mass @ phi) > 0.5]


def spinning_state(t: float) -> np.ndarray:
    """The straight blade turned with the hub to its angle at time t and stretched by the
    centrifugal tension, u = m Omega^2 (L^2 x - x^3 / 3) / (2 EA) (cubic, so held exactly by
    the Hermite interpolation): the state Southwell's formula linearizes about."""
    x = ROD.node_s
    w, angle = float(spin(t)), 0.5 * SPIN.alpha * t * t
    c, s = math.cos(angle), math.sin(angle)
    u = MASS * w * w / (2 * EA) * (L**2 * x - x**3 / 3)
    up = MASS * w * w / (2 * EA) * (L**2 - x**2)
    q = np.zeros(MODEL.mesh.dof_count)
    for j in range(ROD.node_count):
        dofs = MODEL.mesh.node_dofs(0, j)
        q[dofs[0:3]] = [c * (x[j] + u[j]) - x[j], s * (x[j] + u[j]), 0.0]
        q[dofs[3:6]] = [c * (1 + up[j]) - 1, s * (1 + up[j]), 0.0]
    return q


# ----------------------------------------------------------------------------- tests
def test_spinup_lifts_the_tip_toward_the_plane_of_rotation(spinup):
    """Tip height over the 4 s spin-up (paper Fig. 7b).

    SOURCE: (1) the paper: the blade starts from its static sag, 12.6 cm, and "the
    spinning-induced centrifugal force raises up the rotor when the spinning speed increases";
    (2) the quasi-static rotating elastica at the instantaneous speed Omega(t), computed here by
    shooting (the speed grows slowly against the flap frequencies, so the blade follows its
    steady-rotation equilibrium up to a small first-mode oscillation).
    TOLERANCE: start within the paper's 0.05 cm rounding of 12.6 cm; the mean height over each
    revolution rises from one revolution to the next, and over the 8th revolution lies above
    -2.5 cm (more than 80% of the sag recovered); it matches the quasi-static mean within 1 mm
    (the first-mode oscillation, 0.7 mm in amplitude, averages out over the revolution), and at
    every frame the tip stays within 2.5 mm (2% of the sag) of the quasi-static curve: the
    oscillation plus the lag of the first 0.5 s.
    """
    traj, z = spinup["traj"], spinup["frame_z"]
    qs = quasi_static_tip_z(traj.time)
    means, qs_means = [], []
    for n in range(1, 9):
        t0, t1 = revolution(n)
        inside = (traj.time >= t0 - 1e-9) & (traj.time <= t1 + 1e-9)
        means.append(z[inside].mean())
        qs_means.append(qs[inside].mean())
    print("mean tip z per revolution [cm]:", np.array2string(100 * np.array(means), precision=2))
    print("quasi-static               [cm]:", np.array2string(100 * np.array(qs_means), precision=2))
    print(f"max |z - quasi-static| = {1000 * np.abs(z - qs).max():.2f} mm")
    assert abs(100 * z[0] + 12.6) <= 0.05
    assert np.all(np.diff(means) > 0)
    assert means[-1] > -0.025
    assert abs(means[-1] - qs_means[-1]) < 1e-3
    assert np.abs(z - qs).max() < 0.02 * 0.126


def test_flap_frequencies_of_the_tip_signal_follow_southwell(spinup):
    """Time-varying frequencies of the two lowest flap modes in the tip's vertical motion
    (paper Fig. 8: about 1.5 -> 4.5 Hz and 10 -> 15 Hz).

    Method: the tip z of every step, resampled at 1 kHz, less the quasi-static rotating
    elastica, band-passed (Butterworth order 4, zero phase: 1-7 Hz, 7-22 Hz), Hilbert
    transform; the frequency in a 0.5 s window is the advance of the unwrapped phase over it.
    Windows centred at 1.25 ... 3.5 s: each lies wholly above 1 rev/s and ends 0.25 s before
    the record does.
    SOURCE: Southwell's formula omega_i^2 = omega_i0^2 + K_i Omega^2, K = 1.1933, 6.4782 for
    a uniform cantilever without hub offset (Wright et al. 1982; Hodges & Rutkowski 1981),
    omega_i0 the Euler-Bernoulli frequencies; averaged over each window like the measurement.
    TOLERANCE: 5% in every window (the blade is coned by gravity, the speed changes, and the
    exact curve bends up to 1.5% below Southwell's by 3.5 rev/s), and 1.5% on the mean over
    the windows.
    """
    t, x = spinup["t"], spinup["z"] - quasi_static_tip_z(spinup["t"])
    centers = np.arange(1.25, 3.5001, 0.25)
    errors = []
    for k, band in enumerate(BANDS):
        sos = signal.butter(4, band, btype="bandpass", fs=FS, output="sos")
        phase = np.unwrap(np.angle(signal.hilbert(signal.sosfiltfilt(sos, x, padtype="odd", padlen=1500))))
        a = np.searchsorted(t, centers - 0.5 * WINDOW)
        b = np.searchsorted(t, centers + 0.5 * WINDOW)
        measured = (phase[b] - phase[a]) / (t[b] - t[a]) / (2 * math.pi)
        reference = np.array([southwell(spin(np.linspace(c - 0.25, c + 0.25, 51)))[k].mean() for c in centers])
        errors.append(measured / reference - 1)
        print(f"flap mode {k + 1}: t [s] / measured / Southwell [Hz] / error")
        for c, f, r, e in zip(centers, measured, reference, errors[-1]):
            print(f"  {c:5.2f} {f:8.3f} {r:8.3f} {e:+7.2%}")
    errors = np.array(errors)
    assert np.abs(errors).max() < 0.05
    assert np.abs(errors.mean(axis=1)).max() < 0.015


def test_natural_frequencies_at_rest_match_euler_bernoulli():
    """natural_frequencies of the straight blade at rest (q = 0): the three lowest flap modes.

    SOURCE: the Euler-Bernoulli cantilever, omega_n = (beta_n L)^2 sqrt(EI / (m L^4)),
    beta_n L = 1.8751, 4.6941, 7.8548.
    TOLERANCE: 1e-4 relative; 20 cubic Hermite elements are within ~1e-6 for these modes
    (mode 3: ~2e-5).
    """
    freq = flap_frequencies(np.zeros(MODEL.mesh.dof_count), 0.0, count=8)[:3]
    reference = cantilever_roots(3) ** 2 * OMEGA0 / (2 * math.pi)
    print("\nat rest [Hz]:", freq, "Euler-Bernoulli:", reference)
    np.testing.assert_allclose(freq, reference, rtol=1e-4)


def test_natural_frequencies_of_a_spinning_blade_match_southwell(spinup):
    """natural_frequencies about spinning states: the tangent carries the centrifugal tension.

    (a) The straight blade turned to the hub angle and stretched by its centrifugal tension,
    at 2 and 4 rev/s. (b) The simulated (sagged, vibrating) states, averaged over the frames
    within +-0.25 s of t = 2 and 3 s: the instantaneous axial force carries undamped axial
    vibrations, so single frames scatter by several percent.
    SOURCE: Southwell's formula (K = 1.1933, 6.4782) and, for (a), the exact linear rotating
    cantilever computed here (cubic Hermite Rayleigh-Ritz, 50 elements, converged to ~1e-7).
    TOLERANCE: (a) 1e-4 against the exact curve, and 2.5% against Southwell, whose linear
    formula is itself 1.9% above the exact first mode at 4 rev/s; (b) 5% against Southwell.
    """
    for t in (2.0, 4.0):
        freq = flap_frequencies(spinning_state(t), t)[:2]
        exact = rotating_cantilever(spin(t))[:, 0]
        sw = southwell(spin(t))[:, 0]
        print(f"\nspinning at {t:g} rev/s [Hz]: {freq} exact {exact} Southwell {sw}")
        np.testing.assert_allclose(freq, exact, rtol=1e-4)
        np.testing.assert_allclose(freq, sw, rtol=0.025)
    traj = spinup["traj"]
    for t in (2.0, 3.0):
        frames = np.flatnonzero(np.abs(traj.time - t) <= 0.25 + 1e-9)
        freq = np.array([flap_frequencies(traj.q[i], traj.time[i])[:2] for i in frames])
        sw = np.array([southwell(spin(traj.time[i]))[:, 0] for i in frames]).mean(axis=0)
        print(f"simulated states t = {t:g} +- 0.25 s [Hz]: mean {freq.mean(axis=0)} sd {freq.std(axis=0)} "
              f"Southwell {sw}")
        np.testing.assert_allclose(freq.mean(axis=0), sw, rtol=0.05)

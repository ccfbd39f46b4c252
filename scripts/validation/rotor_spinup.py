"""Validation: the spin-up of a flexible rotor blade (Duan, Li & Pai 2013, Section 5.2, Figs. 7-8).

Runs assets/scenes/rotor_spinup.toml (the paper's 479 x 50.8 x 0.45 mm titanium blade, 20
elements, clamped at a hub spun up about +z with Omega = 2 pi t rad/s for 4 s, starting from
its static sag under gravity) and writes into docs/validation/:

    rotor_spinup_tip.csv / .png          the tip's vertical displacement against time (Fig. 7b),
                                         with the quasi-static rotating elastica at Omega(t)
    rotor_spinup_shapes.csv / .png       node positions during the 1st, 2nd, 4th and 8th
                                         revolutions (Figs. 7c-f)
    rotor_spinup_frequencies.csv / .png  the time-varying frequencies of the two lowest flap
                                         modes measured from the tip signal (Fig. 8), against
                                         the Southwell formula, the exact rotating cantilever and
                                         ropekit's own linearization (natural_frequencies)
    rotor_spinup_summary.json            the numbers quoted in rotor_spinup.md

The figures need matplotlib (skipped with a note when it is missing); everything else needs
only numpy and scipy.

    python scripts/validation/rotor_spinup.py [--scene PATH] [--out DIR]

References used here (nothing in them calls ropekit):

* non-rotating Euler-Bernoulli cantilever, omega_i0 = (beta_i L)^2 sqrt(EI / (m L^4)),
  beta_i L = 1.8751, 4.6941;
* Southwell's formula omega_i^2 = omega_i0^2 + K_i Omega^2 with the coefficients of a uniform
  cantilever without hub offset, K_1 = 1.1933, K_2 = 6.4782 (Wright et al. 1982; Hodges &
  Rutkowski 1981). It is the low-speed tangent of the exact curve, which bends below it;
* the exact (linear) rotating cantilever, EI w'''' - (N w')' = m omega^2 w with the centrifugal
  tension N = m Omega^2 (L^2 - x^2) / 2, solved here by 50 cubic Hermite elements (converged
  to ~1e-7; finer meshes start to lose digits to round-off);
* the quasi-static rotating elastica: the planar extensible elastica of the blade in the
  rotating frame under its weight and the centrifugal load m Omega^2 x(s), by shooting.

Time-frequency method: the tip's z at every accepted step, resampled to 1 kHz (cubic spline),
minus the quasi-static trend, is band-passed around each mode (4th-order Butterworth, zero
phase) and its analytic signal taken (Hilbert transform); the frequency in a window is the
advance of the unwrapped phase over the window divided by 2 pi times its length (0.5 s
windows every 0.25 s), compared with the references averaged over the same window. A
short-time Fourier ridge (Hann window, parabolic peak interpolation) is the cross-check.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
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

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "assets" / "scenes" / "rotor_spinup.toml"
OUT = ROOT / "docs" / "validation"

ROOTS = (1.8751040687, 4.6940911330)  # beta_i L of the clamped-free beam
SOUTHWELL = (1.1933, 6.4782)  # K_i, uniform cantilever, no hub offset
REVOLUTIONS = (1, 2, 4, 8)  # Figs. 7c-f
FS = 1000.0  # Hz, resampling rate of the tip signal
BANDS = ((1.0, 7.0), (7.0, 22.0))  # Hz, pass bands of flap modes 1 and 2
WINDOW = 0.5  # s, length of a frequency window
MODAL_HALF_WINDOW = 0.5 * WINDOW  # s, natural_frequencies is averaged over the frames within +-this


# ----------------------------------------------------------------------------- the blade
class Blade:
    """Properties of the scene's blade and hub: EI (flap), EA, m, L, g, Omega(t)."""

    def __init__(self, model) -> None:
        rod = model.rods[0]
        self.length = rod.length
        self.ei = rod.material.youngs_modulus * rod.section.i2
        self.ea = rod.material.youngs_modulus * rod.section.area
        self.mass = rod.material.density * rod.section.area
        self.g = float(np.linalg.norm(model.gravity))
        spin = next(c.motion for c in model.constraints if getattr(c, "motion", None) is not None)
        if spin.times is not None:
            raise ValueError("expected a spin with constant angular acceleration")
        self.omega0, self.alpha = spin.omega0, spin.alpha
        self.scale = math.sqrt(self.ei / (self.mass * self.length**4))  # rad/s

    def spin(self, t):
        """Hub speed Omega(t) [rad/s]."""
        return self.omega0 + self.alpha * np.asarray(t, dtype=float)

    def revolution_times(self, n: int) -> tuple[float, float]:
        """Start and end [s] of revolution n (angle from 2 pi (n - 1) to 2 pi n)."""
        def at(angle):  # omega0 t + alpha t^2 / 2 = angle
            if self.alpha == 0:
                return angle / self.omega0
            return (-self.omega0 + math.sqrt(self.omega0**2 + 2 * self.alpha * angle)) / self.alpha
        return at(2 * math.pi * (n - 1)), at(2 * math.pi * n)


# ----------------------------------------------------------------------------- references
def euler_bernoulli(blade: Blade) -> np.ndarray:
    """Non-rotating flap frequencies omega_i0 [rad/s] of modes 1, 2."""
    return np.array(ROOTS) ** 2 * blade.scale


def southwell(blade: Blade, spin) -> np.ndarray:
    """(2, n) flap frequencies [Hz] by Southwell's formula at hub speeds `spin` [rad/s]."""
    w0 = euler_bernoulli(blade)
    spin = np.atleast_1d(spin)
    return np.sqrt(w0[:, None] ** 2 + np.array(SOUTHWELL)[:, None] * spin[None] ** 2) / (2 * math.pi)


def rotating_cantilever(blade: Blade, spin, count: int = 2, elements: int = 50) -> np.ndarray:
    """(count, n) exact flap frequencies [Hz] of the uniform rotating cantilever (linear
    Euler-Bernoulli with the centrifugal tension, no hub offset) by cubic Hermite elements."""
    L, ei, m = blade.length, blade.ei, blade.mass
    h = L / elements
    gx, gw = np.polynomial.legendre.leggauss(4)
    xi, gw = 0.5 * (gx + 1.0), 0.5 * gw * h
    # Hermite shape functions on [0, h] with nodal (w, w') and their x-derivatives
    n = np.stack([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, h * (xi**3 - xi**2)])
    dn = np.stack([-6 * xi + 6 * xi**2, h * (1 - 4 * xi + 3 * xi**2), 6 * xi - 6 * xi**2, h * (3 * xi**2 - 2 * xi)]) / h
    ddn = np.stack([-6 + 12 * xi, h * (-4 + 6 * xi), 6 - 12 * xi, h * (6 * xi - 2)]) / h**2
    ke = ei * np.einsum("iq,jq,q->ij", ddn, ddn, gw)
    me = m * np.einsum("iq,jq,q->ij", n, n, gw)
    size = 2 * (elements + 1)
    K, M, G = (np.zeros((size, size)) for _ in range(3))
    for e in range(elements):
        x = e * h + xi * h
        tension = 0.5 * m * (L**2 - x**2)  # per unit Omega^2
        ge = np.einsum("iq,jq,q->ij", dn, dn, gw * tension)
        sl = slice(2 * e, 2 * e + 4)
        K[sl, sl] += ke
        M[sl, sl] += me
        G[sl, sl] += ge
    free = slice(2, size)  # clamped: w = w' = 0 at x = 0
    K, M, G = K[free, free], M[free, free], G[free, free]
    out = []
    for w in np.atleast_1d(spin):
        values = eigh(K + w * w * G, M, eigvals_only=True, subset_by_index=[0, count - 1])
        out.append(np.sqrt(values) / (2 * math.pi))
    return np.array(out).T


def rotating_elastica(blade: Blade, spin: float, guess=None):
    """Quasi-static planar extensible elastica of the blade in the frame rotating at `spin`
    [rad/s]: loads per reference length (m spin^2 x(s), -m g); clamped horizontally at the
    hub, free at the tip. Returns tip (x, z) [m] and the shooting unknowns (n_x(0), m(0))."""
    L, ei, ea, m, g = blade.length, blade.ei, blade.ea, blade.mass, blade.g

    def rhs(s, y):
        x, _z, th, nx, nz, mo = y
        c, sn = math.cos(th), math.sin(th)
        stretch = 1.0 + (nx * c + nz * sn) / ea
        rx, rz = stretch * c, stretch * sn
        return [rx, rz, mo / ei, -m * spin**2 * x, m * g, -(rx * nz - rz * nx)]

    def shoot(p):
        return solve_ivp(rhs, (0.0, L), [0.0, 0.0, 0.0, p[0], -m * g * L, p[1]], method="DOP853",
                         rtol=1e-11, atol=1e-14).y[:, -1]

    if guess is None:
        guess = [0.5 * m * spin**2 * L**2, -0.5 * m * g * L**2]
    # unknowns and residuals in units of the weight W = m g L and its moment W L
    scale = np.array([m * g * L, m * g * L * L])
    sol = root(lambda p: shoot(p * scale)[[3, 5]] / scale, np.asarray(guess) / scale, method="hybr",
               options={"xtol": 1e-12})
    y = shoot(sol.x * scale)
    if np.abs(y[[3, 5]] / scale).max() > 1e-9:
        raise RuntimeError(f"rotating elastica at {spin} rad/s: {sol.message}")
    return y[0], y[1], sol.x * scale


def quasi_static_tip(blade: Blade, times) -> np.ndarray:
    """Tip z [m] of the quasi-static rotating elastica at Omega(t), t on a 0.05 s grid, cubic
    spline in between (continuation in the speed)."""
    times = np.asarray(times, dtype=float)
    grid = np.arange(0.0, times.max() + 0.0500001, 0.05)
    z, guess = [], None
    for t in grid:
        _, zt, guess = rotating_elastica(blade, float(blade.spin(t)), guess)
        z.append(zt)
    return CubicSpline(grid, z)(times)


# ----------------------------------------------------------------------------- the run
class TipRecord:
    """The tip's global position at every accepted step (an on_step callback)."""

    def __init__(self, model) -> None:
        rod = model.rods[0]
        ref = rod.centerline.evaluate([rod.length])
        self._tip = (model.mesh.node_dofs(0, rod.node_count - 1)[:3], ref.positions[0], ref.frames[0])
        self.record: list[tuple[float, np.ndarray]] = []

    def tip(self, q: np.ndarray) -> np.ndarray:
        dofs, r0, t0 = self._tip
        return r0 + t0.T @ q[dofs]

    def __call__(self, state, info) -> None:
        self.record.append((state.t, self.tip(state.q)))


def run(scene_path=SCENE, duration: float | None = None):
    """Run the scene (optionally shortened); returns (scene, trajectory, tip record, wall [s])."""
    from dataclasses import replace

    scene = load_scene(scene_path)
    settings = scene.analysis.settings
    if duration is not None:
        settings = replace(settings, duration=duration)
    tips = TipRecord(scene.model)
    wall = time.perf_counter()
    traj = solve_dynamic(scene.model, settings, on_step=tips)
    tips.record.insert(0, (0.0, tips.tip(traj.q[0])))
    return scene, traj, tips, time.perf_counter() - wall


def step_signal(solver: TipRecord, fs: float = FS):
    """The tip z of every accepted step, resampled at fs: (t, z)."""
    t = np.array([r[0] for r in solver.record])
    z = np.array([r[1][2] for r in solver.record])
    keep = np.concatenate([[True], np.diff(t) > 1e-12])
    grid = np.arange(0.0, t[-1] + 0.5 / fs, 1.0 / fs)
    return grid, CubicSpline(t[keep], z[keep])(grid)


# ----------------------------------------------------------------------------- frequencies
def band_phase(t, x, band, fs: float = FS):
    """Unwrapped phase [rad] and envelope of x band-passed to `band` [Hz] (zero phase)."""
    sos = signal.butter(4, band, btype="bandpass", fs=fs, output="sos")
    y = signal.sosfiltfilt(sos, x, padtype="odd", padlen=min(len(x) - 1, int(1.5 * fs)))
    analytic = signal.hilbert(y)
    return np.unwrap(np.angle(analytic)), np.abs(analytic)


def hilbert_frequencies(t, x, band, centers, window: float = WINDOW) -> np.ndarray:
    """Mean frequency [Hz] in windows [c - w/2, c + w/2]: the phase advance / (2 pi w)."""
    phase, _ = band_phase(t, x, band)
    out = []
    for c in centers:
        a, b = np.searchsorted(t, [c - 0.5 * window, c + 0.5 * window])
        b = min(b, len(t) - 1)
        out.append((phase[b] - phase[a]) / (t[b] - t[a]) / (2 * math.pi))
    return np.array(out)


def stft_ridge(t, x, band, centers, window: float, fs: float = FS) -> np.ndarray:
    """Short-time Fourier ridge [Hz]: the peak within `band` of the Hann-windowed spectrum of
    x band-passed to `band` (so that the 20 times stronger mode 1 does not leak into the
    band of mode 2), segments of length `window` centred at each time, refined by the
    parabola through the log-magnitudes of the peak bin and its neighbours."""
    sos = signal.butter(4, band, btype="bandpass", fs=fs, output="sos")
    y = signal.sosfiltfilt(sos, x, padtype="odd", padlen=min(len(x) - 1, int(1.5 * fs)))
    n = round(window * fs)
    nfft = 1 << 16
    freqs = np.fft.rfftfreq(nfft, 1.0 / fs)
    idx = np.flatnonzero((freqs >= band[0]) & (freqs <= band[1]))
    out = []
    for c in centers:
        a = round((c - 0.5 * window) * fs)
        a = min(max(a, 0), len(y) - n)
        seg = y[a:a + n] - y[a:a + n].mean()
        spec = np.abs(np.fft.rfft(seg * np.hanning(n), nfft))
        k = idx[1:-1][np.argmax(spec[idx[1:-1]])]
        y0, y1, y2 = np.log(spec[k - 1:k + 2])
        shift = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
        out.append(freqs[k] + shift * (freqs[1] - freqs[0]))
    return np.array(out)


def window_mean(fn, centers, window: float = WINDOW) -> np.ndarray:
    """(2, n) mean over each window [c - w/2, c + w/2] of a reference fn(times) -> (2, m): what
    the phase advance over the window measures."""
    return np.array([fn(np.linspace(c - 0.5 * window, c + 0.5 * window, 51)).mean(axis=1) for c in centers]).T


def flap_share(model, modes: np.ndarray) -> np.ndarray:
    """Share of each mass-normalized mode's kinetic energy in vertical (z) translation of the
    centerline: phi_z^T M phi_z, phi_z the mode with only the w and w' unknowns kept (the
    reference frames are global here: the blade lies along x with its thickness along z)."""
    mesh = model.mesh
    mass = BlockMatrix(element_mass(mesh), mesh.element_dofs, mesh.dof_count).tocsr()
    keep = np.zeros(mesh.dof_count, dtype=bool)
    keep[2::7] = True  # w
    keep[5::7] = True  # w'
    phi_z = np.where(keep[:, None], modes, 0.0)
    return np.einsum("ik,ik->k", phi_z, mass @ phi_z)


def flap_frequencies(model, q, t, count: int = 10) -> np.ndarray:
    """The two lowest flap frequencies [Hz] of natural_frequencies about state q at time t: the
    modes with more than half their kinetic energy in vertical motion."""
    freq, modes = natural_frequencies(model, q, count=count, time=t)
    flap = freq[flap_share(model, modes) > 0.5]
    return flap[:2]


def modal_windows(model, traj, centers, half: float = MODAL_HALF_WINDOW):
    """Mean and standard deviation over the frames within +-half of each center of the two
    lowest flap frequencies about the simulated states."""
    means, stds = [], []
    for c in centers:
        frames = np.flatnonzero(np.abs(traj.time - c) <= half + 1e-9)
        f = np.array([flap_frequencies(model, traj.q[i], traj.time[i]) for i in frames])
        means.append(f.mean(axis=0))
        stds.append(f.std(axis=0))
    return np.array(means).T, np.array(stds).T


# ----------------------------------------------------------------------------- outputs
def write_csv(path: Path, header, rows, digits: int = 9) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for row in rows:
            w.writerow([f"{v:.{digits}g}" if isinstance(v, (float, np.floating)) else v for v in row])


def plots(out: Path, tip_t, tip_z, qs_z, shapes, blade, freq_table, sig_t, sig_x) -> list[str]:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: figures skipped", file=sys.stderr)
        return []
    written = []

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True, height_ratios=[3, 1.4])
    ax.plot(tip_t, 100 * tip_z, lw=1.0, label="ropekit, tip z (node 21)")
    ax.plot(tip_t, 100 * qs_z, "k--", lw=0.8, label="quasi-static rotating elastica at $\\Omega(t)$")
    ax.set_ylabel("tip vertical displacement [cm]")
    ax.set_title("Spin-up, $\\Omega = 2\\pi t$ (Duan, Li & Pai 2013, Fig. 7b)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    ax2.plot(sig_t, 1000 * sig_x, lw=0.6)
    ax2.set_ylabel("z - quasi-static [mm]")
    ax2.set_xlabel("time [s]")
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "rotor_spinup_tip.png", dpi=130)
    plt.close(fig)
    written.append("rotor_spinup_tip.png")

    fig = plt.figure(figsize=(14, 6.4))
    for k, n in enumerate(REVOLUTIONS):
        ax = fig.add_subplot(2, 4, k + 1, projection="3d")
        side = fig.add_subplot(2, 4, k + 5)
        frames = shapes[n]
        pick = np.linspace(0, len(frames) - 1, min(12, len(frames))).round().astype(int)
        for j in pick:
            t, pos = frames[j]
            color = plt.cm.viridis(j / max(len(frames) - 1, 1))
            ax.plot(pos[:, 0], pos[:, 1], pos[:, 2], lw=0.9, color=color)
            ax.plot(pos[-1:, 0], pos[-1:, 1], pos[-1:, 2], "k.", ms=2)
        for j, (t, pos) in enumerate(frames):
            side.plot(np.hypot(pos[:, 0], pos[:, 1]), 100 * pos[:, 2], lw=0.6,
                      color=plt.cm.viridis(j / max(len(frames) - 1, 1)))
        t0, t1 = frames[0][0], frames[-1][0]
        ax.set_title(f"revolution {n}: t = {t0:.2f}-{t1:.2f} s", fontsize=9)
        ax.set_xlim(-0.5, 0.5)
        ax.set_ylim(-0.5, 0.5)
        ax.set_zlim(-0.15, 0.05)
        ax.set_box_aspect((1, 1, 0.4))  # z drawn 2x
        ax.tick_params(labelsize=6)
        ax.view_init(elev=18, azim=-60)
        side.set_xlim(0, 0.5)
        side.set_ylim(-13.5, 0.5)
        side.set_xlabel("distance from the axis [m]", fontsize=8)
        side.set_ylabel("z [cm]", fontsize=8)
        side.tick_params(labelsize=7)
        side.grid(alpha=0.3)
        side.set_title(f"all {len(frames)} frames (side view)", fontsize=8)
    fig.suptitle("Deformed blade during revolutions 1, 2, 4 and 8 (cf. Fig. 7c-f); 3D views with z drawn 2x; "
                 "colour: time within the revolution", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "rotor_spinup_shapes.png", dpi=100)
    plt.close(fig)
    written.append("rotor_spinup_shapes.png")

    fine = np.linspace(0, 4, 201)
    sw = southwell(blade, blade.spin(fine))
    ex = rotating_cantilever(blade, blade.spin(fine))
    f = freq_table
    fig, axes = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for mode, ax in zip((1, 0), axes):  # mode 2 on top, as in the paper
        ax.plot(fine, sw[mode], "k--", lw=0.9, label="Southwell $\\omega_0^2 + K\\Omega^2$")
        ax.plot(fine, ex[mode], "k:", lw=1.2, label="exact rotating cantilever")
        ax.plot(f["t"], f[f"f{mode + 1}_hilbert"], "o", ms=4, label="measured: band-pass + Hilbert")
        ax.plot(f["t"], f[f"f{mode + 1}_stft"], "x", ms=4, label="measured: STFT ridge")
        ax.errorbar(f["t"], f[f"f{mode + 1}_modal"], yerr=f[f"f{mode + 1}_modal_std"], fmt="s", ms=3,
                    mfc="none", capsize=2,
                    label="natural_frequencies about the states (mean $\\pm$ sd over the window)")
        ax.set_ylabel(f"flap mode {mode + 1} [Hz]")
        ax.grid(alpha=0.3)
    axes[0].set_title("Time-varying flap frequencies of the tip signal (cf. Fig. 8)")
    axes[1].legend(fontsize=7, loc="upper left")
    axes[1].set_xlabel("time [s]  (hub speed = t rev/s)")
    fig.tight_layout()
    fig.savefig(out / "rotor_spinup_frequencies.png", dpi=130)
    plt.close(fig)
    written.append("rotor_spinup_frequencies.png")
    return written


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", default=str(SCENE))
    parser.add_argument("--out", default=str(OUT))
    args = parser.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)

    scene, traj, solver, wall = run(args.scene)
    model = scene.model
    blade = Blade(model)
    settings = scene.analysis.settings
    steps = traj.steps
    iterations = np.array([s["iterations"] for s in steps])
    dts = np.array([s["dt"] for s in steps])
    print(f"ran {settings.duration} s: {len(steps)} steps ({traj.failed_steps} failed and retried), "
          f"mean {iterations.mean():.2f} Newton iterations, wall {wall:.1f} s")

    # tip history at the frames (Fig. 7b), with the quasi-static reference
    tip = np.array([traj.sample("blade", [blade.length], frame=i).positions[0] for i in range(len(traj))])
    qs = quasi_static_tip(blade, traj.time)
    write_csv(out / "rotor_spinup_tip.csv",
              ["time_s", "spin_rad_s", "tip_x_m", "tip_y_m", "tip_z_m", "quasi_static_tip_z_m"],
              [(t, float(blade.spin(t)), *p, z) for t, p, z in zip(traj.time, tip, qs)])

    # shapes during revolutions 1, 2, 4, 8 (Figs. 7c-f)
    shapes, rows = {}, []
    for n in REVOLUTIONS:
        t0, t1 = blade.revolution_times(n)
        frames = np.flatnonzero((traj.time >= t0 - 1e-9) & (traj.time <= t1 + 1e-9))
        shapes[n] = [(traj.time[i], traj.sample("blade", frame=i).positions) for i in frames]
        for t, pos in shapes[n]:
            for j, p in enumerate(pos):
                rows.append((n, t, j + 1, *p))
    write_csv(out / "rotor_spinup_shapes.csv", ["revolution", "time_s", "node", "x_m", "y_m", "z_m"], rows, digits=6)

    # the tip signal at every step, less the quasi-static trend
    sig_t, sig_z = step_signal(solver)
    sig_x = sig_z - quasi_static_tip(blade, sig_t)
    centers = np.arange(0.5, settings.duration - 0.499, 0.25)
    f_hil = [hilbert_frequencies(sig_t, sig_x, BANDS[k], centers) for k in range(2)]
    f_stft = [stft_ridge(sig_t, sig_x, BANDS[0], centers, 1.0), stft_ridge(sig_t, sig_x, BANDS[1], centers, 0.5)]
    f_sw = window_mean(lambda t: southwell(blade, blade.spin(t)), centers)
    f_ex = window_mean(lambda t: rotating_cantilever(blade, blade.spin(t)), centers)
    wall_modal = time.perf_counter()
    f_mod, f_mod_sd = modal_windows(model, traj, centers)
    wall_modal = time.perf_counter() - wall_modal
    _, amp1 = band_phase(sig_t, sig_x, BANDS[0])
    _, amp2 = band_phase(sig_t, sig_x, BANDS[1])

    table = {"t": centers, "spin_hz": blade.spin(centers) / (2 * math.pi), "window_s": np.full(len(centers), WINDOW)}
    for k in range(2):
        m = k + 1
        table.update({f"f{m}_hilbert": f_hil[k], f"f{m}_stft": f_stft[k], f"f{m}_southwell": f_sw[k],
                      f"f{m}_exact": f_ex[k], f"f{m}_modal": f_mod[k], f"f{m}_modal_std": f_mod_sd[k]})
    keys = list(table)
    write_csv(out / "rotor_spinup_frequencies.csv", keys, zip(*(table[k] for k in keys)))

    # natural_frequencies about clean spinning states (straight blade, centrifugal stretch only)
    clean = {f"{t:g}": list(map(float, flap_frequencies(model, spinning_state(model, blade, t), t)))
             for t in (0.0, 1.0, 2.0, 3.0, 4.0)}

    above = centers - 0.5 * WINDOW >= 1.0 - 1e-9  # the whole window above 1 rev/s
    err = {}
    for k in range(2):
        m = k + 1
        for ref in ("southwell", "exact"):
            for how in ("hilbert", "stft", "modal"):
                e = table[f"f{m}_{how}"][above] / table[f"f{m}_{ref}"][above] - 1.0
                err[f"f{m}_{how}_vs_{ref}"] = {"max_abs": float(np.abs(e).max()), "mean": float(e.mean())}

    hub_angle = blade.omega0 * traj.time + 0.5 * blade.alpha * traj.time**2
    last0, last1 = blade.revolution_times(8)
    in_last = (traj.time >= last0) & (traj.time <= last1)
    inside = (sig_t > 0.3) & (sig_t < settings.duration - 0.3)
    summary = {
        "scene": os.path.relpath(args.scene, ROOT),
        "machine": {"python": platform.python_version(), "processor": platform.machine(), "cpus": os.cpu_count()},
        "duration_s": settings.duration,
        "wall_seconds": wall,
        "steps": len(steps),
        "failed_steps": traj.failed_steps,
        "newton_iterations_mean": float(iterations.mean()),
        "newton_iterations_total": int(iterations.sum()),
        "dt_mean_s": float(dts.mean()),
        "dt_min_s": float(dts.min()),
        "dt_max_s": float(dts.max()),
        "tip_z_initial_m": float(tip[0, 2]),
        "tip_z_final_m": float(tip[-1, 2]),
        "tip_z_mean_revolution_8_m": float(tip[in_last, 2].mean()),
        "quasi_static_tip_z_mean_revolution_8_m": float(qs[in_last].mean()),
        "tip_z_minus_quasi_static_max_abs_m": float(np.abs(tip[:, 2] - qs).max()),
        "tip_angle_lag_max_deg": float(np.degrees(np.abs(np.angle(np.exp(1j * (np.arctan2(tip[:, 1], tip[:, 0])
                                                                                - hub_angle))))).max()),
        "flap1_amplitude_mean_m": float(amp1[inside].mean()),
        "flap2_amplitude_mean_m": float(amp2[inside].mean()),
        "euler_bernoulli_hz": list(map(float, euler_bernoulli(blade) / (2 * math.pi))),
        "natural_frequencies_clean_spinning_state_hz": clean,
        "southwell_at_clean_states_hz": {k: list(map(float, southwell(blade, blade.spin(float(k)))[:, 0]))
                                         for k in clean},
        "exact_at_clean_states_hz": {k: list(map(float, rotating_cantilever(blade, blade.spin(float(k)))[:, 0]))
                                     for k in clean},
        "frequency_errors_spin_above_1hz": err,
        "modal_wall_seconds": wall_modal,
    }
    summary["figures"] = plots(out, traj.time, tip[:, 2], qs, shapes, blade, table, sig_t, sig_x)
    with open(out / "rotor_spinup_summary.json", "w") as fh:
        json.dump(summary, fh, indent=2)

    print(f"tip z: {100 * tip[0, 2]:.2f} cm at t = 0 -> {100 * tip[-1, 2]:.2f} cm at t = {traj.time[-1]:.2f} s; "
          f"mean over revolution 8: {100 * tip[in_last, 2].mean():.2f} cm "
          f"(quasi-static {100 * qs[in_last].mean():.2f} cm)")
    print(f"{'t':>6}{'spin':>6} | {'f1 Hil':>7}{'STFT':>7}{'modal':>7}{'Sthw':>7}{'exact':>7}{'err':>7} |"
          f" {'f2 Hil':>7}{'STFT':>7}{'modal':>7}{'Sthw':>7}{'exact':>7}{'err':>7}")
    for i, c in enumerate(centers):
        row = f"{c:6.3f}{table['spin_hz'][i]:6.2f} |"
        for m in (1, 2):
            row += "".join(f"{table[f'f{m}_{k}'][i]:7.3f}" for k in ("hilbert", "stft", "modal", "southwell", "exact"))
            row += f"{table[f'f{m}_hilbert'][i] / table[f'f{m}_southwell'][i] - 1:+7.1%} |"
        print(row)
    print(json.dumps(err, indent=1))
    print(f"wrote {out}")


def spinning_state(model, blade: Blade, t: float) -> np.ndarray:
    """q of the straight blade turned rigidly to the hub angle at time t and stretched by the
    centrifugal tension N = m Omega^2 (L^2 - x^2) / 2 (no gravity sag), the state Southwell's
    formula linearizes about. u(x) = m Omega^2 (L^2 x - x^3 / 3) / (2 EA) is cubic, so the
    cubic Hermite axial interpolation holds it exactly: d = Q (x + u) e1 - x e1, d' = Q (1 +
    u') e1 - e1, and the section turns with the hub (roll unchanged)."""
    rod = model.rods[0]
    mesh = model.mesh
    x = rod.node_s
    w = float(blade.spin(t))
    angle = blade.omega0 * t + 0.5 * blade.alpha * t * t
    c, s = math.cos(angle), math.sin(angle)
    k = blade.mass * w * w / (2 * blade.ea)
    u, up = k * (blade.length**2 * x - x**3 / 3), k * (blade.length**2 - x**2)
    q = np.zeros(mesh.dof_count)
    for j in range(rod.node_count):
        dofs = mesh.node_dofs(0, j)
        q[dofs[0:3]] = [c * (x[j] + u[j]) - x[j], s * (x[j] + u[j]), 0.0]
        q[dofs[3:6]] = [c * (1 + up[j]) - 1, s * (1 + up[j]), 0.0]
    return q


if __name__ == "__main__":
    main()

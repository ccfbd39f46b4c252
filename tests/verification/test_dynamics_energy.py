"""Energy behaviour of the undamped integrators: exact conservation by Newmark on a linear
problem, bounded drift of Newmark and generalized-alpha on a large-motion swinging rope."""

from __future__ import annotations

import numpy as np
import pytest
from dynamics_models import (
    EI,
    LENGTH,
    MASS_PER_LENGTH,
    ROPE_LENGTH,
    ROPE_MATERIAL,
    ROPE_SECTION,
    G,
    cantilever,
    pendulum_rope,
)

import ropekit as rk


def _total(trajectory) -> np.ndarray:
    s = trajectory.series
    return s["energy/kinetic"] + s["energy/strain"] + s["energy/gravity"]


def test_newmark_conserves_energy_of_a_linear_problem():
    """The steel cantilever (12 elements) released from straight under gravity oscillates about
    its sag (5.5 mm = 0.0055 L, a linear problem); 1,000 undamped Newmark steps of 0.2 ms,
    adaptive=False, every step an output frame (fps = 5000).

    SOURCE: closed form property of the average-acceleration rule: for M q'' + K q = f with
    constant f a step gives q1 - q0 = dt v_mid and M (v1 - v0) = dt (f - K q_mid) (mid: the
    average of the two ends), so the change of 1/2 v.M v, dt v_mid.(f - K q_mid), cancels the
    change of 1/2 q.K q - f.q exactly (Hughes, The Finite Element Method, 2000, chapter 9).
    Gravity is a dead load, so kinetic + strain + gravity must stay constant.
    TOLERANCE: 1e-8 of the largest kinetic energy of the run. The deviations allowed for are
    the geometric nonlinearity at 0.0055 L (the quartic part of the strain energy is ~3e-5 of
    the quadratic, and Newmark's energy error on it is a small fraction of that per step) and
    the Newton tolerance (1e-8 of the force scale per step).
    """
    model = cantilever(12, gravity=(0.0, 0.0, -G))
    dt, steps = 2e-4, 1000
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=steps * dt, dt=dt, fps=1.0 / dt, adaptive=False))
    assert len(traj.time) == steps + 1 and len(traj.steps) == steps
    total = _total(traj)
    scale = traj.series["energy/kinetic"].max()
    drift = np.abs(total - total[0]).max() / scale
    sag = MASS_PER_LENGTH * G * LENGTH**4 / (8.0 * EI)
    print(f"\nlinear cantilever, Newmark, {steps} steps: max |E - E0| / max KE = {drift:.2e} "
          f"(max KE {scale:.3e} J, static sag {sag * 1e3:.2f} mm)")
    assert scale > 0.0
    assert drift < 1e-8


def _swing(settings: rk.DynamicSettings):
    """Energy drift of the swinging rope relative to m g L / 2, and the trajectory."""
    traj = rk.solve_dynamic(pendulum_rope(10), settings)
    released = ROPE_MATERIAL.density * ROPE_SECTION.area * ROPE_LENGTH * G * ROPE_LENGTH / 2.0
    drift = (_total(traj) - _total(traj)[0]) / released
    dts = [s["dt"] for s in traj.steps]
    half = len(drift) // 2
    label = settings.integrator + (f", rho_inf = {settings.rho_inf}" if settings.integrator != "newmark" else "")
    print(f"\nswinging rope, {label}, {len(traj.steps)} steps, dt in [{min(dts):.2e}, {max(dts):.2e}] s: "
          f"energy drift / (m g L / 2): max {np.abs(drift).max():.2e}, final {drift[-1]:+.2e} "
          f"(first half max {np.abs(drift[:half]).max():.2e}, second half {np.abs(drift[half:]).max():.2e})")
    # the swing is large: the kinetic energy at the bottom reaches (nearly) m g L / 2
    assert traj.series["energy/kinetic"].max() > 0.9 * released
    return drift, traj


@pytest.mark.parametrize("integrator, rho_inf", [("newmark", 1.0), ("generalized_alpha", 0.5)])
def test_energy_stays_bounded_on_a_swinging_rope(integrator, rho_inf):
    """A soft rope (1 m, 10 mm, E = 1e8 Pa, 1000 kg/m^3; 10 elements) pinned at one end and
    released horizontally swings down and back for 3 s (about one and a half swings): the motion
    is large (the tip travels 2 m) and nonlinear (the rope bends, whips and stretches). Undamped
    Newmark, and generalized-alpha with rho_inf = 0.5, with constant steps of 1/120 s (4 per frame
    at 30 fps; adaptive=False. Newmark's Newton solve fails once, at 0.98 s, and the run goes on
    at 1/240 s: without adaptivity a cut step is never grown back).

    SOURCE: conservation of energy of the continuum (no damping, the pin does no work): kinetic +
    strain + gravity is constant. Newmark conserves it exactly only for linear problems and
    generalized-alpha only dissipates there (Chung & Hulbert 1993); on nonlinear problems neither
    has a bound in theory (Simo & Tarnow 1992; Erlicher, Bonaventura & Bursi 2002), so the drift
    is reported and guarded.
    TOLERANCE: the largest |E(t) - E(0)| at the output frames below 1% of m g L / 2, the
    potential energy the swing releases (measured: Newmark 0.09%, with no growth from the first
    half of the run to the second; generalized-alpha 0.10%).
    """
    drift, _ = _swing(rk.DynamicSettings(duration=3.0, fps=30, dt=1.0 / 120.0, adaptive=False,
                                         integrator=integrator, rho_inf=rho_inf))
    assert np.abs(drift).max() < 1e-2


@pytest.mark.parametrize("integrator, rho_inf", [("newmark", 1.0), ("generalized_alpha", 0.5)])
def test_energy_stays_bounded_on_a_swinging_rope_with_default_steps(integrator, rho_inf):
    """The swinging rope of the previous test with the default adaptive steps (dt up to one frame,
    1/30 s): what a user gets without tuning.

    SOURCE: conservation of energy, as in the previous test.
    TOLERANCE: the same bound, 1% of m g L / 2.
    """
    drift, _ = _swing(rk.DynamicSettings(duration=3.0, fps=30, integrator=integrator, rho_inf=rho_inf))
    assert np.abs(drift).max() < 1e-2

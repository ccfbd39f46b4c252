"""Capstan: a rope sliding over a fixed cylinder with friction (ropekit/contact.py).

A rope wrapped by an angle theta over a cylinder is pulled at one end, slowly and steadily,
while a dead load T_hold holds back its other end; the rope slides over the cylinder, so
friction acts at its full Coulomb value everywhere along the wrap. The pulling force is then the
largest load the wrap can hold against T_hold (the Euler-Eytelwein limit): measured on the
sliding rope it is the same equation as the threshold of slipping, without having to find that
threshold by bisection.
"""

from __future__ import annotations

import numpy as np
import pytest

import ropekit as rk
from ropekit.model.colliders import ContactSettings, MeshCollider

CYLINDER = 0.1  # [m] radius, axis along y
RADIUS = 0.001  # [m] of the rope
TAIL = 0.12  # [m] of straight rope on either side of the wrap
RAMP = 0.04  # [m] over which the reference curvature eases from 0 to 1 / rho
ELEMENT = 0.02  # [m] element length
ROPE = rk.Material.from_moduli(2e8, poisson_ratio=0.4, density=1000.0)
T_HOLD = 2.0  # [N]
HOLD, EASE, DURATION = 0.02, 0.05, 0.25  # [s] still, then easing into the pull, the whole run
SPEED = 0.2  # [m/s] of the pulled end


def _cylinder(sections: int = 512, width: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """An open cylinder about the y axis: one row of `sections` quads (the facets reach
    R (1 - cos(pi / sections)) = 1.9 um inside it, a fifth of the barrier's reach)."""
    a = 2.0 * np.pi * np.arange(sections) / sections
    ring = np.stack([CYLINDER * np.sin(a), np.zeros(sections), CYLINDER * np.cos(a)], axis=1)
    vertices = np.vstack([ring + [0.0, -width / 2, 0.0], ring + [0.0, width / 2, 0.0]])
    i = np.arange(sections)
    j = (i + 1) % sections
    faces = np.concatenate([np.stack([i, j, i + sections], 1), np.stack([j, j + sections, i + sections], 1)])
    return vertices, faces


def _wrapped_centerline(theta: float, rho: float) -> tuple[rk.Curve, np.ndarray]:
    """The rope's reference: straight, then wrapped at radius rho about the cylinder's axis over
    the top, then straight, in the x-z plane, with the curvature eased linearly from 0 to 1 / rho
    over RAMP at both ends of the wrap. Returns the curve and the unit tangent of its end.

    The ease matters: the total-Lagrangian element carries its reference curve with the material
    (positions are R(s) plus an interpolated displacement, Eq. 3), so a jump of the reference
    curvature becomes a kink that slides along with the rope; dragged over the cylinder it lifts
    the rope off and adds drag (measured: +18% on the tension ratio at mu = 0.3, theta = pi)."""
    k0 = 1.0 / rho
    arc = theta / (2.0 * k0) - RAMP / 2.0  # half the length at full curvature
    s = np.linspace(0.0, arc + RAMP + TAIL, 4001)  # from the top to the right-hand end
    k = k0 * np.clip((arc + RAMP - s) / RAMP, 0.0, 1.0)
    ds = np.diff(s)
    psi = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * ds)])  # turned about +y
    tangent = np.stack([np.cos(psi), np.zeros_like(psi), -np.sin(psi)], axis=1)
    steps = np.cumsum(0.5 * (tangent[1:] + tangent[:-1]) * ds[:, None], axis=0)
    right = np.array([0.0, 0.0, rho]) + np.concatenate([np.zeros((1, 3)), steps])[::10]
    points = np.vstack([right[:0:-1] * [-1.0, 1.0, 1.0], right])  # the left half mirrors the right
    return rk.Curve(points=points, up=[0.0, 1.0, 0.0]), tangent[-1]


def _pull(start: np.ndarray, direction: np.ndarray) -> rk.Keyframes:
    """The pulled end: still until HOLD, then easing over EASE into SPEED along `direction`
    (keys past DURATION, so the spline's end conditions stay outside the run)."""
    t = np.concatenate([[0.0], np.linspace(HOLD, DURATION + 0.05, 41)])
    u = np.clip(t - HOLD, 0.0, None)
    distance = SPEED * np.where(u < EASE, u ** 2 / (2.0 * EASE), u - EASE / 2.0)
    return rk.Keyframes(times=t, positions=start + distance[:, None] * direction, interpolation="smooth")


def _tension_ratio(mu: float, theta: float):
    """T_load / T_hold of the two legs at the start and on every frame of the steady slide,
    and the trajectory."""
    vertices, faces = _cylinder()
    settings = ContactSettings(segments=4, slip_speed=1e-4)
    dhat = rk.Model([rk.Rod("probe", rk.Line([0, 0, 1], [1, 0, 1]), rk.circle(2 * RADIUS), ROPE, 2)],
                    colliders=[MeshCollider(vertices=vertices, faces=faces)], contact=settings).contact_system.dhat
    # the contact chords (a quarter element each) cut inside the wrap by their sagitta: start clear of it
    rho = CYLINDER + RADIUS + (ELEMENT / 4) ** 2 / (8 * CYLINDER) + 0.5 * dhat
    centerline, t1 = _wrapped_centerline(theta, rho)
    t0 = t1 * [1.0, 1.0, -1.0]  # the start's tangent, by the wrap's mirror symmetry
    rope = rk.Rod("rope", centerline, rk.circle(2 * RADIUS), ROPE, round(centerline.length / ELEMENT),
                  rest_shape="straight")
    end = centerline.evaluate(np.array([rope.length])).positions[0]
    model = rk.Model([rope], loads=[rk.PointForce("rope", "start", -T_HOLD * t0)],
                     constraints=[rk.Pin("rope", "end", motion=_pull(end, t1))],
                     colliders=[MeshCollider(vertices=vertices, faces=faces, friction=mu)],
                     contact=settings, damping=rk.Damping(beta=1e-5))
    traj = rk.solve_dynamic(model, rk.DynamicSettings(
        duration=DURATION, fps=100, integrator="generalized_alpha", rho_inf=0.0, start="static",
        # the start (frictionless equilibrium, where the barrier's distances round off at 1e-9 of
        # the loads) only sets where the pull begins: the ratio is measured once sliding
        static=rk.StaticSettings(residual_tolerance=1e-6)))
    legs = np.array([0.3 * TAIL, rope.length - 0.3 * TAIL])
    frames = np.concatenate([[0], np.flatnonzero(traj.time >= HOLD + EASE + 0.03)])
    tension = np.array([traj.sample("rope", legs, frame=f).forces[:, 0] for f in frames])
    ratio = tension[:, 1] / tension[:, 0]
    return ratio[0], ratio[1:], traj


@pytest.mark.parametrize("mu", [0.2, 0.5])
@pytest.mark.parametrize("theta", [np.pi / 2, np.pi], ids=["90deg", "180deg"])
def test_a_rope_sliding_over_a_capstan_needs_exp_mu_theta_times_the_load(mu, theta):
    """A rope (1 mm radius, E = 200 MPa) wrapped by theta over a fixed cylinder (radius 0.1 m,
    512 facets) of friction coefficient mu, one end held back by 2 N, the other pulled at
    0.2 m/s; the tension in both straight legs, while it slides.

    SOURCE: the capstan equation (Euler-Eytelwein): T_load / T_hold = exp(mu theta) for a
    flexible rope sliding over a fixed drum.
    Before the pull the rope starts from its frictionless static equilibrium (the static solver
    lays the straight-resting rope into the wrap), where the tension is the same in both legs:
    sliding the rope along the wrap changes no energy.
    TOLERANCE: 2% (the issue asks 5%) on every output frame of the steady slide. The rope's
    bending stiffness shifts the ratio by about EI / (T rho^2) <= 0.8%; measured: within 0.7%,
    below exp(mu theta). The start: 1e-3 (the facets and the barrier; measured 2e-4).
    """
    start, ratio, traj = _tension_ratio(mu, theta)
    expected = np.exp(mu * theta)
    print(f"\nmu = {mu}, theta = {np.degrees(theta):.0f} deg: T_load / T_hold {ratio.min():.4f}..{ratio.max():.4f} "
          f"over {len(ratio)} frames, exp(mu theta) = {expected:.4f} (at the start {start:.6f}); "
          f"{len(traj.steps)} steps, {traj.failed_steps} cut")
    assert abs(start - 1.0) <= 1e-3
    assert len(ratio) >= 10
    assert np.all(np.abs(ratio / expected - 1.0) <= 0.02)

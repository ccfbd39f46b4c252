"""Drivers: a clamp spun by a Spin follows the rigid rotation; keyframed supports reach every
keyframe exactly at its time."""

from __future__ import annotations

import numpy as np
import pytest
from dynamics_models import ROPE_MATERIAL, ROPE_SECTION, STEEL, consistent_state
from references import cantilever_triangular_load
from rigid_states import sample_frames, sample_positions, sample_strains
from scipy.spatial.transform import Rotation

import ropekit as rk
from ropekit.solvers.dynamic import DynamicSolver

SECTION = rk.circle(0.02)
LINE = rk.Line([0, 0, 0], [1.0, 0, 0], up=[0, 0, 1])
ALPHA = 4.0  # rad/s^2: angle(t) = ALPHA t^2 / 2, 8 rad (1.3 turns) after 2 s
DURATION = 2.0
STATIONS = np.linspace(0.0, 1.0, 21)
EI = STEEL.youngs_modulus * SECTION.i2
MASS = STEEL.density * SECTION.area
# dynamic bound of the elastic lag: a suddenly applied constant load makes an undamped linear
# structure oscillate about its static deflection, up to 2x per mode; summing the modes' absolute
# contributions adds 8.5% for the tip twist of a fixed-free shaft under a uniform torque
# (7 zeta(3) / (pi^3 / 4) = 1.085, modal series) and 0.8% for the tip deflection of a cantilever
# under a triangular load (1.008, from the modes of this 8-element mesh); rotation changes the
# bending stiffness by (omega / omega_1)^2 < 1%. So 2 x 1.085 = 2.17 < 2.2 bounds both.
DYNAMIC = 2.2


def _spin_model(axis, elements=8):
    rod = rk.Rod("shaft", LINE, SECTION, STEEL, elements)
    return rk.Model([rod], [rk.Clamp("shaft", "start", motion=rk.Spin(axis, omega0=0.0, alpha=ALPHA))])


def _rigid(axis, t):
    axis = np.asarray(axis, dtype=float)
    return Rotation.from_rotvec(axis / np.linalg.norm(axis) * 0.5 * ALPHA * t * t).as_matrix()


def _deviations(model, traj, axis):
    """Per frame: max |r - Q R| over the stations, max |frame - Q frame0| entry, the same at the
    clamp alone, and max |strain| (e, rho1, rho2, rho3) over the stations."""
    ref = LINE.evaluate(STATIONS)
    out = []
    for t, q in zip(traj.time, traj.q):
        Q = _rigid(axis, t)
        r = sample_positions(model, q, STATIONS)
        frames = sample_frames(model, q, STATIONS)
        out.append((np.linalg.norm(r - ref.positions @ Q.T, axis=1).max(),
                    np.abs(frames - ref.frames @ Q.T).max(),
                    np.abs(frames[0] - ref.frames[0] @ Q.T).max(),
                    *np.abs(sample_strains(model, q, STATIONS)).max(axis=0)))
    return np.array(out)


def _sweep(settings):
    axis = [0.0, 0.0, 1.0]
    model = _spin_model(axis)
    traj = rk.solve_dynamic(model, settings)
    return traj, _deviations(model, traj, axis)


@pytest.mark.parametrize("integrator", [{"integrator": "newmark"},
                                        {"integrator": "generalized_alpha", "rho_inf": 0.8}],
                         ids=["newmark", "generalized_alpha"])
def test_spin_about_a_normal_axis_is_a_rigid_sweep(integrator):
    """A stiff steel shaft (1 m, 20 mm, 8 elements, no gravity) clamped at x = 0 is spun up about
    the global z axis through the clamp from rest, angle ALPHA t^2 / 2 (8 rad = 1.3 turns in 2 s,
    8 rad/s at the end), with adaptive steps limited to dt_max = 5 ms (at most 0.04 rad of
    rotation and omega_1 dt = 0.46 per step; the next test runs the default limit of one frame),
    by Newmark and by generalized-alpha. (Generalized-alpha's balance at the alpha-point once took
    the forces at the weighted configuration: the chord between two turned shapes is shorter,
    and the axial strain came out 2.0e-4, 170 times the centrifugal 1.2e-6.)

    SOURCE: closed form: the rigid rotation r = Q(t) R, frames Q(t) (ix, iy, iz) for the clamp
    exactly (it is prescribed), and along the shaft up to its elastic lag. In the rotating frame
    the shaft carries the Euler load rho A ALPHA s (a step at t = 0), whose static response is the
    cantilever under a triangular load (references.cantilever_triangular_load: tip deflection
    11 q0 L^4 / (120 EI), tip slope q0 L^3 / (8 EI), clamp curvature q0 L^2 / (3 EI), q0 =
    rho A ALPHA L), and the centrifugal tension rho A omega^2 (L^2 - s^2) / 2, axial strain at
    most rho omega^2 L^2 / (2 E). The motion is planar: twist and out-of-plane bending vanish.
    TOLERANCE: the clamp frame within 1e-10 (round-off of the constraint solve); positions within
    DYNAMIC = 2.2 times the static tip lag (0.55 mm) and frames within 2.2 times the tip slope
    (see DYNAMIC: step response and modal sum); the in-plane curvature within 2.2 times the static
    clamp curvature, the axial strain within 2x its quasi-static centrifugal value plus 1e-8; the
    out-of-plane strains below 1e-9.
    """
    traj, dev = _sweep(rk.DynamicSettings(duration=DURATION, fps=10, dt_max=5e-3, **integrator))
    static = cantilever_triangular_load(MASS * ALPHA * LINE.length, LINE.length, EI)
    lag, slope, curvature = static["deflection"], static["slope"], static["curvature"]
    omega = ALPHA * traj.time
    centrifugal = STEEL.density * omega**2 / (2.0 * STEEL.youngs_modulus)
    print(f"\nspin about z, {integrator['integrator']}, {len(traj.steps)} steps: max |r - Q R| = {dev[:, 0].max():.3e} m "
          f"(static lag {lag:.3e}, ratio {dev[:, 0].max() / lag:.2f}); max frame deviation {dev[:, 1].max():.3e} "
          f"(static slope {slope:.3e}); clamp frame {dev[:, 2].max():.1e}; max |e| {dev[:, 3].max():.2e} "
          f"(centrifugal at the end {centrifugal[-1]:.2e}); max |rho3| {dev[:, 6].max():.3e} 1/m "
          f"(static {curvature:.3e}); max |rho1|, |rho2| {dev[:, 4:6].max():.1e}")
    assert np.all(traj.time == np.arange(len(traj.time)) / 10.0)
    assert dev[:, 2].max() < 1e-10
    assert dev[:, 0].max() <= DYNAMIC * lag
    assert dev[:, 1].max() <= DYNAMIC * slope
    assert np.all(dev[:, 3] <= 2.0 * centrifugal + 1e-8)
    assert dev[:, 6].max() <= DYNAMIC * curvature
    assert dev[:, 4:6].max() < 1e-9


def test_spin_about_a_normal_axis_with_default_steps():
    """The sweep of the previous test with the default adaptive steps (dt up to one frame).

    SOURCE: the closed-form rigid rotation, as in the previous test.
    TOLERANCE: positions within DYNAMIC = 2.2 times the static tip lag, as in the previous test.
    """
    traj, dev = _sweep(rk.DynamicSettings(duration=DURATION, fps=10))
    lag = cantilever_triangular_load(MASS * ALPHA * LINE.length, LINE.length, EI)["deflection"]
    print(f"\nspin about z, default steps, {len(traj.steps)} steps: max |r - Q R| = {dev[:, 0].max():.3e} m "
          f"(static lag {lag:.3e})")
    assert dev[:, 0].max() <= DYNAMIC * lag


def test_spin_about_the_rod_axis_is_a_rigid_roll():
    """The same shaft spun about its own axis (global x): it must roll rigidly, winding through
    1.3 turns (the held roll angle is unwrapped on the branch of the current state), with
    default adaptive steps.

    SOURCE: closed form: positions unchanged, frames Q(t) (ix, iy, iz) with Q the rotation by
    ALPHA t^2 / 2 about x; the torsional inertia rho (I2 + I3) under the angular acceleration
    gives a static twist rho ALPHA (L s - s^2 / 2) / G (tip rho ALPHA L^2 / (2 G), clamp twist
    rate rho ALPHA L / G; J = I2 + I3 for the circle).
    TOLERANCE: positions within 1e-9 m (no force acts off the axis: round-off); the clamp frame
    within 1e-10; the frames along the shaft within DYNAMIC = 2.2 times the static tip twist
    (see DYNAMIC), the twist rate within 2.2 times its static clamp value; stretch and bending
    below 1e-9.
    """
    axis = [1.0, 0.0, 0.0]
    model = _spin_model(axis)
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=DURATION, fps=10))
    dev = _deviations(model, traj, axis)
    g = STEEL.shear_modulus
    twist = STEEL.density * ALPHA / (2.0 * g)
    rate = STEEL.density * ALPHA / g
    print(f"\nspin about the rod axis, {len(traj.steps)} steps: max |r - R| = {dev[:, 0].max():.1e} m; "
          f"max frame deviation {dev[:, 1].max():.3e} (static tip twist {twist:.3e} rad, ratio "
          f"{dev[:, 1].max() / twist:.2f}); clamp frame {dev[:, 2].max():.1e}; max |rho1| {dev[:, 4].max():.3e} "
          f"(static {rate:.3e}); max |e|, |rho2|, |rho3| {max(dev[:, 3].max(), dev[:, 5:].max()):.1e}")
    assert dev[:, 0].max() < 1e-9
    assert dev[:, 2].max() < 1e-10
    assert dev[:, 1].max() <= DYNAMIC * twist
    assert dev[:, 4].max() <= DYNAMIC * rate
    assert max(dev[:, 3].max(), dev[:, 5:].max()) < 1e-9


def _quat(rotvec_deg) -> np.ndarray:
    """[w, x, y, z] of a rotation vector in degrees."""
    xyzw = Rotation.from_rotvec(np.radians(rotvec_deg)).as_quat()
    return xyzw[[3, 0, 1, 2]]


KEY_TIMES = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
FPS = 20.0  # every keyframe time is an output frame: k / 20 for k = 0, 5, 10, 15, 20


def test_keyframed_clamp_reaches_every_keyframe_pose():
    """A shaft (8 elements, no gravity) held by a clamp at x = 0 whose pose is keyframed (smooth
    interpolation): the held point moves along a 3D path (up to 0.3 m) while the held frame turns
    about z (0, 40, 90, 60, 0 degrees) and tilts about y (0, 15, 0, -15, 0 degrees); default
    adaptive steps, keyframes every 0.25 s, output at 20 fps.

    SOURCE: closed form: at each keyframe time the clamp's position is the keyframe position and
    its section frame is the keyframe rotation applied to the reference frame, rows R_k ix, R_k iy,
    R_k iz (quaternions [w, x, y, z] from scipy's rotation vectors, independent of the spline
    between keyframes).
    TOLERANCE: 1e-10 m and 1e-10 on frame entries: the constraint is solved exactly at the step's
    end time, which must land on the frame time.
    """
    positions = np.array([[0, 0, 0], [0.1, 0.2, 0.0], [0.3, 0.1, 0.05], [0.2, -0.1, 0.1], [0.0, 0.0, 0.0]])
    rotations = np.array([_quat([0, 0, 0]), _quat([0, 15, 40]), _quat([0, 0, 90]), _quat([0, -15, 60]),
                          _quat([0, 0, 0])])
    frames_ref = [Rotation.from_quat(w[[1, 2, 3, 0]]).as_matrix() for w in rotations]
    keys = rk.Keyframes(KEY_TIMES, positions=positions, rotations=rotations, interpolation="smooth")
    model = rk.Model([rk.Rod("shaft", LINE, SECTION, STEEL, 8)], [rk.Clamp("shaft", "start", motion=keys)])
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=KEY_TIMES[-1], fps=FPS))
    frame0 = LINE.evaluate([0.0]).frames[0]
    errors = []
    for k, t in enumerate(KEY_TIMES):
        i = round(t * FPS)
        assert traj.time[i] == t
        r = sample_positions(model, traj.q[i], [0.0])[0]
        f = sample_frames(model, traj.q[i], [0.0])[0]
        errors.append((np.abs(r - positions[k]).max(), np.abs(f - frame0 @ frames_ref[k].T).max()))
    errors = np.array(errors)
    print(f"\nkeyframed clamp, {len(traj.steps)} steps: at the keyframe times max |r - r_k| = "
          f"{errors[:, 0].max():.1e} m, max |frame - R_k frame0| = {errors[:, 1].max():.1e}")
    assert errors.max() < 1e-10


PIN_TIMES = np.array([0.0, 0.1, 0.2, 0.3, 0.4])  # frames 0, 2, 4, 6, 8 at 20 fps


def test_keyframed_pin_follows_a_linear_path_exactly():
    """A soft rope (1 m, 10 mm, E = 1e8 Pa, 8 elements, no gravity) clamped at x = 0 whose free
    end is pinned to a keyframed point moving with linear interpolation: 5 cm along y and back,
    then 3 cm along z and home, keyframes every 0.1 s (the end's velocity jumps at each one),
    default adaptive steps, output at 20 fps.

    SOURCE: closed form: the pinned point is at the keyframe positions at the keyframe times and
    on the straight segments between them (piecewise-linear interpolation) at every frame.
    TOLERANCE: 1e-10 m (the pin is an exact linear constraint solved at each step's end time).
    """
    end = np.array([1.0, 0.0, 0.0])
    positions = end + np.array([[0, 0, 0], [0, 0.05, 0], [0, 0, 0], [0, 0, 0.03], [0, 0, 0]])
    keys = rk.Keyframes(PIN_TIMES, positions=positions, interpolation="linear")
    model = rk.Model([rk.Rod("rope", LINE, ROPE_SECTION, ROPE_MATERIAL, 8)],
                     [rk.Clamp("rope", "start"), rk.Pin("rope", "end", motion=keys)])
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=PIN_TIMES[-1], fps=FPS))
    expected = np.stack([np.interp(traj.time, PIN_TIMES, positions[:, c]) for c in range(3)], axis=1)
    r = np.array([sample_positions(model, q, [1.0])[0] for q in traj.q])
    error = np.abs(r - expected).max(axis=1)
    at_keys = error[np.round(PIN_TIMES * FPS).astype(int)]
    print(f"\nkeyframed pin (linear), {len(traj.steps)} steps: max |r - r_k| at the keyframes {at_keys.max():.1e} m, "
          f"at every frame {error.max():.1e} m; largest end excursion {np.abs(r - end).max():.3f} m")
    assert np.all(traj.time == np.arange(len(traj.time)) / FPS)
    assert np.all(traj.time[np.round(PIN_TIMES * FPS).astype(int)] == PIN_TIMES)
    assert error.max() < 1e-10


HOLD = 0.22  # s, end of the hold: not a frame time
TURN = 30.0  # degrees about z, reached at 0.4 s


def _held_then_turned():
    """A soft rope (8 elements, no gravity, no loads) at rest, clamped at x = 0 by linear
    keyframes that hold the reference pose until HOLD and then turn it by TURN about z by 0.4 s."""
    keys = rk.Keyframes([0.0, HOLD, 0.4], rotations=[[1, 0, 0, 0], [1, 0, 0, 0], _quat([0, 0, TURN])],
                        interpolation="linear")
    return rk.Model([rk.Rod("rope", LINE, ROPE_SECTION, ROPE_MATERIAL, 8)], [rk.Clamp("rope", "start", motion=keys)])


def _clamp_frame_error(model, q, degrees):
    frame = sample_frames(model, q, [0.0])[0]
    expected = LINE.evaluate([0.0]).frames[0] @ Rotation.from_euler("z", degrees, degrees=True).as_matrix().T
    return float(np.abs(frame - expected).max())


def test_driver_that_starts_after_a_hold_moves_the_rod():
    """The rope of _held_then_turned, default settings: the run must complete and the clamp
    reach the final pose.

    SOURCE: closed form: the clamp frame at 0.4 s is the keyframe rotation (TURN about z)
    applied to the reference frame (rows R ix, R iy, R iz).
    TOLERANCE: the run completes; the clamp frame within 1e-10.
    """
    model = _held_then_turned()
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=0.4, fps=FPS))
    error = _clamp_frame_error(model, traj.q[-1], TURN)
    print(f"\nhold then turn: {len(traj.steps)} steps; clamp frame error at 0.4 s {error:.1e}")
    assert traj.status == "completed" and traj.time[-1] == 0.4
    assert error < 1e-10


def test_one_step_from_rest_into_a_driven_motion():
    """One step of 0.05 s from the rope at rest at t = 0.2 s (before the hold ends at 0.22 s) to
    0.25 s, where the clamp has turned 30 (0.25 - 0.22) / (0.4 - 0.22) = 5 degrees (linear
    keyframes, slerp at constant rate).

    The state at rest has no load, inertia or reaction to set the scale of Newton's residual
    tolerance, so this step checks that the tolerance stays attainable (above the round-off of
    the internal forces) when the motion starts.

    SOURCE: closed form: the clamp frame at 0.25 s is the rotation by 5 degrees about z applied
    to the reference frame.
    TOLERANCE: the step converges; the clamp frame within 1e-10 (the constraint is exact).
    """
    model = _held_then_turned()
    solver = DynamicSolver(model, rk.DynamicSettings(duration=0.4, fps=FPS))
    state = consistent_state(solver, np.zeros(model.mesh.dof_count), t=0.2)
    new, info = solver.step(state, 0.05)
    error = _clamp_frame_error(model, new.q, TURN * (0.25 - HOLD) / (0.4 - HOLD))
    print(f"\none step from rest into the motion: {info['iterations']} iterations, clamp frame error {error:.1e}")
    assert error < 1e-10

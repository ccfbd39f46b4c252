"""Moving colliders (ropekit/contact.py): keyframed props push ropes through the barrier and never
through them, and drag them by friction; checked against kinematics and Coulomb's law, with the
geometry computed here, not by the contact code."""

from __future__ import annotations

import numpy as np

import ropekit as rk
from ropekit.fem.fields import FieldSampler
from ropekit.model.colliders import Box, ContactSettings, Plane, Sphere
from ropekit.model.motion import Keyframes
from ropekit.solvers.dynamic import DynamicSolver

RUBBER = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
RADIUS = 0.005
SECTION = rk.circle(2 * RADIUS)
IMPACT = dict(integrator="generalized_alpha", rho_inf=0.0)  # as in test_contact.py


def _resting_height() -> float:
    """A centerline height just inside the barrier's reach above a plane at 0 (no impact)."""
    probe = rk.Model([rk.Rod("rope", rk.Line([0, 0, 1], [0.5, 0, 1]), SECTION, RUBBER, 8)],
                     colliders=[Plane(point=[0, 0, 0])])
    return RADIUS + 0.9 * probe.contact_system.dhat


def _linear(start, end, duration: float) -> Keyframes:
    return Keyframes(np.array([0.0, duration]), np.array([start, end], dtype=float), None, "linear")


def test_rope_rides_a_rising_plate_without_passing_through_it():
    """A rope (0.5 m, 8 elements) lying on a plate that starts rising at 0.2 m/s, under gravity.

    SOURCE: kinematics: the plate is solid, so every point of the rope's centerline stays a
    radius above the plate's top, top(t) = 0.2 t, at every accepted step (the centerline
    sampled at 8 points per element here); carried along, the rope ends lying on it.
    TOLERANCE: 1e-6 m below that height at any step (round-off of the barrier's minimum
    distance); at the end the centerline within 2% of the radius of its resting height.
    """
    h = _resting_height()
    rope = rk.Rod("rope", rk.Line([-0.25, 0, h], [0.25, 0, h]), SECTION, RUBBER, 8)
    speed, duration = 0.2, 0.5
    plate = Box(center=[0, 0, -0.002], size=[1.0, 1.0, 0.004],
                motion=_linear([0, 0, -0.002], [0, 0, -0.002 + speed * duration], duration))
    model = rk.Model([rope], gravity=[0, 0, -9.81], colliders=[plate], damping=rk.Damping(alpha=5.0))
    solver = DynamicSolver(model, rk.DynamicSettings(duration=duration, fps=50, **IMPACT))
    sampler = FieldSampler(model)
    s = np.linspace(0.0, rope.length, 8 * rope.elements + 1)
    above = []  # centerline height over the plate's top, less the radius: (lowest, highest) per step
    traj = solver.run(on_step=lambda state, info: above.append(
        sampler.fields(0, s, state.q, chart=state.chart).positions[:, 2].min() - speed * state.t - RADIUS))
    final = traj.sample("rope", s, frame=-1).positions[:, 2]
    print(f"\nlowest gap over {len(above)} steps {min(above):.3e} m; final heights above the top "
          f"{final.min() - speed * duration:.6f} .. {final.max() - speed * duration:.6f} m (radius {RADIUS})")
    assert min(above) >= -1e-6
    np.testing.assert_allclose(final - speed * duration, RADIUS, rtol=0.02)


def test_a_sweeping_ball_pushes_a_rope_and_never_passes_it():
    """A ball (radius 5 cm) sweeps at 1 m/s into the middle of a rope pinned at both ends
    (0.6 m, 8 elements, no gravity) and carries it 6 cm.

    SOURCE: kinematics of the ball's centre c(t) = c0 + (0, t, 0): the rope's centerline keeps
    at least R + r from it at every accepted step (centerline sampled at 16 points per element
    here), and at the end the rope's middle is pressed against the ball's front, at
    c(T) + (R + r) along the sweep.
    TOLERANCE: 1e-6 m inside R + r at any step; the middle's final position within 2% of r.
    """
    rope = rk.Rod("rope", rk.Line([-0.3, 0, 0], [0.3, 0, 0]), SECTION, RUBBER, 8)
    ball_radius, speed, duration = 0.05, 1.0, 0.06
    c0 = np.array([0.0, -0.06, 0.0])
    ball = Sphere(center=c0, radius=ball_radius, motion=_linear(c0, c0 + [0, speed * duration, 0], duration))
    model = rk.Model([rope], constraints=[rk.Pin("rope", "start"), rk.Pin("rope", "end")], colliders=[ball],
                     damping=rk.Damping(alpha=2.0))
    solver = DynamicSolver(model, rk.DynamicSettings(duration=duration, fps=100, **IMPACT))
    sampler = FieldSampler(model)
    s = np.linspace(0.0, rope.length, 16 * rope.elements + 1)
    nearest = []

    def on_step(state, info):
        centre = c0 + [0, speed * state.t, 0]
        x = sampler.fields(0, s, state.q, chart=state.chart).positions
        nearest.append(np.linalg.norm(x - centre, axis=1).min())

    traj = solver.run(on_step=on_step)
    middle = traj.sample("rope", [0.3], frame=-1).positions[0]
    front = c0[1] + speed * duration + ball_radius + RADIUS
    print(f"\nnearest approach over {len(nearest)} steps {min(nearest):.6f} m (R + r = {ball_radius + RADIUS}); "
          f"middle at y = {middle[1]:.6f} m (ball front {front:.6f} m)")
    assert min(nearest) >= ball_radius + RADIUS - 1e-6
    assert abs(middle[1] - front) <= 0.02 * RADIUS


def test_moving_belt_drags_a_rope_as_coulomb_says():
    """A rope (0.5 m, 8 elements) at rest on a belt that starts moving at 0.5 m/s, friction
    coefficient 0.2, under gravity.

    SOURCE: Coulomb friction: the rope slides on the belt, pushed along by mu m g, so it
    accelerates at mu g = 1.962 m/s^2 until it reaches the belt's speed (at t = 0.255 s), then
    moves with the belt.
    TOLERANCE: the acceleration fitted over 0.03-0.2 s within 1% of mu g; the final velocity
    within 1% of the belt's (sticking contacts creep at most the slip speed, 0.1 mm/s here).
    """
    h = _resting_height()
    rope = rk.Rod("rope", rk.Line([0, -0.25, h], [0, 0.25, h]), SECTION, RUBBER, 8)
    speed, mu, duration = 0.5, 0.2, 0.4
    belt = Box(center=[0, 0, -0.002], size=[2.0, 2.0, 0.004], friction=mu,
               motion=_linear([0, 0, -0.002], [speed * duration, 0, -0.002], duration))
    model = rk.Model([rope], gravity=[0, 0, -9.81], colliders=[belt], contact=ContactSettings(slip_speed=1e-4))
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=duration, fps=100, **IMPACT))
    s = np.linspace(0.0, rope.length, 33)
    x = np.array([traj.sample("rope", s, frame=k).positions[:, 0].mean() for k in range(len(traj))])
    sliding = (traj.time > 0.03) & (traj.time < 0.2)
    acceleration = 2.0 * np.polyfit(traj.time[sliding], x[sliding], 2)[0]
    final_speed = (x[-1] - x[-5]) / (traj.time[-1] - traj.time[-5])
    print(f"\nacceleration {acceleration:.5f} m/s^2 (mu g = {mu * 9.81:.5f}); final speed {final_speed:.5f} m/s "
          f"(belt {speed}); {len(traj.steps)} steps, {traj.failed_steps} cut")
    assert abs(acceleration - mu * 9.81) <= 0.01 * mu * 9.81
    assert abs(final_speed - speed) <= 0.01 * speed


def test_moving_colliders_are_baked_with_time_samples(tmp_path):
    """A scene whose sphere moves by keyframes bakes the sphere with time-sampled points, read
    back with pxr: at every time code its vertices sit on the sphere about the keyframed centre
    at that time (seconds = code / fps, linear keyframes); the run log's /colliders, decoded with
    the mcap reader, has the sphere at every sample on the same path (and the static floor once);
    the preview renders every frame."""
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory
    from pxr import Usd, UsdGeom

    from ropekit.run import run_scene
    from ropekit.scene import scene_from_dict

    doc = {
        "materials": {"rubber": {"youngs_modulus": 1e7, "poisson_ratio": 0.4, "density": 1000}},
        "rods": {"rope": {"material": "rubber", "elements": 4, "section": {"shape": "circle", "diameter": 0.01},
                          "centerline": {"kind": "line", "start": [0, 0, 0.3], "end": [0.5, 0, 0.3]}}},
        "colliders": [{"kind": "plane", "point": [0, 0, -0.1]}, {"kind": "sphere", "center": [0.25, 0, 0.1], "radius": 0.1,
                       "motion": {"kind": "keyframes", "times": [0, 0.1], "positions": [[0.25, 0, 0.1], [0.35, 0, 0.1]],
                                  "interpolation": "linear"}}],
        "analysis": {"kind": "dynamic", "duration": 0.1, "fps": 20, **IMPACT},
        "output": {"usd": True, "mcap": True, "preview": True, "render": {"width": 64, "height": 48, "movie": "none", "frames": True}},
    }
    run_scene(scene_from_dict(doc, source=str(tmp_path / "scene.toml")), tmp_path / "out")
    stage = Usd.Stage.Open(str(next((tmp_path / "out").glob("*.usdc"))))
    ball = UsdGeom.Mesh(stage.GetPrimAtPath("/World/colliders/sphere_1"))
    codes = ball.GetPointsAttr().GetTimeSamples()
    assert len(codes) == 3
    for code in codes:
        centre = np.array([0.25 + code / 20.0, 0.0, 0.1])
        points = np.array(ball.GetPointsAttr().Get(code))
        np.testing.assert_allclose(np.linalg.norm(points - centre, axis=1), 0.1, rtol=1e-6)
    assert len(list((tmp_path / "out" / "preview").glob("frame_*.png"))) == 3
    with open(tmp_path / "out" / "run.mcap", "rb") as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        updates = [(m.log_time, d) for _, _, m, d in reader.iter_decoded_messages(topics=["/colliders"])]
    assert [sorted(e.id for e in d.entities) for _, d in updates] == [["collider/plane_0", "collider/sphere_1"],
                                                                       ["collider/sphere_1"], ["collider/sphere_1"]]
    for log_time, update in updates:
        sphere = next(e for e in update.entities if e.id == "collider/sphere_1")
        points = np.array([[p.x, p.y, p.z] for p in sphere.triangles[0].points])
        centre = np.array([0.25 + log_time * 1e-9, 0.0, 0.1])
        np.testing.assert_allclose(np.linalg.norm(points - centre, axis=1), 0.1, rtol=1e-6)

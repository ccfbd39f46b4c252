"""Contact: rods rest on, stop at and never pass through colliders and each other
(ropekit/contact.py), checked with geometry computed here, not by the contact code."""

from __future__ import annotations

import numpy as np
import pytest
from drops import drop, drop_model, interpenetration_free

import ropekit as rk
from ropekit.fem.fields import FieldSampler
from ropekit.model.colliders import Box, ContactSettings, Plane, Sphere
from ropekit.solvers.dynamic import DynamicSolver

RUBBER = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
RADIUS = 0.005
SECTION = rk.circle(2 * RADIUS)
IMPACT = dict(integrator="generalized_alpha", rho_inf=0.0)
"""Contact scenes step with maximal high-frequency dissipation: the barrier is a stiff nonlinear
spring, and Newmark's trapezoidal rule pumps energy into rods bouncing on it (measured: a dropped
rope bounced higher and higher); IPC itself steps with implicit Euler for the same reason."""


def _centerlines(traj, rod: str, frame: int, per_element: int = 8) -> np.ndarray:
    length = traj.model.rod(rod).length
    n = traj.model.rod(rod).elements * per_element + 1
    return traj.sample(rod, np.linspace(0.0, length, n), frame=frame).positions


@pytest.mark.parametrize("shape", ["straight", "ring"])
def test_a_self_contacting_rope_does_not_touch_its_own_neighbours(shape):
    """A rope with self-contact whose contact segments (4 per element, 5.2 mm) are shorter than
    its contact distance (2 r = 10 mm), straight or closed into a ring of radius 10 r.

    SOURCE: geometry. Along a straight line, or a circle far wider than the rope, no two points
    of the centerline are closer in space than along it, and the rod's neighbours within
    NEIGHBOUR_THICKNESSES radii along it are left out; every segment pair that remains is at
    least that far apart (15.7 mm > 10 mm), so nothing touches.
    TOLERANCE: exact (no active pair, no barrier energy); the start check must pass.
    (It failed before: two segments one segment apart, 5.2 mm, counted as touching.)
    """
    length = 0.6 if shape == "straight" else 2 * np.pi * 10 * RADIUS
    centerline = rk.Line([0, 0, 0], [length, 0, 0]) if shape == "straight" else rk.Circle([0, 0, 0], 10 * RADIUS, [0, 0, 1], [1, 0, 0])
    rope = rk.Rod("rope", centerline, SECTION, RUBBER, int(round(length / 0.0208)), self_contact=True)
    model = rk.Model([rope])
    q = model.mesh.rest_state
    model.contact_system.check(q)
    state = model.contact_system.state(q)
    assert state.pairs == 0 and state.energy == 0.0


def test_a_failing_contact_stiffness_cuts_the_step_instead_of_ending_the_run():
    """The toolkit raises RuntimeError where it cannot project a degenerate pair's Hessian
    ("unable to project matrix onto positive semi-definite cone", seen on a rope over a finely
    faceted cylinder); the solvers cut a step only on ConvergenceError, so the contact code
    turns the one into the other."""
    rope = rk.Rod("rope", rk.Line([-0.25, 0, RADIUS], [0.25, 0, RADIUS]), SECTION, RUBBER, 4)
    model = rk.Model([rope], gravity=[0, 0, -9.81], colliders=[Plane(point=[0, 0, 0])])
    contact = model.contact_system

    class Failing:
        def hessian(self, *args):
            raise RuntimeError("unable to project matrix onto positive semi-definite cone")

        def __getattr__(self, name):
            return getattr(real, name)

    real, contact.barrier = contact.barrier, Failing()
    with pytest.raises(rk.ConvergenceError, match="contact stiffness could not be evaluated"):
        contact.force_and_stiffness(model.mesh.rest_state)
    contact.barrier = real
    force, stiffness = contact.force_and_stiffness(model.mesh.rest_state)
    assert np.all(np.isfinite(force)) and stiffness.shape == (model.mesh.dof_count,) * 2


def test_the_collision_check_is_skipped_only_where_it_returns_the_whole_step():
    """Two crossed ropes, one resting on a floor and one just above it, moved by random steps
    from a tenth of a micrometre to a centimetre: where the contact code skips the collision
    check (ContactSystem._clear), the toolkit's check itself allows the whole step.

    SOURCE: geometry (a distance shrinks by at most twice the largest vertex move), checked
    against the toolkit's own collision check.
    TOLERANCE: exact (the check returns 1.0 wherever it is skipped); the smallest steps must be
    skipped and the largest checked, so the test cannot pass vacuously, and a skip needs the
    active pairs of the very positions the step starts from.
    """
    low = rk.Rod("low", rk.Line([-0.2, 0, RADIUS * 1.005], [0.2, 0, RADIUS * 1.005]), SECTION, RUBBER, 4)
    high = rk.Rod("high", rk.Line([0, -0.2, 3.01 * RADIUS], [0, 0.2, 3.01 * RADIUS]), SECTION, RUBBER, 4)
    model = rk.Model([low, high], colliders=[Plane(point=[0, 0, 0])], contact=ContactSettings())
    contact = model.contact_system
    ipctk = contact._ipctk
    q = model.mesh.rest_state
    rng = np.random.default_rng(3)
    skipped = checked = 0
    for size in np.logspace(-7, -2, 26):
        dq = size * rng.standard_normal(q.shape) / np.sqrt(q.size)
        contact.force_and_stiffness(q)  # builds the active pairs at q, as Newton's evaluation does
        v0, v1 = contact.vertices(q), contact.vertices(q + dq)
        for part in contact.parts:
            x0, x1 = part.vertices(v0), part.vertices(v1)
            whole = ipctk.compute_collision_free_stepsize(part.mesh, x0, x1, min_distance=part.dmin,
                                                          narrow_phase_ccd=contact._ccd)
            if contact._clear(part, x0, x1):
                skipped += 1
                assert whole == 1.0
                assert not contact._clear(part, x0 + 1e-9, x1)  # pairs built elsewhere: never skipped
            else:
                checked += 1
    assert len(contact.parts) == 2 and contact.state(q).pairs > 0
    assert skipped >= 10 and checked >= 10


def test_newton_converges_quadratically_on_a_settling_pile():
    """Four ropes of the random drops (drops.drop_model, seed 0) fall into their walled box with
    a sphere, 0.5 s of fixed steps of 1/300 s: they land, stack and settle, in rope-rope,
    rope-floor and rope-sphere contact.

    SOURCE: Newton's theorem: with the exact tangent r_{k+1} <= C r_k^2 near the solution; with
    an approximate one only r_{k+1} <= rho r_k. The barrier's Hessian projected onto positive
    semi-definite blocks is such an approximation (measured here: 65% of the final iterations
    quadratic, against 98% exact), so it is used exact once the collision check lets Newton's
    steps through whole (ContactSystem.force_and_stiffness).
    TOLERANCE: of the iterations from residuals below 1e-3 of a step's first (to 1e-9, above
    round-off), at least 95% satisfy r_{k+1} <= 1e3 r_k^2 (normalized by r_0; an active pair
    that appears or leaves within a step may break one), with no step cut.
    """
    model = drop_model(0, ropes=4)
    settings = rk.DynamicSettings(duration=0.5, fps=60, adaptive=False, dt=1 / 300, max_iterations=25, **IMPACT)
    solver = DynamicSolver(model, settings)
    histories = []
    traj = solver.run(on_step=lambda state, info: histories.append(np.asarray(info["residuals"]) / info["residuals"][0]))
    final = [(a, b) for r in histories for a, b in zip(r, r[1:]) if 1e-9 < a <= 1e-3]
    quadratic = np.mean([b <= 1e3 * a * a for a, b in final])
    print(f"\n{len(histories)} steps, {np.mean([len(r) - 1 for r in histories]):.2f} iterations a step; "
          f"{len(final)} final-phase iterations, {quadratic:.0%} quadratic")
    assert len(final) >= 100
    assert quadratic >= 0.95
    assert traj.failed_steps == 0
    assert model.contact_system.state(traj.q[-1]).pairs >= 4  # resting on the floor and on each other


@pytest.mark.parametrize("steps", [{}, {"adaptive": False, "dt": 1 / 180, "max_iterations": 25}],
                         ids=["adaptive", "fixed 1/180 s"])
def test_rope_dropped_flat_rests_at_its_radius(steps):
    """A rope (1 m, 10 mm, 10 elements) released flat 15 mm above a floor, with mass damping,
    comes to rest lying on it, with adaptive steps and with the fixed steps of the pile
    benchmark (docs/contact.md).

    SOURCE: statics of a rope on a plane: its centerline rests at the height of its radius, and
    the floor carries its weight.
    TOLERANCE: the centerline height within 2% of the radius everywhere (the barrier holds the
    gap below dhat = 1% of the radius), the contact forces' vertical resultant equal to the
    weight within 1%.
    """
    rope = rk.Rod("rope", rk.Line([0, 0, 0.02], [1, 0, 0.02]), SECTION, RUBBER, 10)
    model = rk.Model([rope], gravity=[0, 0, -9.81], colliders=[Plane(point=[0, 0, 0])], damping=rk.Damping(alpha=10.0))
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=1.0, fps=30, **IMPACT, **steps))
    z = _centerlines(traj, "rope", -1)[:, 2]
    weight = RUBBER.density * SECTION.area * 1.0 * 9.81
    force = model.contact_system.state(traj.q[-1]).resultant[2]
    print(f"\nresting height {z.min():.6f} .. {z.max():.6f} m (radius {RADIUS}), contact force {force:.4f} N "
          f"(weight {weight:.4f} N), {len(traj.steps)} steps")
    np.testing.assert_allclose(z, RADIUS, rtol=0.02)
    assert abs(force - weight) <= 0.01 * weight


def test_fast_rope_does_not_tunnel_through_a_thin_plate():
    """A rope falling flat at 10 m/s onto a plate 4 mm thick (less than the rope's 10 mm
    diameter): in one frame it would cross the plate several times over.

    SOURCE: the plate is solid: every point of the rope's centerline stays at least a radius
    above its top at every accepted step (centerline sampled at 8 points per element here, not
    by the contact code).
    TOLERANCE: 1e-6 m below that height (round-off of the barrier's minimum distance).
    """
    rope = rk.Rod("rope", rk.Line([-0.4, 0, 0.05], [0.4, 0, 0.05]), SECTION, RUBBER, 8)
    plate = Box(center=[0, 0, -0.002], size=[2.0, 2.0, 0.004])
    model = rk.Model([rope], gravity=[0, 0, -9.81], colliders=[plate], damping=rk.Damping(alpha=5.0))
    settings = rk.DynamicSettings(duration=0.1, fps=100, start="velocity", initial_velocity=[0, 0, -10.0], **IMPACT)
    solver = DynamicSolver(model, settings)
    sampler = FieldSampler(model)
    s = np.linspace(0.0, rope.length, 8 * rope.elements + 1)
    lowest = []
    solver.run(on_step=lambda state, info: lowest.append(
        sampler.fields(0, s, state.q, chart=state.chart).positions[:, 2].min()))
    print(f"\nlowest centerline point over {len(lowest)} steps: {min(lowest):.6f} m (plate top 0, radius {RADIUS})")
    assert min(lowest) >= RADIUS - 1e-6


def test_rope_draped_over_a_sphere_reaches_static_equilibrium():
    """A rope laid straight across the top of a sphere (radius 0.2 m) and loaded by its weight in
    10 static load steps drapes over it; its middle node is held horizontally (u, v, slopes and
    roll fixed, the height free), so only contact holds it up.

    SOURCE: statics: the sphere carries the whole weight (the fix has no vertical component).
    TOLERANCE: the solve completes; the vertical resultant of the contact forces is the weight
    within 1% (the sum of their magnitudes is more: the tension wraps the rope onto the sphere;
    sideways the icosphere's facets are not symmetric about the rope's plane, and the hold takes
    that small push); the
    rope's centerline stays at least a radius from the sphere's surface, less its facet depth
    (the sphere is an icosphere of 1280 triangles, inscribed: 0.3% of its radius).
    """
    sphere = Sphere(center=[0, 0, 0], radius=0.2)
    # start touching (within the barrier's reach): a free rope with no contact has no vertical
    # support, and Newton's tangent would be singular. The icosphere's surface above its centre:
    v, f = sphere.surface(1.0)
    tri = v[f]
    a, b, c = tri[:, 0, :2], tri[:, 1, :2], tri[:, 2, :2]
    cross = lambda u, w: u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]  # noqa: E731
    area = cross(b - a, c - a)
    upper = (tri[:, :, 2].mean(axis=1) > 0) & (np.abs(area) > 1e-12)
    tri, a, b, c, area = tri[upper], a[upper], b[upper], c[upper], area[upper]
    wa, wb = cross(b, c) / area, cross(c, a) / area  # barycentric weights of the origin in xy
    inside = (wa >= 0) & (wb >= 0) & (1 - wa - wb >= 0)
    height = np.max((wa * tri[:, 0, 2] + wb * tri[:, 1, 2] + (1 - wa - wb) * tri[:, 2, 2])[inside])
    probe = rk.Model([rk.Rod("rope", rk.Line([-0.5, 0, 1], [0.5, 0, 1]), SECTION, RUBBER, 20)], colliders=[sphere])
    top = height + RADIUS + 0.5 * probe.contact_system.dhat
    rope = rk.Rod("rope", rk.Line([-0.5, 0, top], [0.5, 0, top]), SECTION, RUBBER, 20)
    hold = rk.Fix("rope", 0.5, {"u": 0.0, "v": 0.0, "du": 0.0, "dv": 0.0, "dw": 0.0, "phi": 0.0})
    model = rk.Model([rope], [hold], gravity=[0, 0, -9.81], colliders=[sphere])
    result = rk.solve_static(model, rk.StaticSettings(load_steps=10, max_iterations=60))
    contact = model.contact_system.state(result.q[-1])
    weight = RUBBER.density * SECTION.area * 1.0 * 9.81
    r = _centerlines(result, "rope", -1)
    clearance = np.linalg.norm(r, axis=1).min() - 0.2
    print(f"\ndraped rope: {len(result.steps) - 1} load steps, tip height {r[-1, 2]:.4f} m, contact resultant "
          f"{contact.resultant} N (weight {weight:.4f} N), clearance {clearance:.6f} m")
    assert result.status == "completed"
    assert abs(contact.resultant[2] - weight) <= 0.01 * weight
    assert clearance >= RADIUS - 0.003 * 0.2
    assert r[-1, 2] < top - 0.05  # it draped


@pytest.mark.parametrize("seed", [0, 1])
def test_random_drops_never_interpenetrate(seed):
    """Three ropes (0.5 m, 10 elements) dropped at random heights and headings (fixed seeds)
    into a walled box with a sphere on its floor, rope-rope contact on, 0.5 s (drops.py; the
    issue's fifty seeds run in scripts/validation/random_drops.py).

    SOURCE: intersection-free by construction (barrier plus continuous collision checks):
    between every pair of ropes the exact segment-segment distance (segment_distance.py) of the
    chords the contact keeps apart (4 per element) stays at least two radii, and every rope
    stays a radius above the floor and from the sphere, at every accepted step.
    TOLERANCE: 1e-9 m (the barrier is infinite at those distances), and for the sphere the depth
    of its facets (0.45% of its radius); and no solver failure.
    """
    result = drop(seed)
    print(f"\nseed {seed}: {result['steps']} steps, {result['cut_steps']} cut back; smallest rope-rope distance "
          f"{result['closest_rope_pair_m']:.5f} m (2r = {2 * RADIUS}), sphere clearance "
          f"{result['sphere_clearance_m']:.5f}, floor {result['floor_clearance_m']:.5f}")
    assert result["status"] == "completed"
    assert interpenetration_free(result)


@pytest.mark.parametrize("mu", [0.3, 0.6, 0.8])
def test_rope_on_an_incline_slides_or_sticks_as_coulomb_says(mu):
    """A rope (0.5 m, 8 elements) laid across a 30-degree incline of friction coefficient mu,
    released at rest (just inside the barrier's reach, so no impact), 0.5 s.

    SOURCE: Coulomb friction on an incline: with mu < tan 30 = 0.577 the rope slides down with
    a = g (sin 30 - mu cos 30) (= 2.356 m/s^2 for mu = 0.3); with mu > tan 30 it stays.
    TOLERANCE: sliding: the fitted acceleration of its centre along the slope within 1%;
    sticking: it moves less than 0.5 mm (the smoothed friction lets a sticking contact creep at
    up to the slip speed, set to 0.1 mm/s here, plus the barrier settling by a fraction of dhat).
    """
    angle = np.radians(30.0)
    normal = np.array([-np.sin(angle), 0.0, np.cos(angle)])
    down = np.array([-np.cos(angle), 0.0, -np.sin(angle)])
    probe = rk.Model([rk.Rod("rope", rk.Line([0, 0, 1], [0, 0.5, 1]), SECTION, RUBBER, 8)],
                     colliders=[Plane(point=[0, 0, 0], normal=normal)])
    c = (RADIUS + 0.9 * probe.contact_system.dhat) * normal
    rope = rk.Rod("rope", rk.Line(c - [0, 0.25, 0], c + [0, 0.25, 0], up=normal), SECTION, RUBBER, 8)
    model = rk.Model([rope], gravity=[0, 0, -9.81], colliders=[Plane(point=[0, 0, 0], normal=normal, friction=mu)],
                     contact=ContactSettings(slip_speed=1e-4))
    traj = rk.solve_dynamic(model, rk.DynamicSettings(duration=0.5, fps=50, **IMPACT))
    s = np.linspace(0.0, rope.length, 33)
    along = np.array([traj.sample("rope", s, frame=k).positions.mean(axis=0) @ down for k in range(len(traj))])
    slid = along[-1] - along[0]
    expected = 9.81 * (np.sin(angle) - mu * np.cos(angle))
    late = traj.time > 0.1
    acceleration = 2.0 * np.polyfit(traj.time[late], along[late], 2)[0]
    print(f"\nmu = {mu}: slid {slid:.5f} m, acceleration {acceleration:.4f} m/s^2 (Coulomb: "
          f"{max(expected, 0.0):.4f}), {len(traj.steps)} steps")
    if expected > 0:
        assert abs(acceleration - expected) <= 0.01 * expected
    else:
        assert abs(slid) < 5e-4


def test_colliders_are_baked_into_the_stage(tmp_path):
    """A run with colliders bakes them as static meshes under /World/colliders, read back with
    pxr: the sphere's icosphere and a square for the floor, in the stage's units."""
    from pxr import Usd, UsdGeom

    from ropekit.run import run_scene
    from ropekit.scene import scene_from_dict

    doc = {
        "materials": {"rubber": {"youngs_modulus": 1e7, "poisson_ratio": 0.4, "density": 1000}},
        "rods": {"rope": {"material": "rubber", "elements": 4, "section": {"shape": "circle", "diameter": 0.01},
                          "centerline": {"kind": "line", "start": [0, 0, 0.3], "end": [0.5, 0, 0.3]}}},
        "colliders": [{"kind": "plane"}, {"kind": "sphere", "center": [0.25, 0, 0.1], "radius": 0.1}],
        "analysis": {"kind": "dynamic", "duration": 0.05, "fps": 20, **IMPACT},
        "output": {"usd": True, "mcap": False},
    }
    run_scene(scene_from_dict(doc, source=str(tmp_path / "scene.toml")), tmp_path / "out")
    stage = Usd.Stage.Open(str(next((tmp_path / "out").glob("*.usdc"))))
    sphere = UsdGeom.Mesh(stage.GetPrimAtPath("/World/colliders/sphere_1"))
    floor = UsdGeom.Mesh(stage.GetPrimAtPath("/World/colliders/plane_0"))
    points = np.array(sphere.GetPointsAttr().Get())
    np.testing.assert_allclose(np.linalg.norm(points - [0.25, 0, 0.1], axis=1), 0.1, rtol=1e-6)
    assert len(np.array(floor.GetFaceVertexCountsAttr().Get())) == 2

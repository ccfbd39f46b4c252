"""An overhand knot tied loosely in a rope and pulled tight by its ends stays a knot: the rope
never passes through itself (self-contact, ropekit/contact.py), checked with geometry and a knot
invariant computed here, not by the contact code."""

from __future__ import annotations

import numpy as np
from knots import crossings, knot_determinant
from segment_distance import polyline_self_min_distance

import ropekit as rk
from ropekit.fem.fields import positions
from ropekit.model.colliders import ContactSettings

RADIUS = 0.003
ROPE = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)


def _trefoil(t: np.ndarray, scale: float) -> np.ndarray:
    """The (2, 3) torus knot, a trefoil around a torus of radii 2 and 1 times `scale`."""
    return scale * np.stack([(2 + np.cos(3 * t)) * np.cos(2 * t), (2 + np.cos(3 * t)) * np.sin(2 * t),
                             np.sin(3 * t)], axis=-1)


def overhand(scale: float = 0.025, gap: float = 0.35, tail: float = 0.25) -> np.ndarray:
    """Points of a loose overhand knot: the trefoil opened at its outermost point (the arc of
    parameter 2 gap left out) with both ends led out along +x as straight tails, joined to the
    knot along its own tangents so that no bend is tight."""
    core = _trefoil(np.linspace(gap, 2 * np.pi - gap, 80), scale)
    ahead = _trefoil(np.array([gap + 1e-4, 2 * np.pi - gap - 1e-4]), scale)
    t_start = (ahead[0] - core[0]) / np.linalg.norm(ahead[0] - core[0])
    t_end = (core[-1] - ahead[1]) / np.linalg.norm(core[-1] - ahead[1])
    a, b = core[0] - 0.03 * t_start, core[-1] + 0.03 * t_end
    out = 3 * scale + tail
    start = [[out, a[1], 0.0], [a[0] + 0.06, a[1], 0.5 * a[2]], a]
    end = [b, [b[0] + 0.06, b[1], 0.5 * b[2]], [out, b[1], 0.0]]
    return np.vstack([start, core, end])


def rope_in_knot(points: np.ndarray, length: float) -> float:
    """Arc length [m] between the outermost crossings of the rope with itself (the closing chord
    left out) in the most compact of four projections."""
    n = len(points)
    spans = []
    for seed in range(4):
        at = [x for c in crossings(points, seed) if n - 1 not in (int(c[0]), int(c[1])) for x in c]
        spans.append((max(at) - min(at)) * length / (n - 1) if at else 0.0)
    return min(spans)


def test_the_knot_determinant_tells_the_unknot_the_trefoil_and_the_figure_eight():
    """SOURCE: the determinants of the unknot, trefoil and figure-eight knots are 1, 3 and 5
    (Livingston 1993, table of knots); TOLERANCE: exact, from several projections."""
    t = np.linspace(0.0, 2 * np.pi, 400, endpoint=False)
    circle = np.stack([np.cos(t), np.sin(t), 0 * t], axis=1)
    coil = np.stack([t, 0.1 * np.cos(3 * t), 0.1 * np.sin(3 * t)], axis=1)  # a helix closed by its chord
    eight = np.stack([(2 + np.cos(2 * t)) * np.cos(3 * t), (2 + np.cos(2 * t)) * np.sin(3 * t), np.sin(4 * t)], axis=1)
    for seed in range(4):
        assert knot_determinant(circle, seed) == 1
        assert knot_determinant(coil, seed) == 1
        assert knot_determinant(_trefoil(t, 1.0), seed) == 3
        assert knot_determinant(overhand(), seed) == 3  # closed by the chord between its tails' ends
        assert knot_determinant(eight, seed) == 5


def test_an_overhand_knot_pulled_tight_stays_a_knot():
    """A rope (1.25 m, 6 mm thick, 50 elements, stress-free straight) tied in a loose overhand
    knot, its ends pinned and pulled 0.5 m apart each over 1.5 s, then held for 0.3 s; no
    gravity, rope-rope friction mu = 0.3, self-contact on.

    SOURCE: topology and geometry computed here, independently of the contact code:
    - at every accepted step, the exact segment-segment distance (segment_distance.py) between
      the chords the contact keeps apart (4 per element) that lie more than pi r apart along the
      rope (the neighbours the contact leaves out) is at least 2 r: no segment passes through
      another;
    - the knot determinant (knots.py) of the centerline closed by the chord between its ends,
      outside the knot, is 3 (a trefoil) at the start and at the end: a rope that had passed
      through itself would have undone the knot (1);
    - the knot is pulled tight: the rope in it (the arc between its outermost crossings, in the
      most compact of four projections) shrinks to less than half (measured 0.55 m -> 0.20 m,
      all the slack the pulled ends leave), and it ends in contact with itself.
    TOLERANCE: distances 1e-9 m below 2 r (the barrier is infinite there); the determinant
    exactly; no failed run.
    """
    points = overhand()
    rope = rk.Rod("rope", rk.Curve(points=points), rk.circle(2 * RADIUS), ROPE, 50, self_contact=True,
                  rest_shape="straight")
    duration, pull = 1.5, 0.5
    ends = [rk.Pin("rope", at, motion=rk.Keyframes(times=[0.0, duration], positions=[p, p + [0.0, side * pull, 0.0]]))
            for at, p, side in (("start", points[0], 1.0), ("end", points[-1], -1.0))]
    model = rk.Model([rope], ends, contact=ContactSettings(friction=0.3), damping=rk.Damping(alpha=5.0))
    s = np.linspace(0.0, rope.length, 8 * rope.elements + 1)  # for the knot's shape
    chords = np.linspace(0.0, rope.length, 4 * rope.elements + 1)  # the contact's chords
    pts = model.mesh.rod_points(0, chords)
    skip = int(np.ceil(np.pi * RADIUS / (chords[1] - chords[0]))) + 1
    closest = []

    def check(state, info):
        closest.append(polyline_self_min_distance(positions(pts, state.q), skip, 4 * RADIUS))

    settings = rk.DynamicSettings(duration=duration + 0.3, fps=30, integrator="generalized_alpha", rho_inf=0.0,
                                  max_iterations=25)
    traj = rk.solve_dynamic(model, settings, on_step=check)
    first, last = (traj.sample("rope", s, frame=f).positions for f in (0, -1))
    knot = [rope_in_knot(p, rope.length) for p in (first, last)]
    print(f"\nknot: {len(traj.steps)} steps, {traj.failed_steps} cut back; closest approach {min(closest) * 1e3:.3f} mm "
          f"(2r = {2e3 * RADIUS:g} mm); determinant {knot_determinant(first)} -> {knot_determinant(last)}; rope in the "
          f"knot {knot[0]:.3f} -> {knot[1]:.3f} m; contact pairs at the end "
          f"{traj.series['contact/pairs'][-1]:g}")
    assert traj.status == "completed"
    assert len(closest) == len(traj.steps)
    assert min(closest) >= 2 * RADIUS - 1e-9
    assert knot_determinant(first) == 3 and knot_determinant(last) == 3
    assert knot[1] < 0.5 * knot[0]
    assert traj.series["contact/pairs"][-1] > 0

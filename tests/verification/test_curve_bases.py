"""Catmull-Rom and B-spline curves from a rod's samples (ropekit.bake.basis): their error
against a closed-form helix, and the curves a bake writes, read back from USD and evaluated with
the textbook basis matrices (test_usd_centerline.matrix_form), for ropes, rings and grooms; and a
groom's curves written into value clips."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd, UsdGeom

from ropekit.bake.basis import curve_points
from ropekit.bake.options import BakeOptions
from ropekit.bake.outputs import bake_usd
from ropekit.bake.sampling import RodSamples

from bake_models import pendulum, ring
from test_usd_centerline import matrix_form
from test_usd_stage import findings

# the helix r(s) = (R cos(s/k), R sin(s/k), c s/k), k = sqrt(R^2 + c^2): s is its arc length
R, C = 0.3, 0.1
K = np.hypot(R, C)
LENGTH = 2.0
T = np.linspace(0.0, 1.0, 21)  # parameters within each segment


def helix(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = s / K
    r = np.stack([R * np.cos(t), R * np.sin(t), C * t], axis=-1)
    dr = np.stack([-R * np.sin(t), R * np.cos(t), np.full_like(t, C)], axis=-1) / K
    return r, dr


def helix_samples(intervals: int) -> RodSamples:
    """The helix sampled as a bake samples a rod: evenly in arc length, r' = (1 + e) i1 with
    e = 0 and i1 the unit tangent."""
    s = np.linspace(0.0, LENGTH, intervals + 1)
    r, dr = helix(s)
    frames = np.zeros((1, len(s), 3, 3))
    frames[0, :, 0] = dr
    return RodSamples("helix", False, LENGTH, s, np.ones(len(s)), r[None], frames, np.zeros((1, len(s), 4)))


def parametric_errors(kind: str, intervals: int) -> np.ndarray:
    """Largest error per component of the curve at parameter t of segment i against the helix
    at s_i + t h (a uniform basis steps one sample interval per segment)."""
    samples = helix_samples(intervals)
    curve = matrix_form(curve_points(samples, kind)[0], kind, False, T)  # (segments, len(T), 3)
    h = LENGTH / intervals
    exact, _ = helix((np.arange(intervals)[:, None] + T[None, :]) * h)
    return np.abs(curve - exact).max(axis=(0, 1))


def test_bspline_is_the_complete_cubic_spline_within_its_error_bound():
    """The B-spline through the samples with the end derivatives h r' is the complete cubic
    spline interpolant, whose error is at most 5/384 h^4 max|f''''| per component (Hall and
    Meyer, J. Approx. Theory 16, 1976; de Boor, A Practical Guide to Splines, ch. V). For the
    helix |x''''|, |y''''| <= R / k^4 and z'''' = 0. Checked at 16 to 128 intervals, with the
    error's rate between them above 3.8 (fourth order)."""
    errors = []
    for intervals in (16, 32, 64, 128):
        h = LENGTH / intervals
        error = parametric_errors("bspline", intervals)
        bound = 5.0 / 384.0 * h**4 * R / K**4
        assert error[0] <= bound and error[1] <= bound, (intervals, error, bound)
        assert error[2] < 1e-14  # z is linear in s: reproduced to round-off
        errors.append(error[:2].max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 3.8), rates


def test_catmull_rom_converges_at_third_order_within_its_error_bound():
    """Catmull-Rom takes each interior derivative as (r_(i+1) - r_(i-1)) / 2, which differs from
    h r' by h^3 r'''(xi) / 6 (Taylor's theorem), so each segment is the cubic Hermite interpolant
    (error at most h^4 max|f''''| / 384) plus its two derivative errors times the Hermite
    tangent bases t (1 - t)^2 and t^2 (1 - t), whose magnitudes sum to t (1 - t) <= 1/4: per
    component, error <= h^4 max|f''''| / 384 + h^3 max|f'''| / 24 (the ends' derivatives are
    exact). For the helix |x'''| = R / k^3 and |x''''| = R / k^4. Checked at 16 to 128
    intervals, with rates above 2.8 (third order)."""
    errors = []
    for intervals in (16, 32, 64, 128):
        h = LENGTH / intervals
        error = parametric_errors("catmullRom", intervals)
        bound = h**4 * R / K**4 / 384.0 + h**3 * R / K**3 / 24.0
        assert error[0] <= bound and error[1] <= bound, (intervals, error, bound)
        errors.append(error[:2].max())
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 2.8), rates


@pytest.mark.parametrize("kind", ["catmullRom", "bspline"])
@pytest.mark.parametrize("model, prim", [(pendulum, "/World/rope/curve"), (ring, "/World/ring/curve")])
def test_written_curves_pass_through_the_samples(tmp_path, kind, model, prim):
    """A baked rope (open) and ring (closed) as Catmull-Rom and B-spline curves, read back with
    pxr: cubic, the basis asked for, nonperiodic or periodic; n + 2 points (a phantom beyond
    each end) open, n closed; one width per sample ("varying"); and every segment starts on the
    rod's sample at its arc length, the open curve ending on the rod's end, within the float32
    round-off of the file (coordinates about 1 m: 1e-6 m)."""
    trajectory = model()
    path = tmp_path / "curves.usda"
    bake_usd(trajectory, path, BakeOptions(curves=kind))
    stage = Usd.Stage.Open(str(path))  # held: its prims are valid only while it lives
    assert findings(stage) == []
    curves = UsdGeom.BasisCurves(stage.GetPrimAtPath(prim))
    rod = trajectory.model.rods[0]
    closed = rod.closed
    assert curves.GetTypeAttr().Get() == "cubic" and curves.GetBasisAttr().Get() == kind
    assert curves.GetWrapAttr().Get() == ("periodic" if closed else "nonperiodic")
    n = rod.elements * BakeOptions().samples + (0 if closed else 1)
    s = np.linspace(0.0, rod.length, n, endpoint=not closed)
    for frame in (0, len(trajectory) - 1):
        points = np.array(curves.GetPointsAttr().Get(float(frame)), dtype=float)
        assert len(points) == (n if closed else n + 2)
        assert len(curves.GetWidthsAttr().Get(float(frame))) == n
        assert curves.GetWidthsInterpolation() == UsdGeom.Tokens.varying
        curve = matrix_form(points, kind, closed, np.array([0.0, 1.0]))
        assert len(curve) == (n if closed else n - 1)
        expected = trajectory.sample(rod.name, s, frame=frame).positions
        np.testing.assert_allclose(curve[:, 0], expected[:len(curve)], rtol=0, atol=1e-6)
        np.testing.assert_allclose(curve[-1, 1], expected[0] if closed else expected[-1], rtol=0, atol=1e-6)


def _groom_run(tmp_path, bake: dict, name: str = "bases", frames: int = 5):
    """A 12-strand groom with 40 render strands on a sphere of radius 0.1 m, swinging under
    gravity for `frames` - 1 frames at 40 fps, baked as usda with the `bake` options."""
    from ropekit.run import run_scene
    from ropekit.scene import scene_from_dict

    doc = {"scene": {"name": name, "gravity": [0, 0, -9.81]},
           "grooms": {"hair": {"root": {"kind": "sphere", "center": [0, 0, 0], "radius": 0.1},
                               "generate": {"count": 12, "length": 0.05, "curl_radius": 0.002, "curl_turns": 1.0,
                                            "seed": 3},
                               "elements": 4, "render": {"count": 40, "seed": 1}}},
           "analysis": {"kind": "dynamic", "duration": (frames - 1) / 40, "fps": 40},
           "output": {"usd": True, "mcap": False, "bake": {"format": "usda", **bake}}}
    out = tmp_path / name
    run_scene(scene_from_dict(doc, source=str(tmp_path / f"{name}.toml")), out)
    return out / f"{name}.usda"


@pytest.mark.parametrize("kind", ["catmullRom", "bspline"])
def test_groom_curves_and_render_strands_start_at_their_roots(tmp_path, kind):
    """A groom baked as Catmull-Rom or B-spline curves, with render strands: every strand's curve
    starts at its root (the solved strand's first point) and every render strand's curve at its
    render root on the head, although the first control point of each is a phantom inside the
    head: the render strands are blended relative to their guides' roots, not to those points.
    Within the float32 round-off of the file (coordinates about 0.1 m: 1e-7 m)."""
    from ropekit.result import load_run

    stage_file = _groom_run(tmp_path, {"curves": kind})
    trajectory = load_run(stage_file.parent).trajectory
    groom = trajectory.model.grooms[0]
    roots = {"strands": np.array([trajectory.sample(name, [0.0], frame=len(trajectory) - 1).positions[0]
                                  for name in groom.rods]),
             "render": groom.render.roots}  # the head does not move
    stage = Usd.Stage.Open(str(stage_file))
    assert findings(stage) == []
    for name, expected in roots.items():
        curves = UsdGeom.BasisCurves(stage.GetPrimAtPath(f"/World/grooms/hair/{name}"))
        assert curves.GetBasisAttr().Get() == kind
        counts = np.array(curves.GetCurveVertexCountsAttr().Get())
        assert len(counts) == len(expected) and np.all(counts == 4 * BakeOptions().samples + 1 + 2)
        code = curves.GetPointsAttr().GetTimeSamples()[-1]
        points = np.array(curves.GetPointsAttr().Get(code), dtype=float).reshape(len(counts), counts[0], 3)
        starts = np.array([matrix_form(p, kind, False, np.array([0.0]))[0, 0] for p in points])
        np.testing.assert_allclose(starts, expected, rtol=0, atol=1e-7)
        assert np.all(np.linalg.norm(points[:, 0], axis=1) < np.linalg.norm(expected, axis=1) - 1e-4)


def test_groom_curves_in_value_clips_resolve_to_the_same_samples(tmp_path):
    """With `clip_frames = 2`, a groom's strands and render strands keep their time samples in
    value-clip layers beside the stage (5 frames: 3 layers and a manifest per prim), none in
    the stage itself; read through the clips, every point and extent at every time code is the
    same as in the stage baked without clips, to the bit, and both stages validate."""
    plain = _groom_run(tmp_path, {}, "plain")
    clipped = _groom_run(tmp_path, {"clip_frames": 2}, "clipped")
    folder = clipped.parent / "clipped_clips"
    for prim in ("strands", "render"):
        base = f"World.grooms.hair.{prim}"
        assert sorted(p.name for p in folder.glob(f"{base}.*")) == \
            [f"{base}.{k:04d}.usdc" for k in range(3)] + [f"{base}.manifest.usda"]
    a, b = Usd.Stage.Open(str(plain)), Usd.Stage.Open(str(clipped))
    assert findings(a) == [] and findings(b) == []
    for prim in ("strands", "render"):
        path = f"/World/grooms/hair/{prim}"
        root = b.GetRootLayer().GetAttributeAtPath(f"{path}.points")
        assert root is not None and not root.HasInfo("timeSamples")  # the samples are in the clips
        for name in ("points", "extent"):
            x, y = a.GetPrimAtPath(path).GetAttribute(name), b.GetPrimAtPath(path).GetAttribute(name)
            assert x.GetTimeSamples() == y.GetTimeSamples() and len(x.GetTimeSamples()) == 5
            for t in x.GetTimeSamples():
                assert np.array_equal(np.array(x.Get(t)), np.array(y.Get(t)))


def test_a_usdz_with_value_clips_is_the_same_bytes_every_time(tmp_path):
    """A groom's result baked twice into .usdz packages with `clip_frames = 2` gives the same
    bytes (the clips' layers are packed with pinned modification times, as the stage is), and the
    packaged stage reads every render strand point through its clips."""
    import time

    from ropekit.result import load_run

    trajectory = load_run(_groom_run(tmp_path, {}, "plain").parent).trajectory
    options = BakeOptions(format="usdz", clip_frames=2)
    packages = []
    for name in ("first", "second"):
        path = tmp_path / name / "groom.usdz"
        path.parent.mkdir()
        bake_usd(trajectory, path, options, fps=40.0)
        packages.append(path.read_bytes())
        time.sleep(1.1)  # a later second: unpinned modification times would differ
    assert packages[0] == packages[1]
    stage = Usd.Stage.Open(str(tmp_path / "first" / "groom.usdz"))
    points = stage.GetPrimAtPath("/World/grooms/hair/render").GetAttribute("points")
    assert points.GetTimeSamples() == [0.0, 1.0, 2.0, 3.0, 4.0] and points.Get(4.0) is not None

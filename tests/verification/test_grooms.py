"""Grooms: strands rooted on a surface, solved together, tracking the surface's motion, read from
and written back to USD as one BasisCurves prim, and render strands blended from guides."""

from __future__ import annotations

import numpy as np
import pytest

from ropekit.model import Model
from ropekit.model.colliders import Sphere
from ropekit.model.groom import (
    DEFAULT_WIDTH, Generate, Groom, RootSurface, generate, groom_rods, interpolate, render_strands,
)
from ropekit.model.motion import Spin
from ropekit.solvers.dynamic import DynamicSettings, solve_dynamic
from ropekit.solvers.static import StaticSettings, solve_static

RADIUS = 0.1


def head(motion=None) -> RootSurface:
    vertices, faces = Sphere(center=[0, 0, 0], radius=RADIUS).surface(1.0)
    return RootSurface(vertices, faces, motion, origin=np.zeros(3))


def groom_model(surface: RootSurface, count: int, length: float, gravity, elements: int = 6, **generate_args):
    strands = generate(surface, Generate(count, length, seed=5, **generate_args), points_per_strand=4 * elements + 1)
    rods, clamps, widths = groom_rods("hair", strands, 2 * DEFAULT_WIDTH, surface, elements)
    groom = Groom("hair", tuple(r.name for r in rods), widths, surface)
    return Model(rods, clamps, gravity=gravity, grooms=(groom,)), rods, clamps


def test_a_strand_of_the_groom_is_the_same_rod_solved_alone():
    """Strands without contact are independent: the groom's static equilibrium under gravity,
    strand by strand, is each rod's own equilibrium (tolerance 1e-8 of the strand length; both
    solves converge to a residual 1e-12 of the load scale)."""
    model, rods, clamps = groom_model(head(), 8, 0.12, [0, 0, -9.81], curl_radius=0.004, curl_turns=1.5)
    settings = StaticSettings(load_steps=4, residual_tolerance=1e-12)
    together = solve_static(model, settings)
    sag = []
    for k in (0, 3, 7):
        alone = solve_static(Model([rods[k]], [clamps[k]], gravity=[0, 0, -9.81]), settings)
        a = together.sample(rods[k].name).positions
        b = alone.sample(rods[k].name).positions
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-8 * 0.12)
        sag.append(np.max(np.abs(a - rods[k].centerline.evaluate(together.sample(rods[k].name).s).positions)))
    assert min(sag) > 1e-4  # gravity did bend them: the comparison is not of rest shapes


def test_roots_track_a_rigidly_turning_head():
    """No gravity; the head turns about z through its centre, its speed rising smoothly from rest
    to 4 rad/s and back to rest in 0.5 s (67 degrees). Every strand turns rigidly with it,
    up to its inertial bending: a cantilever under its own tangential acceleration alpha r bends
    by q L^4 / (8 EI), q = rho A alpha r (quasi-static: the strands' first frequency, 9 Hz, is
    well above the motion's 2 Hz); the test allows three times that, with alpha the largest
    angular acceleration and r = R + L. A root that kept its rest orientation would be off by
    about L sin 67 = 0.92 L."""
    motion = Spin([0, 0, 1], times=[0.0, 0.25, 0.5, 1.0], omega=[0.0, 4.0, 0.0, 0.0])
    model, rods, _ = groom_model(head(motion), 6, 0.06, [0, 0, 0], elements=4)
    settings = DynamicSettings(duration=0.75, fps=8, dt=0.005, integrator="generalized_alpha", rho_inf=0.5)
    result = solve_dynamic(model, settings)
    rod = rods[0]
    t = np.linspace(0.0, 0.5, 2001)
    alpha = np.max(np.abs(np.gradient(np.gradient([motion.angle(x) for x in t], t), t)))
    section, material = rod.section, rod.material
    q = material.density * section.area * alpha * (RADIUS + rod.length)
    bound = 3.0 * q * rod.length**4 / (8.0 * material.youngs_modulus * section.i2)
    assert bound < 0.2 * rod.length  # a real test: far below a wrong root's 0.92 L
    assert 60 < np.degrees(motion.angle(0.75)) < 70
    worst = 0.0
    for frame in range(len(result)):
        rotation = motion.matrix(float(result.time[frame]))
        for rod in rods:
            f = result.sample(rod.name, frame=frame)
            rigid = rod.centerline.evaluate(f.s).positions @ rotation.T
            worst = max(worst, np.max(np.linalg.norm(f.positions - rigid, axis=1)))
    assert worst < bound, (worst, bound)


def test_render_strands_stay_between_their_guides():
    """Each render strand's shape (points relative to its root) is a convex blend of its three
    guides' shapes: component by component between the smallest and largest of them, with
    weights in [0, 1] summing to 1, its nearest guide among the three, and its root on the
    surface."""
    surface = head()
    model, rods, _ = groom_model(surface, 40, 0.08, [0, 0, -9.81], elements=4, length_spread=0.3)
    result = solve_static(model, StaticSettings(load_steps=2))
    guides = np.stack([result.sample(r.name).positions for r in rods])
    render = render_strands(surface, guides[:, 0], 300, seed=2)
    assert np.all(render.weights >= 0) and np.allclose(render.weights.sum(axis=1), 1.0)
    triangles = surface.mesh().triangles
    import trimesh

    for root in render.roots[:50]:  # on the surface's triangles
        on = trimesh.triangles.closest_point(triangles, np.repeat(root[None], len(triangles), axis=0))
        assert np.min(np.linalg.norm(on - root, axis=1)) < 1e-12
    strands = interpolate(render, guides, render.roots)
    shapes = strands - strands[:, :1]
    theirs = (guides - guides[:, :1])[render.guides]  # (R, 3, n, 3)
    assert np.all(shapes >= theirs.min(axis=1) - 1e-12) and np.all(shapes <= theirs.max(axis=1) + 1e-12)
    nearest = np.argmin(np.linalg.norm(guides[None, :, 0] - render.roots[:, None], axis=2), axis=1)
    assert np.all(np.any(render.guides == nearest[:, None], axis=1))  # the nearest guide is one of the three


def _write_groom_usd(path, basis: str) -> None:
    """Three helical strands (linear: 13 vertices; cubic Bezier: a C1 chain of 3 segments) with
    per-vertex widths 1e-4, 2e-4 and 3e-4 m, on a metre, Z-up stage."""
    from pxr import Usd, UsdGeom, Vt

    s = np.linspace(0, 1, 13 if basis == "linear" else 10)
    roots = np.array([[0.0, 0.0, RADIUS], [0.02, 0.0, RADIUS - 0.002], [0.0, 0.02, RADIUS - 0.002]])
    strands = [root + np.stack([0.004 * np.cos(4 * s + k) - 0.004 * np.cos(k), 0.004 * np.sin(4 * s + k)
                                - 0.004 * np.sin(k), 0.06 * s], axis=1) for k, root in enumerate(roots)]
    if basis == "bezier":
        strands = [np.vstack([p[0], p[1], p[2], p[3], 2 * p[3] - p[2], p[5], p[6], 2 * p[6] - p[5], p[8], p[9]])
                   for p in strands]
    widths = [np.full(len(p), 1e-4 * (1 + k)) for k, p in enumerate(strands)]
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    curves = UsdGeom.BasisCurves.Define(stage, "/groom")
    curves.CreateTypeAttr("linear" if basis == "linear" else "cubic")
    curves.CreateBasisAttr("bezier")
    curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.vstack(strands).astype(np.float32)))
    curves.CreateCurveVertexCountsAttr([len(p) for p in strands])
    curves.CreateWidthsAttr(Vt.FloatArray.FromNumpy(np.concatenate(widths).astype(np.float32)))
    curves.SetWidthsInterpolation(UsdGeom.Tokens.vertex)
    stage.Save()


def _round_trip(tmp_path, source, elements: int):
    """The groom of `source` solved with no load (static) and baked; its strands read back."""
    from ropekit.run import run_scene
    from ropekit.scene import scene_from_dict
    from ropekit.usd import read_curves

    doc = {"grooms": {"hair": {"curves": {"file": str(source), "prim": "/groom"},
                               "root": {"kind": "sphere", "center": [0, 0, 0], "radius": RADIUS},
                               "elements": elements}},
           "output": {"usd": True, "mcap": False, "bake": {"format": "usda", "curves": "linear", "samples": 4}}}
    scene = scene_from_dict(doc, source=str(tmp_path / "groom.toml"))
    out = tmp_path / f"out{elements}"
    run_scene(scene, out)
    return read_curves(out / f"{scene.output.usd_name}.usda", "/World/grooms/hair/strands")


def test_usd_round_trip_of_cubic_strands(tmp_path):
    """Cubic Bezier strands read from a BasisCurves prim, solved for no load and written back,
    keep their widths, ends and shape: the rods' reference curves are the Bezier chains
    themselves (displacements are what the elements interpolate), so the written points lie on
    the input curves to the float32 round-off of the files (coordinates about 0.1 m: 2e-8 m)."""
    from ropekit.usd import read_curves

    source = tmp_path / "groom.usda"
    _write_groom_usd(source, "bezier")
    original, _ = read_curves(source, "/groom")
    read, widths = _round_trip(tmp_path, source, 6)
    assert len(read) == 3
    for k, (back, given) in enumerate(zip(read, original)):
        np.testing.assert_allclose(widths[k], 1e-4 * (1 + k), rtol=1e-6)
        np.testing.assert_allclose(back.points[[0, -1]], given.points[[0, -1]], atol=2e-8)
        assert _distance(back.points, _dense(given)).max() < 2e-8


def test_usd_round_trip_of_linear_strands(tmp_path):
    """Linear strands are read as the smooth curve through their vertices: solved for no load and
    written back, they keep their widths and ends, and the written curve and the input polyline
    stay within 1.25 times the chords' sagitta, h^2 kappa / 8, of each other (both ways)."""
    from ropekit.usd import read_curves

    source = tmp_path / "groom.usda"
    _write_groom_usd(source, "linear")
    original, _ = read_curves(source, "/groom")
    read, widths = _round_trip(tmp_path, source, 12)
    for k, (back, given) in enumerate(zip(read, original)):
        np.testing.assert_allclose(widths[k], 1e-4 * (1 + k), rtol=1e-6)
        np.testing.assert_allclose(back.points[[0, -1]], given.points[[0, -1]], atol=1e-7)
        chords = np.diff(given.points, axis=0)
        h = np.linalg.norm(chords, axis=1)
        turn = np.arccos(np.clip(np.sum(chords[1:] * chords[:-1], axis=1) / (h[1:] * h[:-1]), -1, 1))
        sagitta = h.max() ** 2 * np.max(turn / h[1:]) / 8.0
        assert sagitta < 1e-3 * 0.06
        assert _distance(back.points, given.points).max() < 1.25 * sagitta
        assert _distance(given.points, back.points).max() < 1.25 * sagitta


def _distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Each point's distance to a polyline (its nearest segment)."""
    a, b = polyline[:-1], polyline[1:]
    keep = np.linalg.norm(b - a, axis=1) > 0  # the joints of _dense repeat a point
    a, b = a[keep], b[keep]
    ab = b - a
    u = np.clip(np.einsum("psc,sc->ps", points[:, None] - a[None], ab) / np.sum(ab * ab, axis=1), 0.0, 1.0)
    return np.min(np.linalg.norm(points[:, None] - (a[None] + u[..., None] * ab[None]), axis=2), axis=1)


def _dense(curve, per_segment: int = 2000) -> np.ndarray:
    """Points closely along a curve of read_curves (linear or cubic Bezier)."""
    p = curve.points
    if curve.kind == "linear":
        u = np.linspace(0, 1, per_segment)[:, None]
        return np.vstack([a + u * (b - a) for a, b in zip(p[:-1], p[1:])])
    u = np.linspace(0, 1, per_segment)[:, None]
    out = []
    for i in range(0, len(p) - 1, 3):
        a, b, c, d = p[i:i + 4]
        out.append((1 - u) ** 3 * a + 3 * (1 - u) ** 2 * u * b + 3 * (1 - u) * u**2 * c + u**3 * d)
    return np.vstack(out)


def _point_cache(path, scale_z=None) -> np.ndarray:
    """A USD Mesh of the head turning about z by 60 (3 tau^2 - 2 tau^3) degrees over 0.5 s, keyed
    at 24 frames per second; with `scale_z`, it also stretches along z by up to that factor.
    Returns the key times [s]."""
    from pxr import Usd, UsdGeom, Vt

    vertices, faces = Sphere(center=[0, 0, 0], radius=RADIUS).surface(1.0)
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetTimeCodesPerSecond(24)
    mesh = UsdGeom.Mesh.Define(stage, "/head")
    mesh.CreateFaceVertexCountsAttr([3] * len(faces))
    mesh.CreateFaceVertexIndicesAttr(faces.ravel().tolist())
    points = mesh.CreatePointsAttr()
    for k in range(13):
        tau = k / 12
        angle = np.radians(60.0) * (3 * tau**2 - 2 * tau**3)
        c, s = np.cos(angle), np.sin(angle)
        turned = vertices @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
        if scale_z is not None:
            turned = turned * [1.0, 1.0, 1.0 + (scale_z - 1.0) * tau]
        points.Set(Vt.Vec3fArray.FromNumpy(turned.astype(np.float32)), Usd.TimeCode(k))
    stage.Save()
    return np.arange(13) / 24


@pytest.mark.parametrize("scale_z", [None, 1.3])
def test_roots_follow_a_point_cached_surface(tmp_path, scale_z):
    """A groom rooted on a USD point cache (the head turning, and also stretching): at every key
    time each root sits at the barycentric blend of its triangle's cached corners and its root
    tangent is the rest tangent turned with the triangle's frame (to 1e-9: the clamps hold them
    exactly at the keys, the solver converges to 1e-12)."""
    from ropekit.scene import scene_from_dict
    from ropekit.usd import read_mesh

    path = tmp_path / "head.usda"
    times = _point_cache(path, scale_z)
    doc = {"scene": {"gravity": [0, 0, 0]},
           "grooms": {"hair": {"root": {"kind": "usd", "file": str(path), "prim": "/head"},
                               "generate": {"count": 5, "length": 0.05, "seed": 2}, "elements": 3,
                               "width": 2e-4}},
           "analysis": {"kind": "dynamic", "duration": 0.5, "fps": 24, "dt": 1 / 240, "adaptive": False,
                        "integrator": "generalized_alpha", "rho_inf": 0.5}}
    scene = scene_from_dict(doc, source=str(tmp_path / "groom.toml"))
    result = solve_dynamic(scene.model, scene.analysis.settings)
    np.testing.assert_allclose(result.time, times, atol=1e-12)
    surface = scene.model.grooms[0].surface
    cache = read_mesh(path, "/head")
    for rod in scene.model.rods:
        rest = rod.centerline.evaluate(np.zeros(1))
        faces, bary = surface._attachment(rest.positions)
        corners = cache.vertices[:, surface.faces[faces[0]]]  # (T, 3, 3)
        frames = np.stack([_frame_of(c) for c in corners])
        for k in range(len(times)):
            f = result.sample(rod.name, [0.0], frame=k)
            np.testing.assert_allclose(f.positions[0], bary[0] @ corners[k], atol=1e-9)
            turned = frames[k].T @ frames[0] @ rest.frames[0, 0]
            np.testing.assert_allclose(f.frames[0, 0], turned, atol=1e-9)


def _frame_of(corners: np.ndarray) -> np.ndarray:
    e1 = corners[1] - corners[0]
    n = np.cross(e1, corners[2] - corners[0])
    e1, n = e1 / np.linalg.norm(e1), n / np.linalg.norm(n)
    return np.stack([e1, np.cross(n, e1), n])


def test_a_groom_run_folder_bakes_again_from_anywhere(tmp_path, monkeypatch):
    """scene.json names the groom's files by absolute path: `ropekit bake` of the run folder
    works from another working directory and writes the same strands."""
    from ropekit.cli import main
    from ropekit.usd import read_curves

    (tmp_path / "scene").mkdir()
    _write_groom_usd(tmp_path / "scene" / "groom.usda", "linear")
    (tmp_path / "scene" / "groom.toml").write_text(
        '[grooms.hair]\ncurves = { file = "groom.usda", prim = "/groom" }\n'
        f'root = {{ kind = "sphere", center = [0, 0, 0], radius = {RADIUS} }}\nelements = 4\n'
        '[output]\nusd = true\nmcap = false\n')
    monkeypatch.chdir(tmp_path / "scene")
    assert main(["run", "groom.toml", "-o", str(tmp_path / "run"), "-q"]) == 0
    monkeypatch.chdir(tmp_path)
    assert main(["bake", str(tmp_path / "run"), "-o", str(tmp_path / "again.usda"), "-q"]) == 0
    first, _ = read_curves(tmp_path / "run" / "groom.usdc", "/World/grooms/hair/strands")
    again, _ = read_curves(tmp_path / "again.usda", "/World/grooms/hair/strands")
    assert len(again) == 3 and all(np.array_equal(a.points, b.points) for a, b in zip(first, again))


def test_the_default_stretch_scale_converges_faster_to_the_same_strand():
    """A curly 100-micrometre strand (1000 diameters long) hanging from a still head: with the
    grooms' default stretch_scale s (EA / 100) and unscaled, the 96-element tips differ by no
    more than the scaled strand's extra stretch under its own weight, at most rho g L^2 / (s E)
    (4e-6 m, 4e-5 of the strand; the difference is the same at 192 elements), while at 12
    elements the scaled strand's tip is at least 10 times closer to its converged position
    (membrane locking, see test_elastica.test_stretch_scale_relieves_membrane_locking)."""
    from ropekit.model.groom import STRETCH_SCALE

    surface = head()
    strand = generate(surface, Generate(1, 0.1, curl_radius=0.003, curl_turns=1.0, seed=4), points_per_strand=49)

    def tip(elements: int, scale: float) -> np.ndarray:
        rods, clamps, widths = groom_rods("hair", strand, 1e-4, surface, elements, stretch_scale=scale)
        result = solve_static(Model(rods, clamps, gravity=[0, 0, -9.81]), StaticSettings(load_steps=20))
        return result.sample(rods[0].name).positions[-1]

    fine = {scale: tip(96, scale) for scale in (1.0, STRETCH_SCALE)}
    keratin = groom_rods("hair", strand, 1e-4, surface, 1)[0][0].material
    stretch = keratin.density * 9.81 * 0.1**2 / (STRETCH_SCALE * keratin.youngs_modulus)
    assert np.linalg.norm(fine[1.0] - fine[STRETCH_SCALE]) < stretch
    coarse = {scale: np.linalg.norm(tip(12, scale) - fine[scale]) for scale in (1.0, STRETCH_SCALE)}
    assert coarse[STRETCH_SCALE] < coarse[1.0] / 10.0, coarse

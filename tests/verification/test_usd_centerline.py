"""Reference centerlines read from USD BasisCurves prims: round trips through written stages,
curves authored the way DCC tools store them (other bases, units, up axes, transforms), and the
errors a scene gets for bad files and prims."""

from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Usd, UsdGeom, Vt

import ropekit as rk
from ropekit.bake.options import BakeOptions
from ropekit.bake.outputs import bake_scene, bake_usd
from ropekit.errors import SceneError
from ropekit.fem.shape import gauss
from ropekit.model.bezier import BezierCurve, bezier_from_basis
from ropekit.scene import load_scene
from ropekit.usd import centerline_from_usd

from bake_models import pendulum, ring
from test_usd_stage import findings


def distances(points: np.ndarray, centerline) -> np.ndarray:
    """Distance of each point (n, 3) to the centerline: nearest of 20001 samples, then Newton
    steps on the arc length (sigma += (p - R) . ix)."""
    table = np.linspace(0.0, centerline.length, 20001)
    curve = centerline.evaluate(table).positions
    nearest = np.argmin(np.linalg.norm(points[:, None, :] - curve[None, ::10, :], axis=2), axis=1) * 10
    sigma = table[nearest]
    for _ in range(4):
        c = centerline.evaluate(sigma)
        step = np.einsum("ij,ij->i", points - c.positions, c.frames[:, 0])
        sigma = sigma + step if centerline.closed else np.clip(sigma + step, 0.0, centerline.length)
    return np.linalg.norm(points - centerline.evaluate(sigma).positions, axis=1)


def deformed_length(trajectory, rod: str, frame: int) -> float:
    """Arc length of the deformed centerline, int (1 + e) ds by 5-point Gauss per element."""
    r = trajectory.model.rods[trajectory.model.rod_index(rod)]
    x, w = gauss(5)
    h = r.length / r.elements
    s = ((np.arange(r.elements)[:, None] + x[None, :]) * h).ravel()
    e = trajectory.sample(rod, s, frame=frame).strains[:, 0]
    return float(np.sum((1.0 + e) * np.tile(w, r.elements)) * h)


@pytest.mark.parametrize("up_axis, meters_per_unit", [("Z", 1.0), ("Y", 0.01)])
def test_round_trip_of_a_simulated_frame(tmp_path, up_axis, meters_per_unit):
    """The last frame of the swinging rope (straight reference: the written Bezier chain is the
    element interpolation), written as BasisCurves (Z up in metres, or Y up in centimetres) and read
    back as a centerline: 2001 points of the simulated centerline lie within 1e-6 m of it, its ends
    are the rod's ends and its length is the deformed length, both within 1e-6 m."""
    trajectory = pendulum()
    path = tmp_path / "rope.usdc"
    bake_usd(trajectory, path, BakeOptions(up_axis=up_axis, meters_per_unit=meters_per_unit), fps=60.0)
    last = len(trajectory) - 1
    centerline = centerline_from_usd(path, "/World/rope/curve", time=float(last))
    assert isinstance(centerline, BezierCurve) and not centerline.closed
    original = trajectory.sample("rope", np.linspace(0.0, 1.0, 2001), frame=last).positions
    assert distances(original, centerline).max() < 1e-6
    ends = centerline.evaluate([0.0, centerline.length]).positions
    np.testing.assert_allclose(ends, original[[0, -1]], rtol=0, atol=1e-6)
    assert centerline.length == pytest.approx(deformed_length(trajectory, "rope", last), abs=1e-6)


def test_round_trip_of_a_ring(tmp_path):
    """The ring at its reference (load factor 0), written as a periodic Bezier chain (4 segments per
    element) and read back: a closed centerline within 1e-6 m of the circle, of length 2 pi R
    within 1e-6 m."""
    trajectory = ring()
    bake_usd(trajectory, tmp_path / "ring.usda", BakeOptions())
    centerline = centerline_from_usd(tmp_path / "ring.usda", "/World/ring/curve", time=0.0, up=(0, 1, 0))
    assert centerline.closed
    circle = trajectory.model.rods[0].centerline
    original = circle.evaluate(np.linspace(0.0, circle.length, 2000, endpoint=False)).positions
    assert distances(original, centerline).max() < 1e-6
    assert centerline.length == pytest.approx(2 * np.pi * 0.5, abs=1e-6)


def author_curve(path, points, kind="cubic", basis="bezier", wrap="nonperiodic", up_axis="Z",
                 meters_per_unit=1.0, translate=(0.0, 0.0, 0.0), prim="/World/drawn/curve"):
    """A stage as a DCC tool might write it: a BasisCurves prim under a translated Xform."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, up_axis)
    UsdGeom.SetStageMetersPerUnit(stage, meters_per_unit)
    parent = UsdGeom.Xform.Define(stage, prim.rsplit("/", 1)[0])
    parent.AddTranslateOp().Set(Gf.Vec3d(*translate))
    curves = UsdGeom.BasisCurves.Define(stage, prim)
    curves.CreateTypeAttr(kind)
    curves.CreateBasisAttr(basis)
    curves.CreateWrapAttr(wrap)
    curves.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(points, dtype=np.float32)))
    curves.CreateCurveVertexCountsAttr([len(points)])
    stage.GetRootLayer().Save()
    return np.asarray(points, dtype=np.float32).astype(float)


BSPLINE = 1 / 6 * np.array([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 0, 3, 0], [1, 4, 1, 0]], dtype=float)
CATMULL_ROM = 1 / 2 * np.array([[-1, 3, -3, 1], [2, -5, 4, -1], [-1, 0, 1, 0], [0, 2, 0, 0]], dtype=float)
BEZIER = np.array([[-1, 3, -3, 1], [3, -6, 3, 0], [-3, 3, 0, 0], [1, 0, 0, 0]], dtype=float)


def matrix_form(points, basis, periodic, t):
    """p(t) = [t^3 t^2 t 1] M P of every segment at parameters t (the textbook basis matrices)."""
    m = {"bspline": BSPLINE, "catmullRom": CATMULL_ROM, "bezier": BEZIER}[basis]
    n = len(points)
    step = 3 if basis == "bezier" else 1
    count = (n // 3 if periodic else (n - 1) // 3) if basis == "bezier" else (n if periodic else n - 3)
    powers = np.stack([t**3, t**2, t, np.ones_like(t)], axis=1)
    out = []
    for k in range(count):
        p = points[(step * k + np.arange(4)) % n]
        out.append(powers @ m @ p)
    return np.array(out)  # (segments, len(t), 3)


@pytest.mark.parametrize("basis", ["bspline", "catmullRom"])
@pytest.mark.parametrize("periodic", [False, True])
def test_other_bases_convert_exactly(basis, periodic):
    """bezier_from_basis against the textbook matrix form: both are cubics per segment, so agreeing
    at t = 0, 1/3, 2/3, 1 of every segment means the same curve. Tolerance 1e-14."""
    rng = np.random.default_rng(4)
    points = rng.normal(size=(7, 3))
    control = bezier_from_basis(points, basis, periodic)
    t = np.array([0.0, 1 / 3, 2 / 3, 1.0])
    np.testing.assert_allclose(matrix_form(control, "bezier", periodic, t), matrix_form(points, basis, periodic, t),
                               rtol=0, atol=1e-14)


def test_a_drawn_curve_loads_simulates_and_bakes(tmp_path):
    """A B-spline drawn Y up in centimetres under a translated Xform: the scene's rod follows the
    curve in metres, Z up, transform applied (the control points converted, then the matrix form:
    distances below 1e-6 m), and the run solves and bakes back into a stage that validates."""
    drawn = np.array([[0, 0, 0], [20, 5, 0], [40, 0, 10], [60, -5, 10], [80, 0, 0], [100, 5, 0]], dtype=float)
    raw = author_curve(tmp_path / "drawn.usda", drawn, basis="bspline", up_axis="Y", meters_per_unit=0.01,
                       translate=(10.0, 20.0, 30.0))
    (tmp_path / "scene.toml").write_text('''
[materials.cord]
youngs_modulus = 1e8
poisson_ratio = 0.4
density = 1100

[rods.cord]
material = "cord"
elements = 10
section = { shape = "circle", diameter = 0.008 }
centerline = { kind = "usd", file = "drawn.usda", prim = "/World/drawn/curve", up = [0, 1, 0] }

[[constraints]]
kind = "clamp"
rod = "cord"
at = "start"

[scene]
gravity = [0, 0, -9.81]

[analysis]
load_steps = 2

[output]
usd = true
''')
    scene = load_scene(tmp_path / "scene.toml")
    centerline = scene.model.rods[0].centerline
    # Y up -> Z up: (x, y, z) -> (x, -z, y); centimetres -> metres
    world = (raw + [10.0, 20.0, 30.0]) * 0.01
    expected = np.stack([world[:, 0], -world[:, 2], world[:, 1]], axis=1)
    curve = matrix_form(expected, "bspline", False, np.linspace(0.0, 1.0, 11)).reshape(-1, 3)
    assert distances(curve, centerline).max() < 1e-6
    assert scene.document["rods"]["cord"]["centerline"]["file"] == str(tmp_path / "drawn.usda")

    trajectory = rk.solve_static(scene.model, scene.analysis.settings)
    path = bake_scene(tmp_path, scene, trajectory)
    stage = Usd.Stage.Open(str(path))
    assert findings(stage) == []
    start = np.array(stage.GetPrimAtPath("/World/cord/curve").GetAttribute("points").Get(0)[0])
    np.testing.assert_allclose(start, centerline.evaluate([0.0]).positions[0], atol=1e-7)  # load factor 0


SCENE = '''
[materials.cord]
youngs_modulus = 1e8
poisson_ratio = 0.4
density = 1100

[rods.cord]
material = "cord"
elements = 4
section = {{ shape = "circle", diameter = 0.008 }}
centerline = {{ kind = "usd", file = "{file}", prim = "{prim}"{extra} }}
'''


def _load(tmp_path, file="drawn.usda", prim="/World/drawn/curve", extra=""):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE.format(file=file, prim=prim, extra=extra))
    return load_scene(path)


SMOOTH = [[0, 0, 0], [1, 0, 0], [2, 1, 0], [3, 1, 0]]


def author_mesh(path, prim):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.Mesh.Define(stage, prim)
    stage.GetRootLayer().Save()


@pytest.mark.parametrize("setup, key, message", [
    (lambda d: None, "file", "no such file"),
    (lambda d: (d / "drawn.usda").write_text("#usda 1.0\n(\n  this is not usd\n"), "file", "cannot open"),
    (lambda d: author_curve(d / "drawn.usda", SMOOTH, prim="/World/other/curve"), "prim",
     "no prim '/World/drawn/curve'"),
    (lambda d: author_mesh(d / "drawn.usda", "/World/drawn/curve"), "prim", "is a Mesh, not a BasisCurves"),
    (lambda d: author_curve(d / "drawn.usda", [[0, 0, 0], [0, 0, 0], [2, 1, 0], [3, 1, 0]]), "curve",
     "handle of Bezier segment 0 has zero length"),
    (lambda d: author_curve(d / "drawn.usda", [[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [3, 1, 0], [3, 2, 0],
                                              [3, 3, 0]]), "curve", "corner at the end of segment 0"),
    (lambda d: author_curve(d / "drawn.usda", SMOOTH, wrap="pinned"), "prim", "pinned curves are not supported"),
])
def test_bad_usd_centerlines(tmp_path, setup, key, message):
    """Each problem is one SceneError naming the scene file and the key at fault."""
    setup(tmp_path)
    with pytest.raises(SceneError) as info:
        _load(tmp_path)
    text = str(info.value)
    assert text.startswith(f"{tmp_path / 'scene.toml'}: rods.cord.centerline.{key}: "), text
    assert message in text and "\n" not in text


def test_bad_curve_index_and_prim_path(tmp_path):
    author_curve(tmp_path / "drawn.usda", SMOOTH)
    with pytest.raises(SceneError, match=r"centerline\.curve: .*has 1 curve; there is no curve 2"):
        _load(tmp_path, extra=", curve = 2")
    with pytest.raises(SceneError, match=r"centerline\.prim: 'World/drawn' is not an absolute prim path"):
        _load(tmp_path, prim="World/drawn")
    with pytest.raises(SceneError, match=r"centerline\.curve: must be an integer >= 0, got -1"):
        _load(tmp_path, extra=", curve = -1")


def test_linear_curves_become_smooth_curves_through_their_points(tmp_path):
    """A linear BasisCurves (a polyline) is taken as the smooth Curve through its points: the
    points lie on the centerline (within 1e-9 m)."""
    points = author_curve(tmp_path / "drawn.usda", [[0, 0, 0], [1, 0.2, 0], [2, 0.0, 0.3], [3, 0.4, 0.3]],
                          kind="linear")
    scene = _load(tmp_path)
    centerline = scene.model.rods[0].centerline
    assert type(centerline) is rk.Curve
    assert distances(points, centerline).max() < 1e-9

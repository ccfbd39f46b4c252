"""USD stages written by the bake, read back with usd-core (pxr).

Policy: every stage passes all of usd-core's registered validators with no finding at all, and
these tests check what the validators do not (joint indices, weight sums, a time sample on every
frame). Geometry read back is compared with the simulation through an independent path
(Trajectory.sample, or usd-core's own skinning), each test naming its reference and tolerance.
"""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
import trimesh
from pxr import Usd, UsdGeom, UsdSkel, UsdValidation

import ropekit as rk
from ropekit.bake.options import BakeOptions
from ropekit.bake.outputs import bake_usd
from ropekit.bake.rods import bake_rods
from ropekit.bake.sampling import evaluate_bezier, sample_arc_lengths
from ropekit.bake.timing import timing
from ropekit.bake.tube import sweep
from ropekit.errors import BakeError
from ropekit.trajectory import Trajectory
from ropekit.usd import write_stage

from bake_models import bent_twisted, pendulum, ring

EPS32 = float(np.finfo(np.float32).eps)
Z_TO_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def findings(stage) -> list[str]:
    """Everything usd-core's registered validators report about `stage` (errors and warnings)."""
    context = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    return [f"{e.GetName()}: {e.GetMessage()}" for e in context.Validate(stage)]


def open_stage(path):
    stage = Usd.Stage.Open(str(path))
    assert stage is not None
    return stage


def check_beyond_validators(stage, codes) -> None:
    """Joint indices in range, weights summing to 1, and every time-sampled attribute sampled on
    exactly the stage's frames."""
    sampled = 0
    for prim in stage.Traverse():
        if prim.IsA(UsdGeom.Mesh) and prim.HasAPI(UsdSkel.BindingAPI):
            binding = UsdSkel.BindingAPI(prim)
            (target,) = binding.GetSkeletonRel().GetTargets()
            count = len(UsdSkel.Skeleton(stage.GetPrimAtPath(target)).GetJointsAttr().Get())
            indices = np.array(binding.GetJointIndicesPrimvar().Get())
            weights = np.array(binding.GetJointWeightsPrimvar().Get()).reshape(-1, 2)
            points = len(UsdGeom.Mesh(prim).GetPointsAttr().Get())
            assert binding.GetJointIndicesPrimvar().GetElementSize() == 2
            assert len(indices) == 2 * points and len(weights) == points
            assert indices.min() >= 0 and indices.max() < count
            np.testing.assert_allclose(weights.sum(axis=1), 1.0, rtol=0, atol=1e-6)
        for attribute in prim.GetAttributes():
            samples = attribute.GetTimeSamples()
            if samples:
                sampled += 1
                assert samples == list(codes), attribute.GetPath()
    assert sampled > 0


VARIANTS = {
    "pendulum usda": (pendulum, "usda", dict()),
    "pendulum usdc all": (pendulum, "usdc", dict(mesh=True, stripes=True, curves="linear", sides=7)),
    "ring nodes Y cm": (ring, "usdc", dict(mesh=True, joints="nodes", up_axis="Y", meters_per_unit=0.01)),
    "bent usdz": (bent_twisted, "usdz", dict(mesh=True, stripes=True, samples=2)),
}


@pytest.mark.parametrize("name", VARIANTS)
def test_stages_validate(tmp_path, name):
    """All registered validators: no findings. Plus check_beyond_validators."""
    model, ext, options = VARIANTS[name]
    trajectory = model()
    path = tmp_path / f"stage.{ext}"
    bake_usd(trajectory, path, BakeOptions(**options), fps=60.0)
    stage = open_stage(path)
    assert findings(stage) == []
    check_beyond_validators(stage, timing(trajectory, 60.0).codes)


def test_stage_metadata(tmp_path):
    trajectory = pendulum()  # 0.1 s at 60 fps: frames 0 .. 6
    bake_usd(trajectory, tmp_path / "p.usda", BakeOptions(up_axis="Y", meters_per_unit=0.01), fps=60.0)
    stage = open_stage(tmp_path / "p.usda")
    assert UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y
    assert UsdGeom.GetStageMetersPerUnit(stage) == 0.01
    assert stage.GetTimeCodesPerSecond() == 60.0 and stage.GetFramesPerSecond() == 60.0
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, 6.0)
    assert stage.GetDefaultPrim().GetPath() == "/World"
    rod = stage.GetPrimAtPath("/World/rope")
    assert rod.IsA(UsdGeom.Xform) and rod.GetCustomDataByKey("ropekit:rod") == "rope"
    assert stage.GetPrimAtPath("/World/rope/curve").IsA(UsdGeom.BasisCurves)
    assert stage.GetPrimAtPath("/World/rope/skinned").IsA(UsdSkel.Root)
    assert not stage.GetPrimAtPath("/World/rope/tube")  # the point cache is an option

    static = bent_twisted()  # load steps: one time code each, 24 per second
    bake_usd(static, tmp_path / "s.usdc", BakeOptions())
    stage = open_stage(tmp_path / "s.usdc")
    assert stage.GetTimeCodesPerSecond() == 24.0
    assert (stage.GetStartTimeCode(), stage.GetEndTimeCode()) == (0.0, len(static) - 1.0)


@pytest.mark.parametrize("curves", ["bezier", "linear"])
def test_curve_points_are_the_samples(tmp_path, curves):
    """At every time code the curve's points through which it passes (every third Bezier control
    point, or every linear point) equal Trajectory.sample at the sample arc lengths, rounded to
    float32 (identity). Normals are i2, widths the section's extent along i3."""
    trajectory = pendulum()
    options = BakeOptions(curves=curves, samples=3)
    bake_usd(trajectory, tmp_path / "c.usdc", options, fps=60.0)
    stage = open_stage(tmp_path / "c.usdc")
    curve = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/rope/curve"))
    rod = trajectory.model.rods[0]
    s = sample_arc_lengths(rod.length, rod.elements, 3, rod.closed)
    step = 3 if curves == "bezier" else 1
    for t, code in enumerate(timing(trajectory, 60.0).codes):
        fields = trajectory.sample("rope", s, frame=t)
        points = np.array(curve.GetPointsAttr().Get(code))
        np.testing.assert_array_equal(points[::step], fields.positions.astype(np.float32))
        np.testing.assert_array_equal(np.array(curve.GetNormalsAttr().Get(code)), fields.frames[:, 1].astype(np.float32))
        np.testing.assert_array_equal(np.array(curve.GetWidthsAttr().Get(code)), np.float32(rod.section.height))
        strain = UsdGeom.PrimvarsAPI(curve).GetPrimvar("strain").Get(code)
        np.testing.assert_array_equal(np.array(strain), fields.strains[:, 0].astype(np.float32))
    assert curve.GetTypeAttr().Get() == ("cubic" if curves == "bezier" else "linear")
    assert curve.GetWidthsInterpolation() == UsdGeom.Tokens.varying


def _read_bezier(path, prim, code):
    stage = open_stage(path)
    return np.array(UsdGeom.BasisCurves(stage.GetPrimAtPath(prim)).GetPointsAttr().Get(code), dtype=float)


def test_bezier_is_exact_for_a_straight_reference(tmp_path):
    """Straight reference (pendulum, one segment per element): the Bezier curve at mid-element
    equals the element's interpolation (Trajectory.sample). Tolerance: the float32 rounding of the
    control points, eps32 * max |coordinate| (the curve is a convex combination of them)."""
    trajectory = pendulum()
    bake_usd(trajectory, tmp_path / "b.usdc", BakeOptions(samples=1), fps=60.0)
    rod = trajectory.model.rods[0]
    h = rod.length / rod.elements
    mid = (np.arange(rod.elements) + 0.5) * h
    for t, code in enumerate(timing(trajectory, 60.0).codes):
        control = _read_bezier(tmp_path / "b.usdc", "/World/rope/curve", code)
        curve = evaluate_bezier(control, np.arange(rod.elements), np.full(rod.elements, 0.5), closed=False)
        exact = trajectory.sample("rope", mid, frame=t).positions
        assert np.abs(curve - exact).max() <= EPS32 * np.abs(control).max()


@pytest.mark.parametrize("samples", [1, 4])
def test_bezier_of_a_curved_reference(tmp_path, samples):
    """Curved reference (a ring of 32 elements, radius 0.5 m, section radius 5 mm): the Bezier
    curve halfway along each of its segments (mid-element for one segment per element) is within
    1e-3 of the section radius of the element's interpolation (Trajectory.sample)."""
    trajectory = ring(32)
    bake_usd(trajectory, tmp_path / "r.usda", BakeOptions(samples=samples))
    rod = trajectory.model.rods[0]
    count = rod.elements * samples
    mid = (np.arange(count) + 0.5) * rod.length / count
    for t, code in enumerate(timing(trajectory).codes):
        control = _read_bezier(tmp_path / "r.usda", "/World/ring/curve", code)
        assert len(control) == 3 * count  # periodic
        curve = evaluate_bezier(control, np.arange(count), np.full(count, 0.5), closed=True)
        exact = trajectory.sample("ring", mid, frame=t).positions
        assert np.abs(curve - exact).max() <= 1e-3 * rod.section.radius


def _skinned_points(stage, root, code) -> np.ndarray:
    """usd-core's linear-blend skinning of the tube under SkelRoot `root` at `code`."""
    cache = UsdSkel.Cache()
    skel_root = UsdSkel.Root(stage.GetPrimAtPath(root))
    cache.Populate(skel_root, Usd.TraverseInstanceProxies())
    query = cache.GetSkinningQuery(stage.GetPrimAtPath(f"{root}/tube"))
    skeleton = cache.GetSkelQuery(UsdSkel.Skeleton(stage.GetPrimAtPath(f"{root}/skeleton")))
    points = UsdGeom.Mesh(stage.GetPrimAtPath(f"{root}/tube")).GetPointsAttr().Get()
    assert query.ComputeSkinnedPoints(skeleton.ComputeSkinningTransforms(code), points, code)
    return np.array(points, dtype=float)


def test_skinning_reproduces_the_tube(tmp_path):
    """Bent (curvature up to 2.9 / m) and twisted (3 rad/m) rod, last load step: usd-core's
    skinning (UsdSkel.Cache, ComputeSkinnedPoints) against the directly swept tube of the same
    samples. Joints at every sample: within 2 % of the section radius. Joints at the nodes: the
    rings between nodes are blended; within the documented kappa_max h^2 / 8."""
    trajectory = bent_twisted()
    last = len(trajectory) - 1
    radius = trajectory.model.rods[0].section.radius
    for joints in ("samples", "nodes"):
        options = BakeOptions(joints=joints, sides=12)
        rod = bake_rods(trajectory, options)[0]
        path = tmp_path / f"{joints}.usdc"
        write_stage(path, [rod], timing(trajectory), options)
        skinned = _skinned_points(open_stage(path), "/World/strip/skinned", last)
        swept, _ = sweep(rod.tube, rod.samples.positions[last], rod.samples.frames[last])
        error = np.linalg.norm(skinned - swept, axis=1).max()
        if joints == "samples":
            assert error <= 0.02 * radius
        else:
            h = trajectory.model.rods[0].length / trajectory.model.rods[0].elements
            kappa = np.linalg.norm(rod.samples.strains[last, :, 2:], axis=1).max()
            assert 0.1 * kappa * h**2 / 8 < error <= kappa * h**2 / 8


def test_up_axis_y_is_the_same_geometry_rotated(tmp_path):
    """A Y-up stage of a Z-up run: every point, normal, extent and joint translation is the Z-up
    one turned by (x, y, z) -> (x, z, -y), and so are usd-core's skinned points. Tolerance: float32
    rounding (4 eps32 of the largest coordinate)."""
    trajectory = pendulum()
    options = dict(mesh=True, samples=2, sides=8)
    bake_usd(trajectory, tmp_path / "z.usdc", BakeOptions(**options), fps=60.0)
    bake_usd(trajectory, tmp_path / "y.usdc", BakeOptions(up_axis="Y", **options), fps=60.0)
    z, y = open_stage(tmp_path / "z.usdc"), open_stage(tmp_path / "y.usdc")
    attributes = [("/World/rope/curve", "points"), ("/World/rope/curve", "normals"), ("/World/rope/curve", "extent"),
                  ("/World/rope/tube", "points"), ("/World/rope/tube", "normals"),
                  ("/World/rope/skinned/animation", "translations")]
    for code in timing(trajectory, 60.0).codes:
        for prim, name in attributes:
            a = np.array(z.GetPrimAtPath(prim).GetAttribute(name).Get(code), dtype=float)
            b = np.array(y.GetPrimAtPath(prim).GetAttribute(name).Get(code), dtype=float)
            if name == "extent":  # a box: rotate its corners and take their bounds
                corners = np.array([[a[i, 0], a[j, 1], a[k, 2]] for i in (0, 1) for j in (0, 1) for k in (0, 1)])
                turned = corners @ Z_TO_Y.T
                a = np.stack([turned.min(axis=0), turned.max(axis=0)])
            else:
                a = a @ Z_TO_Y.T
            np.testing.assert_allclose(b, a, rtol=0, atol=4 * EPS32 * max(1.0, np.abs(a).max()))
        skinned_z = _skinned_points(z, "/World/rope/skinned", code)
        skinned_y = _skinned_points(y, "/World/rope/skinned", code)
        np.testing.assert_allclose(skinned_y, skinned_z @ Z_TO_Y.T, rtol=0, atol=1e-6)


def test_centimetres_scale_lengths(tmp_path):
    """metersPerUnit 0.01: positions and widths times 100 (to float32 rounding); strain unchanged."""
    trajectory = pendulum()
    bake_usd(trajectory, tmp_path / "m.usda", BakeOptions(), fps=60.0)
    bake_usd(trajectory, tmp_path / "cm.usda", BakeOptions(meters_per_unit=0.01), fps=60.0)
    m, cm = open_stage(tmp_path / "m.usda"), open_stage(tmp_path / "cm.usda")
    for name in ("points", "widths"):
        a = np.array(m.GetPrimAtPath("/World/rope/curve").GetAttribute(name).Get(6), dtype=float)
        b = np.array(cm.GetPrimAtPath("/World/rope/curve").GetAttribute(name).Get(6), dtype=float)
        np.testing.assert_allclose(b, 100 * a, rtol=4 * EPS32, atol=1e-9)
    a = m.GetPrimAtPath("/World/rope/curve").GetAttribute("primvars:strain").Get(6)
    assert list(a) == list(cm.GetPrimAtPath("/World/rope/curve").GetAttribute("primvars:strain").Get(6))


@pytest.mark.parametrize("ext", ["usda", "usdc", "usdz"])
def test_same_run_same_bytes(tmp_path, ext):
    """A stage holds nothing time-dependent: two bakes of the same result are identical files."""
    trajectory = pendulum()
    options = BakeOptions(mesh=True, stripes=True, samples=2, sides=6)
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        bake_usd(trajectory, tmp_path / folder / f"rope.{ext}", options, fps=60.0)
    assert (tmp_path / "a" / f"rope.{ext}").read_bytes() == (tmp_path / "b" / f"rope.{ext}").read_bytes()


def test_usdz_package(tmp_path):
    """The usdz package opens and validates, holds the stage and its texture, and the stage
    inside is the one written as .usdc (same points)."""
    trajectory = ring()
    options = BakeOptions(stripes=True, mesh=True, samples=2)
    bake_usd(trajectory, tmp_path / "ring.usdz", options)
    bake_usd(trajectory, tmp_path / "ring.usdc", options)
    with zipfile.ZipFile(tmp_path / "ring.usdz") as package:
        assert package.namelist() == ["ring.usdc", "ring_stripes.png"]
        assert all(info.compress_type == zipfile.ZIP_STORED for info in package.infolist())
    packaged = open_stage(tmp_path / "ring.usdz")
    assert findings(packaged) == []
    plain = open_stage(tmp_path / "ring.usdc")
    for code in timing(trajectory).codes:
        for prim in ("/World/ring/tube", "/World/ring/curve"):
            assert (packaged.GetPrimAtPath(prim).GetAttribute("points").Get(code)
                    == plain.GetPrimAtPath(prim).GetAttribute("points").Get(code))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ring.usdc", "ring.usdz", "ring_stripes.png"]


def test_colliders_are_static_meshes(tmp_path):
    """The collider hook: a trimesh box becomes a static Mesh under /World/colliders, in the
    stage's axes and unit, and the stage still validates."""
    box = trimesh.creation.box(extents=[0.2, 0.4, 0.1])
    box.apply_translation([0.5, 0.0, -0.3])
    bake_usd(pendulum(), tmp_path / "c.usdc", BakeOptions(up_axis="Y", meters_per_unit=0.01), fps=60.0,
             colliders={"floor box": box})
    stage = open_stage(tmp_path / "c.usdc")
    assert findings(stage) == []
    mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/World/colliders/floor_box"))
    np.testing.assert_allclose(np.array(mesh.GetPointsAttr().Get()), 100 * box.vertices @ Z_TO_Y.T, atol=1e-5)
    assert list(mesh.GetFaceVertexIndicesAttr().Get()) == box.faces.ravel().tolist()
    assert not mesh.GetPointsAttr().GetTimeSamples()


def test_failed_bake_leaves_no_file(tmp_path):
    bad = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [np.nan, 1, 0]], [[0, 1, 2]], process=False)
    with pytest.raises(BakeError, match="non-finite vertices"):
        bake_usd(pendulum(), tmp_path / "x.usdc", BakeOptions(), colliders={"bad": bad})
    with pytest.raises(BakeError, match=r"USD files must end in \.usda, \.usdc or \.usdz, got '\.usd'"):
        bake_usd(pendulum(), tmp_path / "x.usd", BakeOptions())
    assert list(tmp_path.iterdir()) == []


def test_several_rods(tmp_path):
    """Two rods, an open one and a ring, whose names clash as USD identifiers ('rope-a' and
    'rope_a'): each gets its own prim, curve, skeleton and material; the stage validates."""
    mat = rk.Material.from_moduli(1e7, poisson_ratio=0.4, density=1000.0)
    rods = [rk.Rod("rope-a", rk.Line([0, 0, 0], [1, 0, 0]), rk.circle(0.01), mat, 3),
            rk.Rod("rope_a", rk.Circle([0, 0, 1], 0.3, [0, 0, 1], [1, 0, 0]), rk.rectangle(0.02, 0.01), mat, 6)]
    model = rk.Model(rods)
    q = np.zeros((2, model.mesh.dof_count))
    q[1, 2::7] = 0.01  # every node moves 1 cm along its iz
    trajectory = Trajectory(model, np.array([0.0, 1.0]), q)
    bake_usd(trajectory, tmp_path / "two.usda", BakeOptions(mesh=True))
    stage = open_stage(tmp_path / "two.usda")
    assert findings(stage) == []
    check_beyond_validators(stage, [0.0, 1.0])
    for prim, rod in (("/World/rope_a", "rope-a"), ("/World/rope_a_1", "rope_a")):
        assert stage.GetPrimAtPath(prim).GetCustomDataByKey("ropekit:rod") == rod
        assert stage.GetPrimAtPath(f"{prim}/skinned/skeleton") and stage.GetPrimAtPath(f"/World/Looks/{prim[7:]}")
    ring_curve = UsdGeom.BasisCurves(stage.GetPrimAtPath("/World/rope_a_1/curve"))
    assert ring_curve.GetWrapAttr().Get() == "periodic"
    lifted = np.array(ring_curve.GetPointsAttr().Get(1))[::3]
    np.testing.assert_allclose(lifted[:, 2], 1.01, atol=1e-6)

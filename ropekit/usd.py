"""USD: baked rods written as a time-sampled stage, and curves read back as centerlines.

The one module that imports pxr (usd-core), lazily: `import ropekit` does not load it.

Stage layout (see docs/bake.md):

    /World                          Xform, the default prim
      /World/<rod>                  Xform, one per rod
        curve                       BasisCurves: cubic Bezier (or linear) centerline over time
        skinned                     SkelRoot
          skeleton                  Skeleton: a root joint and the rod's joints
          animation                 SkelAnimation: joint translations, rotations, scales over time
          tube                      Mesh: the rest tube, bound to the skeleton
        tube                        Mesh: the tube with time-sampled points (point cache option)
      /World/Looks/<rod>            Material: UsdPreviewSurface
      /World/colliders/<name>       Mesh: collider geometry (write_static_mesh), time-sampled when it moves

Arrays go to USD through Vt.*Array.FromNumpy, never point by point.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from typing import NamedTuple, Sequence

import numpy as np

from .bake.choices import STAGE_FORMATS
from .bake.options import BakeOptions
from .bake.rods import BakedRod
from .bake.basis import curve_points
from .bake.skin import continuous, joint_scales, matrices, quaternions
from .bake.space import Space
from .bake.texture import png_bytes, stripe_image
from .bake.timing import Timing
from .bake.tube import sweep
from .errors import BakeError, ModelError, UsdError

WORLD = "/World"
LOOKS = "/World/Looks"
COLLIDERS = "/World/colliders"
GROOMS = "/World/grooms"


def _require_pxr() -> None:
    """Fail with an install hint when usd-core is missing (each function imports what it uses
    from pxr, so that importing this module costs nothing)."""
    try:
        import pxr  # noqa: F401
    except ImportError as exc:
        raise BakeError("USD files need usd-core: pip install usd-core") from exc


def prim_names(names: list[str]) -> dict[str, str]:
    """A valid, unique USD prim name for each name ('-' and other characters become '_'; a name
    that then clashes with an earlier one gets a numeric suffix)."""
    _require_pxr()
    from pxr import Tf

    out, used = {}, {"Looks", "colliders"}
    for name in names:
        base = Tf.MakeValidIdentifier(name)
        candidate, k = base, 1
        while candidate in used:
            candidate, k = f"{base}_{k}", k + 1
        used.add(candidate)
        out[name] = candidate
    return out


# ----------------------------------------------------------------------------- writing


def write_stage(path: str | os.PathLike, rods: list[BakedRod], timing: Timing, options: BakeOptions,
                colliders: dict | None = None, grooms: Sequence = (), collider_motions: dict | None = None) -> None:
    """Write the baked `rods` to a new stage at `path` (.usda, .usdc or .usdz, by extension),
    with optional `colliders` (name -> trimesh.Trimesh, metres, Z up) and baked grooms
    (bake.groom.BakedGroom). A collider named in `collider_motions` (name -> vertices (V, 3) [m]
    as a function of time [s], model.colliders.display_motions) gets time-sampled points at
    every time code. With `options.clip_frames`, the grooms' curves' samples go into value-clip
    layers in the folder <stem>_clips beside the stage (inside a .usdz). The file appears
    complete or not at all: it is written to a temporary name in the target folder, then renamed
    (the clips' folder first, replacing an earlier one)."""
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in STAGE_FORMATS:
        raise BakeError(f"{path}: USD files must end in .usda, .usdc or .usdz, got "
                        f"{('.' + ext) if ext else 'no extension'!r}")
    _require_pxr()
    from pxr import Sdf, UsdUtils

    folder = os.path.dirname(os.path.abspath(path))
    stem = os.path.splitext(os.path.basename(path))[0]
    texture = f"{stem}_stripes.png" if options.stripes else None
    work = tempfile.mkdtemp(dir=folder, prefix=f".tmp-{stem}-")
    try:
        clips = Clips(os.path.join(work, f"{stem}_clips"), f"{stem}_clips", options.clip_frames) \
            if options.clip_frames and grooms else None
        stage = _build(rods, timing, options, texture, colliders or {}, grooms, collider_motions or {}, clips)
        layer_ext = "usdc" if ext == "usdz" else ext
        layer = os.path.join(work, f"{stem}.{layer_ext}")
        if not stage.GetRootLayer().Export(layer):
            raise BakeError(f"{path}: usd-core could not write the stage")
        if clips is not None:
            clips.author(layer)
        moves = [(layer, path)]
        if texture:
            with open(os.path.join(work, texture), "wb") as fh:
                fh.write(png_bytes(stripe_image()))
            moves.insert(0, (os.path.join(work, texture), os.path.join(folder, texture)))
        if ext == "usdz":
            # the package's zip headers carry its files' modification times: pin them, so the same
            # scene gives the same bytes
            packed = [src for src, _ in moves]
            if clips is not None:
                packed += [os.path.join(clips.folder, name) for name in os.listdir(clips.folder)]
            for src in packed:
                os.utime(src, (315532800, 315532800))  # 1980-01-01, the zip format's epoch
            package = os.path.join(work, f"{stem}.usdz")
            if not UsdUtils.CreateNewUsdzPackage(Sdf.AssetPath(layer), package):
                raise BakeError(f"{path}: usd-core could not write the usdz package")
            moves = [(package, path)]  # the package holds the clips' layers too
        elif clips is not None:  # the clips' folder before the stage that names its layers
            _replace_folder(clips.folder, os.path.join(folder, clips.name))
        for src, dst in moves:
            os.chmod(src, 0o666 & ~_umask())
            os.replace(src, dst)
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _replace_folder(src: str, dst: str) -> None:
    """Move the folder src to dst, replacing an earlier bake's folder there."""
    mask = _umask()
    os.chmod(src, 0o777 & ~mask)
    for name in os.listdir(src):
        os.chmod(os.path.join(src, name), 0o666 & ~mask)
    if os.path.isdir(dst):
        shutil.rmtree(dst)
    os.replace(src, dst)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _build(rods: list[BakedRod], timing: Timing, options: BakeOptions, texture: str | None, colliders: dict,
           grooms: Sequence = (), collider_motions: dict | None = None, clips: Clips | None = None):
    """The stage in memory: its metadata, each rod's prims and material, the grooms (their curves'
    samples in value-clip layers when `clips` is given), the colliders."""
    from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

    space = options.space
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y if space.up_axis == "Y" else UsdGeom.Tokens.z)
    UsdGeom.SetStageMetersPerUnit(stage, space.meters_per_unit)
    stage.SetTimeCodesPerSecond(timing.per_second)
    stage.SetFramesPerSecond(timing.per_second)
    stage.SetStartTimeCode(float(timing.codes[0]))
    stage.SetEndTimeCode(float(timing.codes[-1]))
    world = UsdGeom.Xform.Define(stage, WORLD)
    stage.SetDefaultPrim(world.GetPrim())
    names = prim_names([r.name for r in rods])
    codes = [Usd.TimeCode(float(c)) for c in timing.codes]
    for rod in rods:
        prim = Sdf.Path(WORLD).AppendChild(names[rod.name])
        xform = UsdGeom.Xform.Define(stage, prim)
        xform.GetPrim().SetCustomDataByKey("ropekit:rod", rod.name)
        material = _material(stage, Sdf.Path(LOOKS).AppendChild(names[rod.name]), options, texture)
        bound = []
        if options.curves != "none":
            bound.append(_curves(stage, prim.AppendChild("curve"), rod, codes, options))
        if rod.skin is not None:
            bound.append(_skinned(stage, prim.AppendChild("skinned"), rod, codes, options))
        if options.mesh:
            bound.append(_point_cache(stage, prim.AppendChild("tube"), rod, codes, options))
        for gprim in bound:
            UsdShade.MaterialBindingAPI.Apply(gprim.GetPrim()).Bind(material)
            gprim.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([Gf.Vec3f(*options.color)]))
    groom_names = prim_names([g.name for g in grooms])
    for groom in grooms:
        _groom(stage, Sdf.Path(GROOMS).AppendChild(groom_names[groom.name]), groom, codes, options, clips)
    collider_names = prim_names(list(colliders))
    for name, mesh in colliders.items():
        prim = write_static_mesh(stage, Sdf.Path(COLLIDERS).AppendChild(collider_names[name]), mesh, space)
        if name in (collider_motions or {}):
            placed = collider_motions[name]
            _time_sampled_points(prim, lambda k: placed(codes[k].GetValue() / timing.per_second), codes, space)
    return stage


def _time_sampled_points(mesh, points_at, codes, space: Space) -> None:
    """Time samples of a Mesh prim's points and extent: `points_at(k)` (V, 3) [m] at code k."""
    points_attr, extent_attr = mesh.GetPointsAttr(), mesh.GetExtentAttr()
    for k, code in enumerate(codes):
        p = space.points(points_at(k))
        points_attr.Set(_f3(p), code)
        extent_attr.Set(_extent(p), code)


def _f3(values: np.ndarray):
    from pxr import Vt

    return Vt.Vec3fArray.FromNumpy(np.ascontiguousarray(values, dtype=np.float32))


def _floats(values: np.ndarray):
    from pxr import Vt

    return Vt.FloatArray.FromNumpy(np.ascontiguousarray(values, dtype=np.float32))


def _extent(points: np.ndarray, pad: float = 0.0):
    """The bounding box (2, 3) of points (n, 3), padded by `pad`, as USD's extent."""
    from pxr import Vt

    # column by column: numpy reduces an (n, 3) array along its first axis 20 times slower
    # (0.42 s against 0.02 s for a frame of 100,000 render strands' points)
    lower = np.array([points[:, i].min() for i in range(3)])
    upper = np.array([points[:, i].max() for i in range(3)])
    box = np.stack([lower - pad, upper + pad])
    return Vt.Vec3fArray.FromNumpy(box.astype(np.float32))


def _basis_curves(stage, path, kind: str, closed: bool):
    """A BasisCurves prim for curve points of `kind` (bake.basis): its type, basis and wrap."""
    from pxr import UsdGeom

    curves = UsdGeom.BasisCurves.Define(stage, path)
    curves.CreateTypeAttr(UsdGeom.Tokens.linear if kind == "linear" else UsdGeom.Tokens.cubic)
    curves.CreateBasisAttr(UsdGeom.Tokens.bezier if kind == "linear" else kind)
    curves.CreateWrapAttr(UsdGeom.Tokens.periodic if closed else UsdGeom.Tokens.nonperiodic)
    return curves


def _curves(stage, path, rod: BakedRod, codes, options: BakeOptions):
    """The centerline as BasisCurves: control points from the samples and r' (bake.basis:
    Bezier, exact for straight references, Catmull-Rom or B-spline), or the samples as a
    polyline; normals i2, widths, strain and twist per sample."""
    from pxr import Sdf, UsdGeom, Vt

    space, samples = options.space, rod.samples
    curves = _basis_curves(stage, path, options.curves, samples.closed)
    points = curve_points(samples, options.curves)
    curves.CreateCurveVertexCountsAttr(Vt.IntArray([points.shape[1]]))
    # widths and normals per sample ("varying": one per segment end, the samples themselves)
    width = space.lengths(rod.section.height)  # the ribbon lies across i2, so its width is along i3
    widths = np.full(len(samples.s), width)
    points_attr, widths_attr = curves.CreatePointsAttr(), curves.CreateWidthsAttr()
    normals_attr, extent_attr = curves.CreateNormalsAttr(), curves.CreateExtentAttr()
    curves.SetWidthsInterpolation(UsdGeom.Tokens.varying)
    curves.SetNormalsInterpolation(UsdGeom.Tokens.varying)
    primvars = UsdGeom.PrimvarsAPI(curves)
    strain = primvars.CreatePrimvar("strain", Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.varying)
    twist = primvars.CreatePrimvar("twist", Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.varying)
    strain.GetAttr().SetDocumentation("axial strain e = |r'| - 1 [-] at the samples")
    twist.GetAttr().SetDocumentation("twist rho1 - k1 [rad per metre of reference length] at the samples")
    for t, code in enumerate(codes):
        p = space.points(points[t])
        points_attr.Set(_f3(p), code)
        widths_attr.Set(_floats(widths), code)
        normals_attr.Set(_f3(space.vectors(samples.frames[t, :, 1])), code)
        extent_attr.Set(_extent(p, 0.5 * width), code)
        strain.Set(_floats(samples.strains[t, :, 0]), code)
        twist.Set(_floats(samples.strains[t, :, 1]), code)
    return curves


def _groom(stage, path, groom, codes, options: BakeOptions, clips: Clips | None = None) -> None:
    """A groom as GROOM/strands (one BasisCurves prim, every strand a curve), GROOM/render (the
    render strands, when there are any) and GROOM/root (the root surface, time-sampled when it
    moves); widths per vertex; the curves' samples in value clips when `clips` is given."""
    from pxr import Gf, UsdGeom, Vt

    space = options.space
    for parent in reversed(path.GetParentPath().GetPrefixes()):
        if not stage.GetPrimAtPath(parent):
            UsdGeom.Xform.Define(stage, parent)
    UsdGeom.Xform.Define(stage, path).GetPrim().SetCustomDataByKey("ropekit:groom", groom.name)
    frames = groom.points.shape[0]
    _curve_set(stage, path.AppendChild("strands"), lambda k: groom.points[k], groom.widths, frames, codes, options,
               clips)
    if groom.render is not None:
        _curve_set(stage, path.AppendChild("render"), groom.render, groom.render_widths, frames, codes, options,
                   clips)
    root = _mesh(stage, path.AppendChild("root"), groom.surface[0], groom.faces, space)
    root.CreateDisplayColorPrimvar(UsdGeom.Tokens.constant).Set(Vt.Vec3fArray([Gf.Vec3f(0.8, 0.7, 0.6)]))
    if not np.all(groom.surface == groom.surface[:1]):
        _time_sampled_points(root, lambda k: groom.surface[k], codes, space)


def _curve_set(stage, path, points_at, widths: np.ndarray, frames: int, codes, options: BakeOptions,
               clips: Clips | None = None):
    """Many curves in one BasisCurves prim: `points_at(k)` (curves, n, 3) [m] at time sample k;
    the points and extents in value-clip layers when `clips` is given."""
    from pxr import UsdGeom, Vt

    space = options.space
    curves = _basis_curves(stage, path, options.curves, closed=False)
    first = points_at(0)
    count, n = first.shape[0], first.shape[1]
    curves.CreateCurveVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(count, n, dtype=np.int32)))
    vertex_widths = np.repeat(space.lengths(np.asarray(widths, dtype=float)), n)
    curves.SetWidthsInterpolation(UsdGeom.Tokens.vertex)
    curves.CreateWidthsAttr(_floats(vertex_widths))  # constant in time
    points_attr, extent_attr = curves.CreatePointsAttr(), curves.CreateExtentAttr()
    pad = 0.5 * float(vertex_widths.max())

    def sample(k: int):
        p = space.points((first if k == 0 else points_at(k)).reshape(-1, 3))
        return _f3(p), _extent(p, pad)

    if clips is not None:
        clips.write(curves.GetPrim(), sample, codes[:frames])
        return curves
    for k, code in enumerate(codes[:frames]):
        points, extent = sample(k)
        points_attr.Set(points, code)
        extent_attr.Set(extent, code)
    return curves


class Clips:
    """Value clips (USD's clips metadata) for the time samples of large prims: `per_clip` time
    codes per layer, written at once into `folder` (the bake's work folder, later moved beside
    the stage as `name`), so that a bake holds one layer's samples in memory, not the whole
    run's (100,000 render strands as Bezier curves: 176 MB a time sample). The stage keeps each
    prim's other attributes and the clip metadata, which names the layers by paths relative to
    it; the metadata is authored on the written stage file (`author`), not on the stage in
    memory, where usd-core would look for the layers beside an anonymous layer and warn."""

    def __init__(self, folder: str, name: str, per_clip: int) -> None:
        self.folder, self.name, self.per_clip = folder, name, int(per_clip)
        self.sets: list[tuple[str, dict]] = []  # (prim path, its clips' "default" clip set)

    def write(self, prim, sample, codes) -> None:
        """`prim`'s points and extent, sample(k) -> (points, extent) at codes[k], into layers of
        per_clip codes each, with a manifest layer that declares them."""
        from pxr import Gf, Sdf, Vt

        os.makedirs(self.folder, exist_ok=True)
        path = prim.GetPath()
        base = str(path).strip("/").replace("/", ".")
        attributes = (("points", Sdf.ValueTypeNames.Point3fArray), ("extent", Sdf.ValueTypeNames.Float3Array))
        assets, active = [], []
        for first in range(0, len(codes), self.per_clip):
            name = f"{base}.{len(assets):04d}.usdc"
            layer, specs = self._layer(name, path, attributes)
            for k in range(first, min(first + self.per_clip, len(codes))):
                for spec, value in zip(specs, sample(k)):
                    layer.SetTimeSample(spec.path, codes[k].GetValue(), value)
            self._save(layer, name)
            active.append(Gf.Vec2d(codes[first].GetValue(), len(assets)))
            assets.append(f"./{self.name}/{name}")
            del layer, specs  # this layer's samples leave memory before the next layer's arrive
        manifest = f"{base}.manifest.usda"
        layer, _ = self._layer(manifest, path, attributes)
        self._save(layer, manifest)
        self.sets.append((str(path), {
            "active": Vt.Vec2dArray(active), "assetPaths": Sdf.AssetPathArray(assets),
            "manifestAssetPath": Sdf.AssetPath(f"./{self.name}/{manifest}"), "primPath": str(path),
            "times": Vt.Vec2dArray([Gf.Vec2d(c.GetValue(), c.GetValue()) for c in codes])}))

    def author(self, stage_file: str) -> None:
        """The clip metadata of every prim written, on the stage file `stage_file` (saved again)."""
        from pxr import Sdf

        layer = Sdf.Layer.FindOrOpen(stage_file)
        for path, clip_set in self.sets:
            layer.GetPrimAtPath(path).SetInfo("clips", {"default": clip_set})
        if not layer.Save():
            raise BakeError(f"{stage_file}: usd-core could not write the stage's clip metadata")

    def _layer(self, name: str, path, attributes):
        """A new layer in the folder with an `over` of the prim at `path` declaring `attributes`."""
        from pxr import Sdf

        layer = Sdf.Layer.CreateNew(os.path.join(self.folder, name))
        if layer is None:
            raise BakeError(f"{os.path.join(self.folder, name)}: usd-core could not create the clip layer")
        spec = Sdf.CreatePrimInLayer(layer, path)
        spec.specifier = Sdf.SpecifierOver
        return layer, [Sdf.AttributeSpec(spec, key, kind) for key, kind in attributes]

    def _save(self, layer, name: str) -> None:
        if not layer.Save():
            raise BakeError(f"{os.path.join(self.folder, name)}: usd-core could not write the clip layer")


def _tube_mesh(stage, path, rod: BakedRod, points: np.ndarray | None, normals: np.ndarray | None):
    """A Mesh prim with the tube's topology, UVs and the given points and normals (unsampled)."""
    from pxr import Sdf, UsdGeom, Vt

    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)  # a polygonal tube with its own normals
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(rod.tube.face_counts))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(rod.tube.face_indices))
    mesh.SetNormalsInterpolation(UsdGeom.Tokens.vertex)
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray, UsdGeom.Tokens.vertex)
    st.Set(Vt.Vec2fArray.FromNumpy(rod.tube.uv.astype(np.float32)))
    if points is not None:
        mesh.CreatePointsAttr(_f3(points))
        mesh.CreateNormalsAttr(_f3(normals))
        mesh.CreateExtentAttr(_extent(points))
    return mesh


def _skinned(stage, path, rod: BakedRod, codes, options: BakeOptions):
    """SkelRoot with the skeleton, its animation and the rest tube bound to it."""
    from pxr import Gf, UsdSkel, Vt

    space, samples, skin = options.space, rod.samples, rod.skin
    root = UsdSkel.Root.Define(stage, path)
    skeleton = UsdSkel.Skeleton.Define(stage, path.AppendChild("skeleton"))
    animation = UsdSkel.Animation.Define(stage, path.AppendChild("animation"))
    joints = Vt.TokenArray(list(skin.joints))
    js = skin.joint_sample
    rest = matrices(space.points(rod.rest_positions[js]), space.frames(rod.rest_frames[js]))
    rest = np.concatenate([np.eye(4)[None], rest])  # the root joint sits at the origin
    skeleton.CreateJointsAttr(joints)
    skeleton.CreateBindTransformsAttr(Vt.Matrix4dArray.FromNumpy(rest))
    skeleton.CreateRestTransformsAttr(Vt.Matrix4dArray.FromNumpy(rest))
    UsdSkel.BindingAPI.Apply(skeleton.GetPrim()).CreateAnimationSourceRel().SetTargets([animation.GetPath()])

    animation.CreateJointsAttr(joints)
    count = len(codes)
    translations = np.zeros((count, len(js) + 1, 3))
    translations[:, 1:] = space.points(samples.positions[:, js])
    rotations = np.zeros((count, len(js) + 1, 4))
    rotations[..., 3] = 1.0
    rotations[:, 1:] = continuous(quaternions(space.frames(samples.frames[:, js])))
    scales = np.ones((count, len(js) + 1, 3))
    scales[:, 1:] = joint_scales(samples.strains[:, js])
    t_attr, r_attr, s_attr = (animation.CreateTranslationsAttr(), animation.CreateRotationsAttr(),
                              animation.CreateScalesAttr())
    extent_attr = root.CreateExtentAttr()  # bounds the skinned tube: the samples padded by the radius
    pad = space.lengths(rod.section.radius)
    for t, code in enumerate(codes):
        t_attr.Set(_f3(translations[t]), code)
        r_attr.Set(Vt.QuatfArray.FromNumpy(rotations[t].astype(np.float32)), code)
        s_attr.Set(Vt.Vec3hArray.FromNumpy(scales[t].astype(np.float16)), code)
        extent_attr.Set(_extent(space.points(samples.positions[t]), pad), code)

    rest_points, rest_normals = sweep(rod.tube, rod.rest_positions, rod.rest_frames)
    mesh = _tube_mesh(stage, path.AppendChild("tube"), rod, space.points(rest_points), space.vectors(rest_normals))
    binding = UsdSkel.BindingAPI.Apply(mesh.GetPrim())
    binding.CreateSkeletonRel().SetTargets([skeleton.GetPath()])
    binding.CreateJointIndicesPrimvar(False, 2).Set(Vt.IntArray.FromNumpy(skin.indices.ravel()))
    binding.CreateJointWeightsPrimvar(False, 2).Set(Vt.FloatArray.FromNumpy(skin.weights.ravel()))
    binding.CreateGeomBindTransformAttr(Gf.Matrix4d(1.0))
    return mesh


def _point_cache(stage, path, rod: BakedRod, codes, options: BakeOptions):
    """The swept tube as a plain Mesh with time-sampled points, normals and extent."""
    space, samples = options.space, rod.samples
    mesh = _tube_mesh(stage, path, rod, None, None)
    points_attr, normals_attr, extent_attr = mesh.CreatePointsAttr(), mesh.CreateNormalsAttr(), mesh.CreateExtentAttr()
    for t, code in enumerate(codes):
        points, normals = sweep(rod.tube, samples.positions[t], samples.frames[t])
        points = space.points(points)
        points_attr.Set(_f3(points), code)
        normals_attr.Set(_f3(space.vectors(normals)), code)
        extent_attr.Set(_extent(points), code)
    return mesh


def _material(stage, path, options: BakeOptions, texture: str | None):
    """A UsdPreviewSurface of the options' colour and roughness; with a texture, the stripe
    image times the colour, read through the `st` primvar."""
    from pxr import Gf, Sdf, UsdGeom, UsdShade

    UsdGeom.Scope.Define(stage, path.GetParentPath())
    material = UsdShade.Material.Define(stage, path)
    surface = UsdShade.Shader.Define(stage, path.AppendChild("surface"))
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(float(options.roughness))
    surface.CreateInput("metallic", Sdf.ValueTypeNames.Float).Set(0.0)
    color = surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f)
    if texture is None:
        color.Set(Gf.Vec3f(*options.color))
    else:
        reader = UsdShade.Shader.Define(stage, path.AppendChild("st"))
        reader.CreateIdAttr("UsdPrimvarReader_float2")
        reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
        image = UsdShade.Shader.Define(stage, path.AppendChild("stripes"))
        image.CreateIdAttr("UsdUVTexture")
        image.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(f"./{texture}"))
        image.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(reader.ConnectableAPI(), "result")
        image.CreateInput("wrapS", Sdf.ValueTypeNames.Token).Set("repeat")
        image.CreateInput("wrapT", Sdf.ValueTypeNames.Token).Set("repeat")
        image.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
        image.CreateInput("scale", Sdf.ValueTypeNames.Float4).Set(Gf.Vec4f(*options.color, 1.0))
        color.ConnectToSource(image.ConnectableAPI(), "rgb")
        image.CreateOutput("rgb", Sdf.ValueTypeNames.Float3)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    return material


def write_static_mesh(stage, path, mesh, space: Space = Space()):
    """A static Mesh prim at `path` from a triangle mesh (anything with `vertices` (V, 3) [m]
    and `faces` (F, 3), such as a trimesh.Trimesh), in the stage's `space`. The hook for
    colliders: they are written as plain meshes."""
    _require_pxr()
    from pxr import Sdf, UsdGeom

    vertices = np.asarray(mesh.vertices, dtype=float)
    faces = np.asarray(mesh.faces, dtype=np.int32)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise BakeError(f"{path}: a static mesh needs vertices (V, 3) and triangles (F, 3)")
    if not np.all(np.isfinite(vertices)) or (faces.size and (faces.min() < 0 or faces.max() >= len(vertices))):
        raise BakeError(f"{path}: the mesh has non-finite vertices or faces that index past them")
    for parent in reversed(Sdf.Path(path).GetParentPath().GetPrefixes()):
        if not stage.GetPrimAtPath(parent):
            UsdGeom.Xform.Define(stage, parent)
    return _mesh(stage, path, vertices, faces, space)


def _mesh(stage, path, vertices: np.ndarray, faces: np.ndarray, space: Space):
    """A Mesh prim of triangles: vertices (V, 3) [m] in the stage's `space`, faces (F, 3)."""
    from pxr import UsdGeom, Vt

    faces = np.asarray(faces, dtype=np.int32)
    prim = UsdGeom.Mesh.Define(stage, path)
    points = space.points(vertices)
    prim.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    prim.CreatePointsAttr(_f3(points))
    prim.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(faces), 3, dtype=np.int32)))
    prim.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(faces.ravel()))
    if len(points):
        prim.CreateExtentAttr(_extent(points))
    return prim


# ----------------------------------------------------------------------------- reading


class CurveData(NamedTuple):
    """One curve of a BasisCurves prim, in metres with Z up (the prim's transform applied)."""

    kind: str  # "bezier", "bspline", "catmullRom" (cubic) or "linear"
    points: np.ndarray  # (n, 3) control points [m]
    periodic: bool


def read_curve(file: str | os.PathLike, prim: str, curve: int = 0, time: float | None = None) -> CurveData:
    """Curve number `curve` of the BasisCurves prim at path `prim` in the USD file `file`, at time
    code `time` (default: the earliest time sample, or the default value). Converted from the
    stage's metersPerUnit and upAxis and the prim's local-to-world transform."""
    curves, _ = read_curves(file, prim, time)
    if not 0 <= curve < len(curves):
        raise UsdError(f"prim {prim!r} has {len(curves)} curve{'s' if len(curves) != 1 else ''}; "
                       f"there is no curve {curve}", field="curve")
    return curves[curve]


def read_curves(file: str | os.PathLike, prim: str, time: float | None = None) -> tuple[list[CurveData], list]:
    """Every curve of a BasisCurves prim (see read_curve) and each curve's widths [m]: an array
    per curve (one width per vertex, or one for the curve), or None when the prim has none."""
    _require_pxr()
    from pxr import Usd, UsdGeom

    stage = _open(file)
    p = _prim(stage, file, prim)
    if not p.IsA(UsdGeom.BasisCurves):
        raise UsdError(f"prim {prim!r} in {file} is a {p.GetTypeName() or 'typeless prim'}, not a BasisCurves",
                       field="prim")
    curves = UsdGeom.BasisCurves(p)
    code = Usd.TimeCode.EarliestTime() if time is None else Usd.TimeCode(float(time))
    points = curves.GetPointsAttr().Get(code)
    counts = curves.GetCurveVertexCountsAttr().Get(code)
    if points is None or counts is None or len(counts) == 0:
        raise UsdError(f"prim {prim!r} in {file} has no points or curveVertexCounts", field="prim")
    counts = np.asarray(counts, dtype=int)
    pts = np.asarray(points, dtype=float)
    if counts.sum() != len(pts) or np.any(counts < 1):
        raise UsdError(f"prim {prim!r} in {file}: curveVertexCounts do not add up to the {len(pts)} points",
                       field="prim")
    kind = curves.GetTypeAttr().Get()
    basis = curves.GetBasisAttr().Get() if kind == "cubic" else "linear"
    if basis not in ("bezier", "bspline", "catmullRom", "linear"):
        raise UsdError(f"prim {prim!r}: unsupported curve basis {basis!r}", field="prim")
    wrap = curves.GetWrapAttr().Get()
    if wrap == "pinned":
        raise UsdError(f"prim {prim!r}: pinned curves are not supported; use nonperiodic or periodic",
                       field="prim")
    world = np.array(curves.ComputeLocalToWorldTransform(code), dtype=float)
    pts = pts @ world[:3, :3] + world[3, :3]
    space = Space("Y" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y else "Z",
                  float(UsdGeom.GetStageMetersPerUnit(stage)))
    pts = space.to_ropekit(pts)
    if not np.all(np.isfinite(pts)):
        raise UsdError(f"prim {prim!r} in {file} has non-finite points", field="prim")
    starts = np.concatenate([[0], np.cumsum(counts)])
    out = [CurveData(str(basis), pts[a:b], wrap == "periodic") for a, b in zip(starts[:-1], starts[1:])]
    return out, _curve_widths(curves, code, counts, space, float(np.linalg.norm(world[0, :3])))


def _curve_widths(curves, code, counts: np.ndarray, space: Space, scale: float) -> list:
    """Per curve, its widths in metres (vertex, varying or uniform interpolation), or None each."""
    widths = curves.GetWidthsAttr().Get(code)
    if widths is None or len(widths) == 0:
        return [None] * len(counts)
    w = np.asarray(widths, dtype=float) * space.meters_per_unit * scale
    if len(w) == 1:  # constant
        return [w.copy() for _ in counts]
    if len(w) == len(counts):  # uniform: one per curve
        return [w[i:i + 1] for i in range(len(counts))]
    if len(w) == counts.sum():  # vertex (or varying for linear curves)
        starts = np.concatenate([[0], np.cumsum(counts)])
        return [w[a:b] for a, b in zip(starts[:-1], starts[1:])]
    return [np.array([np.mean(w)]) for _ in counts]  # varying on cubic curves: one width per curve suffices


class MeshAnimation(NamedTuple):
    """A Mesh prim's points over time, in metres with Z up (the prim's transform applied), and
    its faces as triangles (polygons fanned)."""

    times: np.ndarray  # (T,) [s]: the points' time samples over the stage's timeCodesPerSecond
    vertices: np.ndarray  # (T, V, 3) [m]
    faces: np.ndarray  # (F, 3)


def read_mesh(file: str | os.PathLike, prim: str) -> MeshAnimation:
    """The Mesh prim at `prim` in `file`: every time sample of its points (a point cache, or one
    static sample), each with the prim's transform at that time."""
    _require_pxr()
    from pxr import Usd, UsdGeom

    stage = _open(file)
    p = _prim(stage, file, prim)
    if not p.IsA(UsdGeom.Mesh):
        raise UsdError(f"prim {prim!r} in {file} is a {p.GetTypeName() or 'typeless prim'}, not a Mesh", field="prim")
    mesh = UsdGeom.Mesh(p)
    points = mesh.GetPointsAttr()
    codes = [Usd.TimeCode(c) for c in points.GetTimeSamples()] or [Usd.TimeCode.Default()]
    counts = np.asarray(mesh.GetFaceVertexCountsAttr().Get(), dtype=int)
    indices = np.asarray(mesh.GetFaceVertexIndicesAttr().Get(), dtype=int)
    if counts.size == 0 or np.any(counts < 3) or counts.sum() != indices.size:
        raise UsdError(f"prim {prim!r} in {file}: its faces are not polygons of 3 or more vertices", field="prim")
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    faces = np.array([[indices[a], indices[a + k], indices[a + k + 1]] for a, n in zip(starts, counts)
                      for k in range(1, n - 1)])
    space = Space("Y" if UsdGeom.GetStageUpAxis(stage) == UsdGeom.Tokens.y else "Z",
                  float(UsdGeom.GetStageMetersPerUnit(stage)))
    frames = []
    for code in codes:
        pts = np.asarray(points.Get(code), dtype=float)
        world = np.array(mesh.ComputeLocalToWorldTransform(code), dtype=float)
        frames.append(space.to_ropekit(pts @ world[:3, :3] + world[3, :3]))
    vertices = np.stack(frames)
    if vertices.shape[1] == 0 or faces.max() >= vertices.shape[1] or not np.all(np.isfinite(vertices)):
        raise UsdError(f"prim {prim!r} in {file}: its points are missing, non-finite or fewer than its faces use",
                       field="prim")
    per_second = stage.GetTimeCodesPerSecond() or 24.0
    times = np.array([0.0 if c.IsDefault() else c.GetValue() / per_second for c in codes])
    return MeshAnimation(times, vertices, faces)


def _open(file: str | os.PathLike):
    from pxr import Tf, Usd

    file = os.fspath(file)
    if not os.path.isfile(file):
        raise UsdError(f"no such file {file!r}", field="file")
    try:
        stage = Usd.Stage.Open(file, Usd.Stage.LoadAll)
    except Tf.ErrorException as exc:
        raise UsdError(f"cannot open {file!r} as USD: {_first_line(exc)}", field="file") from None
    if stage is None:
        raise UsdError(f"cannot open {file!r} as USD", field="file")
    return stage


def _prim(stage, file, prim: str):
    from pxr import Sdf

    if not Sdf.Path.IsValidPathString(prim) or not Sdf.Path(prim).IsAbsolutePath():
        raise UsdError(f"{prim!r} is not an absolute prim path such as '/World/rope/curve'", field="prim")
    p = stage.GetPrimAtPath(prim)
    if not p:
        raise UsdError(f"no prim {prim!r} in {file}", field="prim")
    return p


def _first_line(exc: Exception) -> str:
    text = " ".join(str(exc).split())
    return text[:300]


def centerline_from_usd(file: str | os.PathLike, prim: str, curve: int = 0, time: float | None = None,
                        up=(0.0, 0.0, 1.0), section_roll: float = 0.0):
    """A reference centerline from a BasisCurves prim (see read_curve): cubic Bezier, B-spline
    and Catmull-Rom curves exactly (as a BezierCurve), linear ones as the smooth Curve through
    their points."""
    from .model.bezier import BezierCurve, bezier_from_basis
    from .model.centerline import Curve

    data = read_curve(file, prim, curve, time)
    try:
        if data.kind == "linear":
            return Curve(data.points, np.asarray(up, dtype=float), data.periodic, section_roll=section_roll)
        control = bezier_from_basis(data.points, data.kind, data.periodic)
        return BezierCurve(control, np.asarray(up, dtype=float), data.periodic, section_roll=section_roll)
    except ModelError as exc:  # degenerate or not smooth
        raise UsdError(f"curve {curve} of {prim!r} in {file}: {exc}", field="curve") from None

"""Scene files (TOML) -> Scene: the Model, the analysis settings and what to write.

Loading checks everything that can be checked without solving (keys, types, names, arc lengths,
geometry, conflicting constraints), so a scene that loads can be run. Every problem becomes one
SceneError "FILE: key.path: reason".
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import re
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from ..bake.options import BakeOptions
from ..constraints import reduce
from ..errors import ModelError, SceneError, UsdError
from ..model import (
    Arc, Circle, Clamp, Curve, Damping, DistributedForce, Fix, Helix, Joint, Keyframes, Line, Material,
    Model, Pin, PointForce, PointMoment, Rod, Rotate, Spin, circle, ellipse, rectangle, tube,
)
from ..model.bezier import BezierCurve, bezier_from_basis
from ..model.colliders import Box, Capsule, ContactSettings, MeshCollider, Plane, Sphere
from ..model.curves import evaluate_centerlines
from ..model.groom import (
    KERATIN, Generate, Groom, RootSurface, generate, groom_rods, render_strands, strand_centerlines, up_for,
)
from ..preview.options import PreviewOptions
from ..solvers.arclength import ArcLengthSettings
from ..solvers.dynamic import DynamicSettings
from ..solvers.static import StaticSettings
from .schema import SCENE, Invalid, KeyPath, format_path, suggest


@dataclass(frozen=True)
class Analysis:
    """What to compute: `kind` ("static", "dynamic" or "arclength") and the solver's settings."""

    kind: str
    settings: StaticSettings | DynamicSettings | ArcLengthSettings


@dataclass(frozen=True)
class Probe:
    """A point reported in summary.json: `at` as written, `s` the arc length it resolves to [m]."""

    rod: str
    at: str | float
    s: float


@dataclass(frozen=True)
class Output:
    """Output folder (relative to the working directory unless absolute) and probes; with
    `usd`, a USD stage baked with `bake` into the folder, `<usd_name>.<format>` (default: the
    scene name); with `mcap`, the run log; with `preview`, a preview rendered with `render`."""

    dir: str
    probes: tuple[Probe, ...] = ()
    usd: bool = False
    bake: BakeOptions = BakeOptions()
    usd_name: str = "scene"
    mcap: bool = True  # the run log, DIR/run.mcap
    mcap_tubes: bool = False  # tubes as triangle lists in the run log
    preview: bool = False  # a preview rendered into DIR/preview with `render`
    render: PreviewOptions = PreviewOptions()


@dataclass(frozen=True)
class Scene:
    """A loaded, fully checked scene."""

    name: str
    model: Model
    analysis: Analysis
    output: Output
    source: str
    document: dict | None = None  # the scene as parsed, its file paths made absolute (see portable)


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and check a scene file; every problem raises one SceneError naming the file."""
    source = os.fspath(path)
    return scene_from_dict(read_toml(source), source=source)


def read_toml(path: str | os.PathLike, error: type[SceneError] = SceneError, what: str = "scene file") -> dict:
    """A TOML file's document; a missing, unreadable or malformed file raises `error` naming it."""
    source = os.fspath(path)
    try:
        with open(source, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise error("no such file", file=source) from None
    except IsADirectoryError:
        raise error(f"is a folder, not a {what}", file=source) from None
    except OSError as exc:
        raise error(f"cannot read the file: {exc.strerror or exc}", file=source) from None
    except tomllib.TOMLDecodeError as exc:
        raise error(f"invalid TOML: {exc}", file=source) from None
    except UnicodeDecodeError as exc:
        raise error(f"invalid TOML: not UTF-8 text (byte {exc.start})", file=source) from None


def scene_from_dict(doc: Any, source: str = "<dict>") -> Scene:
    """Check a parsed scene document (as tomllib returns it) and build the Scene."""
    try:
        data = SCENE.convert(doc, ())
    except Invalid as exc:
        raise SceneError(exc.reason, file=source, key=format_path(exc.path)) from None
    scene = _Builder(source).scene(data)
    return dataclasses.replace(scene, document=portable(doc, _folder(source)))


def _folder(source: str) -> str:
    """The folder that relative file names in a scene from `source` are taken in."""
    return os.getcwd() if source.startswith("<") else os.path.dirname(os.path.abspath(source))


def portable(doc: dict, folder: str) -> dict:
    """A scene document with the files it reads (USD centerlines, collider meshes) as absolute
    paths, so it loads the same model from anywhere (a run folder keeps it as scene.json, a batch
    sends it to its workers)."""
    doc = copy.deepcopy(doc)
    rods = doc.get("rods", {})
    files = [rod.get("centerline") for rod in (rods.values() if isinstance(rods, dict) else ())]
    colliders = doc.get("colliders", [])
    files += [c for c in (colliders if isinstance(colliders, list) else ()) if isinstance(c, dict)]
    grooms = doc.get("grooms", {})
    for groom in (grooms.values() if isinstance(grooms, dict) else ()):
        if isinstance(groom, dict):
            files.append(groom.get("root"))
            curves = groom.get("curves")
            if isinstance(curves, dict) and isinstance(curves.get("file"), str):
                curves["file"] = os.path.normpath(os.path.join(folder, curves["file"]))
    for table in files:
        if isinstance(table, dict) and table.get("kind") in ("usd", "mesh") and isinstance(table.get("file"), str):
            table["file"] = os.path.normpath(os.path.join(folder, table["file"]))
    return doc


def _default_name(source: str) -> str:
    if source.startswith("<"):
        return "scene"
    stem = os.path.splitext(os.path.basename(source))[0]
    name = re.sub(r"[^A-Za-z0-9_-]", "_", stem)
    return name if name and not name[0].isdigit() and name[0] != "-" else f"scene_{name}"


_SECTIONS = {
    "circle": lambda p: circle(p["diameter"]),
    "rectangle": lambda p: rectangle(p["width"], p["height"]),
    "tube": lambda p: tube(p["outer_diameter"], p["inner_diameter"]),
    "ellipse": lambda p: ellipse(p["width"], p["height"]),
}

_CENTERLINES = {
    "line": lambda p, roll: Line(p["start"], p["end"], p["up"], section_roll=roll),
    "arc": lambda p, roll: Arc(p["start"], p["tangent"], p["normal"], p["radius"], math.radians(p["angle"]),
                               section_roll=roll),
    "circle": lambda p, roll: Circle(p["center"], p["radius"], p["normal"], p["start_direction"],
                                     section_roll=roll),
    "helix": lambda p, roll: Helix(p["center"], p["axis"], p["radius"], p["pitch"], p["turns"],
                                   p["start_direction"], section_roll=roll),
    "curve": lambda p, roll: Curve(p["points"], p["up"], p["closed"], section_roll=roll),
}


def _static(p: dict) -> StaticSettings:
    return StaticSettings(load_steps=p["load_steps"], max_iterations=p["max_iterations"],
                          residual_tolerance=p["tolerance"], line_search=p["line_search"], chart=p["chart"])


def _dynamic(p: dict) -> DynamicSettings:
    static = StaticSettings(line_search=p["line_search"])
    if p["load_steps"] is not None:
        static = StaticSettings(load_steps=p["load_steps"], line_search=p["line_search"])
    return DynamicSettings(
        duration=p["duration"], dt=p["dt"], fps=p["fps"], integrator=p["integrator"],
        rho_inf=1.0 if p["rho_inf"] is None else p["rho_inf"], adaptive=p["adaptive"], start=p["start"],
        initial_velocity=_array(p["initial_velocity"]), dt_min=p["dt_min"], dt_max=p["dt_max"],
        target_iterations=p["target_iterations"], error_tolerance=p["error_tolerance"],
        max_iterations=p["max_iterations"], residual_tolerance=p["tolerance"], line_search=p["line_search"],
        chart=p["chart"], static=static,
    )


def _arclength(p: dict) -> ArcLengthSettings:
    return ArcLengthSettings(target=p["target"], initial_step=p["initial_step"], max_step=p["max_step"],
                             min_step=p["min_step"], target_iterations=p["target_iterations"],
                             max_iterations=p["max_iterations"], max_points=p["max_points"],
                             residual_tolerance=p["tolerance"], eigenvalues=p["eigenvalues"], chart=p["chart"],
                             stops=p["stops"] or ())


_ANALYSES = {"static": _static, "dynamic": _dynamic, "arclength": _arclength}
"""Builders of the solver settings per analysis kind (the schema's ANALYSIS variants)."""


class _Builder:
    """Turns checked scene data into model objects, naming the key path of every failure."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.rods: dict[str, Rod] = {}

    def fail(self, path: KeyPath, reason: str):
        raise SceneError(reason, file=self.source, key=format_path(path))

    @contextmanager
    def at(self, path: KeyPath) -> Iterator[None]:
        """Re-raise the model's own errors (and float overflow) as SceneErrors at `path`."""
        try:
            with np.errstate(all="ignore"):
                yield
        except SceneError:
            raise
        except (ModelError, np.linalg.LinAlgError) as exc:
            raise SceneError(str(exc), file=self.source, key=format_path(path)) from exc
        except ArithmeticError as exc:  # e.g. a diameter of 1e300 overflows its fourth power
            raise SceneError(f"numbers out of range: the computation overflowed ({type(exc).__name__})",
                             file=self.source, key=format_path(path)) from exc

    # -------------------------------------------------------------------- the parts

    def scene(self, data: dict) -> Scene:
        name = data["scene"]["name"] or _default_name(self.source)
        materials = {}
        for key, m in data["materials"].items():
            with self.at(("materials", key)):
                materials[key] = Material.from_moduli(
                    m["youngs_modulus"], poisson_ratio=m["poisson_ratio"], shear_modulus=m["shear_modulus"],
                    density=m["density"], name=key,
                )
        for key, r in data["rods"].items():
            self.rods[key] = self.rod(key, r, materials)
        grooms, groom_clamps = [], []
        for key, g in data["grooms"].items():
            groom, clamps = self.groom(key, g, materials)
            grooms.append(groom)
            groom_clamps += clamps
        if not self.rods:
            self.fail(("rods",), "a scene needs at least one rod ([rods.NAME]) or groom ([grooms.NAME])")
        constraints = [self.constraint(c, ("constraints", i)) for i, c in enumerate(data["constraints"])]
        loads = [self.load(item, ("loads", i)) for i, item in enumerate(data["loads"])]
        damping = self.damping(data["damping"])
        colliders = [self.collider(c, ("colliders", i)) for i, c in enumerate(data["colliders"])]
        contact = None
        if data["contact"] is not None:
            c = data["contact"]
            with self.at(("contact",)):
                contact = ContactSettings(c["friction"], c["thickness"], c["dhat"], c["stiffness"], c["segments"],
                                          c["slip_speed"])
        with self.at(()):
            model = Model(tuple(self.rods.values()), tuple(constraints + groom_clamps), tuple(loads),
                          np.array(data["scene"]["gravity"]), name, damping, tuple(colliders), contact, tuple(grooms))
        if model.has_contact:
            with self.at(("colliders",) if colliders else ("rods",)):
                model.contact_system.check(model.mesh.rest_state, "rest")
        if constraints or groom_clamps:
            with self.at(("constraints",) if constraints else ("grooms",)):
                # moving supports may meet only later: check at t = 0 and at the motions' times
                for t in _motion_times(constraints + groom_clamps):
                    reduction = reduce(model, 1.0, t)
                    if not np.all(np.isfinite(reduction.particular)):
                        raise ModelError("the constraints cannot be resolved (non-finite prescribed values"
                                         + (f" at t = {t:g} s)" if t else ")"))
        analysis = data["analysis"]
        if analysis["kind"] == "arclength":
            for key, rod in self.rods.items():
                if rod.rest_shape != "centerline":
                    self.fail(("rods", key, "rest_shape"), "a rod laid bent needs a static or dynamic analysis: "
                              "the arc-length path starts from a stress-free reference")
        with self.at(("analysis",)):
            settings = _ANALYSES[analysis["kind"]](analysis)
        out = data["output"]
        probes = []
        for i, p in enumerate(out["probes"]):
            path = ("output", "probes", i)
            probes.append(Probe(p["rod"], p["at"], self.arc_length(p["rod"], p["at"], path)))
        with self.at(("output", "bake")):
            bake = BakeOptions(**{k: v for k, v in out["bake"].items() if k != "name"}, skin=out["skin"],
                               mesh=out["mesh"])
        with self.at(("output", "render")):
            render = PreviewOptions(**out["render"])
        tubes = out["log"]["tubes"]
        return Scene(name, model, Analysis(analysis["kind"], settings),
                     Output(out["dir"] if out["dir"] is not None else os.path.join("out", name), tuple(probes),
                            out["usd"], bake, out["bake"]["name"] or name,
                            mcap=out["mcap"], mcap_tubes=out["usd"] if tubes is None else tubes,
                            preview=out["preview"], render=render),
                     self.source)

    def rod(self, key: str, r: dict, materials: dict[str, Material]) -> Rod:
        path = ("rods", key)
        if r["material"] not in materials:
            self.fail(path + ("material",), f"unknown material {r['material']!r}"
                      f"{suggest(r['material'], materials)}; materials are: {', '.join(materials)}")
        with self.at(path + ("section",)):
            section = _SECTIONS[r["section"]["shape"]](r["section"])
            props = (section.area, section.i2, section.i3, section.torsion_constant)
            if not all(math.isfinite(x) and x > 0 for x in props):
                raise ModelError("the section's dimensions are out of range (area, bending or torsion "
                                 "constant not a positive finite number)")
        c = r["centerline"]
        with self.at(path + ("centerline",)):
            if c["kind"] == "usd":
                centerline = self.usd_centerline(c, path + ("centerline",))
            else:
                centerline = _CENTERLINES[c["kind"]](c, math.radians(c["section_roll"]))
            length = centerline.length
            if not (math.isfinite(length) and length > 0):
                raise ModelError(f"the centerline's length is not a positive finite number ({length!r} m)")
            points = centerline.evaluate(np.linspace(0.0, length, 5))
            if not all(np.all(np.isfinite(a)) for a in points):
                raise ModelError("the centerline cannot be evaluated (coordinates out of range)")
        if centerline.closed and r["elements"] < 3:
            self.fail(path + ("elements",), f"a closed rod needs at least 3 elements, got {r['elements']}")
        if r["twist_turns"] and not centerline.closed:
            self.fail(path + ("twist_turns",), "needs a closed centerline (twist an open rod through its supports)")
        material = materials[r["material"]]
        stiffness = [material.youngs_modulus * section.area, material.shear_modulus * section.torsion_constant,
                     material.youngs_modulus * section.i2, material.density * section.area]
        if not all(math.isfinite(x) for x in stiffness) or not all(x > 0 for x in stiffness[:3]):
            self.fail(path, "the stiffness (E A, G J, E I) or the mass per length is out of range")
        with self.at(path):
            return Rod(key, centerline, section, material, r["elements"], r["twist_turns"], r["self_contact"],
                       r["contact_radius"], r["stretch_scale"], r["rest_shape"])

    def groom(self, key: str, g: dict, materials: dict[str, Material]) -> tuple[Groom, list[Clamp]]:
        """A groom's strands as rods (added to self.rods) and their root clamps."""
        path = ("grooms", key)
        if g["material"] is not None and g["material"] not in materials:
            self.fail(path + ("material",), f"unknown material {g['material']!r}{suggest(g['material'], materials)}")
        material = KERATIN if g["material"] is None else materials[g["material"]]
        root = g["root"]
        animation = None
        with self.at(path + ("root",)):
            if root["kind"] == "sphere":
                vertices, faces = Sphere(center=root["center"], radius=root["radius"]).surface(1.0)
            elif root["kind"] == "usd":
                from ..usd import read_mesh

                try:
                    cache = read_mesh(Path(_folder(self.source)) / root["file"], root["prim"])
                except UsdError as exc:
                    self.fail(path + ("root", exc.field if exc.field in ("file", "prim") else "prim"), str(exc))
                if g["motion"] is not None and len(cache.times) > 1:
                    self.fail(path + ("motion",), "the root mesh is a point cache and moves by itself: "
                                                  "give no motion")
                vertices, faces = cache.vertices[0], cache.faces
                animation = (cache.times, cache.vertices) if len(cache.times) > 1 else None
            else:
                vertices, faces = self.mesh_file(root, path + ("root",)).surface(1.0)
        with self.at(path + ("motion",)):
            surface = RootSurface(vertices, faces, _motion(g["motion"]), animation=animation)
        if g["generate"] is not None:
            with self.at(path + ("generate",)):
                strands = generate(surface, Generate(**g["generate"]), points_per_strand=4 * g["elements"] + 1)
            widths = g["width"]
        else:
            strands, widths = self.groom_curves(g["curves"], g["width"], path + ("curves",))
        names = [f"{key}_{i:04d}" for i in range(len(strands))]
        taken = [n for n in names if n in self.rods]
        if taken:
            self.fail(path, f"its strands are named {names[0]} ... {names[-1]}, but rod {taken[0]!r} exists")
        with self.at(path):
            rods, clamps, widths = groom_rods(key, strands, widths, surface, g["elements"], material,
                                              g["stretch_scale"])
            render = None
            if g["render"] is not None:
                starts = evaluate_centerlines([r.centerline for r in rods], [np.zeros(1)] * len(rods))
                roots = np.array([p.positions[0] for p in starts])
                render = render_strands(surface, roots, g["render"]["count"], g["render"]["seed"])
        self.rods.update((r.name, r) for r in rods)
        return Groom(key, tuple(names), widths, surface, render), clamps

    def groom_curves(self, c: dict, width: float, path: KeyPath) -> tuple[list, np.ndarray]:
        """The strands of a BasisCurves prim as centerlines (cubic curves exactly, as Bezier chains;
        linear ones as the smooth curve through their points) and their widths (each curve's mean
        width, or `width` where the prim has none)."""
        from ..usd import read_curves

        file = Path(_folder(self.source)) / c["file"]
        try:
            curves, widths = read_curves(file, c["prim"], c["time"])
        except UsdError as exc:
            self.fail(path + (exc.field if exc.field in ("file", "prim", "time") else "prim",), str(exc))
        strands = []
        for i, curve in enumerate(curves):
            with self.at(path + ("prim",)):
                if curve.periodic:
                    raise ModelError(f"curve {i} is periodic; a strand has a root and a tip")
                if curve.kind == "linear":
                    strands.append(curve.points)  # the curves through them, built together below
                else:
                    control = bezier_from_basis(curve.points, curve.kind, False)
                    strands.append(BezierCurve(control, up_for(control)))
        with self.at(path + ("prim",)):
            strands = strand_centerlines(strands)
        sizes = np.array([width if w is None else float(np.mean(w)) for w in widths])
        return strands, sizes

    def usd_centerline(self, c: dict, path: KeyPath):
        """A centerline read from a BasisCurves prim; a file name is relative to the scene's folder."""
        from ..usd import centerline_from_usd

        file = os.path.join(_folder(self.source), c["file"])
        try:
            return centerline_from_usd(file, c["prim"], c["curve"], c["time"], c["up"],
                                       section_roll=math.radians(c["section_roll"]))
        except UsdError as exc:
            self.fail(path + (exc.field,), str(exc))

    def collider(self, c: dict, path: KeyPath):
        """A collider of `[[colliders]]`; mesh files resolve against the scene file's folder."""
        kind = c["kind"]
        with self.at(path + ("motion",)):
            common = {"friction": c["friction"], "motion": _motion(c["motion"])}
        with self.at(path):
            if kind == "plane":
                return Plane(point=c["point"], normal=c["normal"], **common)
            if kind == "sphere":
                return Sphere(center=c["center"], radius=c["radius"], **common)
            if kind == "capsule":
                return Capsule(a=c["a"], b=c["b"], radius=c["radius"], **common)
            if kind == "box":
                return Box(center=c["center"], size=c["size"], rotation=c["rotation"], **common)
        return self.mesh_file(c, path, **common)

    def mesh_file(self, c: dict, path: KeyPath, **kwargs) -> MeshCollider:
        """The mesh of a table of _MESH_FILE keys (a mesh collider, a groom's root), read and
        placed; its file resolves against the scene file's folder."""
        file = Path(_folder(self.source)) / c["file"]  # an absolute file name stays as it is
        with self.at(path + ("file",)):
            if not file.is_file():
                raise ModelError(f"no such mesh file: {str(file)!r}")
            return MeshCollider.from_file(file, c["scale"], c["translation"], c["rotation"], **kwargs)

    def rod_named(self, name: str, path: KeyPath) -> Rod:
        if name not in self.rods:
            self.fail(path, f"unknown rod {name!r}{suggest(name, self.rods)}; rods are: {', '.join(self.rods)}")
        return self.rods[name]

    def arc_length(self, rod_name: str, at: str | float, path: KeyPath, key: str = "at") -> float:
        rod = self.rod_named(rod_name, path + ("rod",))
        with self.at(path + (key,)):
            return rod.arc_length(at, "arc length")

    def damping(self, d: dict | None) -> Damping:
        if d is None:
            return Damping()
        with self.at(("damping",)):
            if d["ratios"] is not None:
                if d["frequencies"][0] == d["frequencies"][1]:
                    self.fail(("damping", "frequencies"), "the two frequencies must differ")
                return Damping.from_ratios(d["ratios"], d["frequencies"])
            return Damping(d["alpha"] or 0.0, d["beta"] or 0.0)

    def motion(self, c: dict, path: KeyPath):
        """The Spin or Keyframes of a pin or clamp, or None."""
        m = c["motion"]
        if m is None:
            return None
        path = path + ("motion",)
        pin = c["kind"] == "pin"
        if m["kind"] == "spin":
            if pin:
                self.fail(path + ("kind",), "a spin turns the held frame about the held point, which a pin "
                                            "does not hold (the point would not move); use a clamp")
            with self.at(path):
                return _motion(m)
        if pin and m["rotations"] is not None:
            self.fail(path + ("rotations",), "a pin holds only the point, not the section's orientation; "
                                             "give positions only, or use a clamp")
        if m["positions"] is not None and c["position"] is not None:
            self.fail(path[:-1] + ("position",), "give position or motion positions, not both "
                                                 "(the keyframes place the held point)")
        with self.at(path):
            return _motion(m)

    def constraint(self, c: dict, path: KeyPath):
        kind = c["kind"]
        s = self.arc_length(c["rod"], c["at"], path)
        if kind == "pin":
            return Pin(c["rod"], c["at"], _array(c["position"]), self.motion(c, path))
        if kind == "clamp":
            rotate = c["rotate"]
            if rotate is not None:
                with self.at(path + ("rotate",)):
                    rotate = Rotate(np.array(rotate["axis"]), math.radians(rotate["angle"]))
            with self.at(path):
                return Clamp(c["rod"], c["at"], _array(c["position"]), _array(c["direction"]),
                             math.radians(c["roll"]), self.motion(c, path), rotate, _array(c["slide"]))
        if kind == "fix":
            with self.at(path + ("at",)):
                self.rods[c["rod"]].node_at(s, "arc length")
            return Fix(c["rod"], c["at"], {k: v for k, v in c["values"].items() if v is not None})
        if kind == "joint":
            self.rod_named(c["other"], path + ("other",))
            with self.at(path + ("other_at",)):
                self.rods[c["other"]].arc_length(c["other_at"], "arc length")
            return Joint(c["rod"], c["at"], c["other"], c["other_at"])
        raise AssertionError(f"no builder for constraint kind {kind!r}")  # the schema lists the kinds

    def load(self, item: dict, path: KeyPath):
        kind = item["kind"]
        if kind == "distributed_force":
            self.rod_named(item["rod"], path + ("rod",))
            return DistributedForce(item["rod"], np.array(item["force"]))
        self.arc_length(item["rod"], item["at"], path)
        if kind == "point_force":
            return PointForce(item["rod"], item["at"], np.array(item["force"]))
        if kind == "point_moment":
            return PointMoment(item["rod"], item["at"], np.array(item["moment"]), item["follower"])
        raise AssertionError(f"no builder for load kind {kind!r}")


def _motion(m: dict | None) -> Spin | Keyframes | None:
    """A checked `motion` table as a Spin or Keyframes (None for none)."""
    if m is None:
        return None
    if m["kind"] == "spin":
        return Spin(np.array(m["axis"]), m["omega0"] or 0.0, m["alpha"] or 0.0, _array(m["times"]), _array(m["omega"]))
    return Keyframes(_array(m["times"]), _array(m["positions"]), _array(m["rotations"]), m["interpolation"])


def _array(value) -> np.ndarray | None:
    return None if value is None else np.array(value, dtype=float)


MAX_CHECK_TIMES = 64


def _motion_times(constraints) -> list[float]:
    """t = 0 and the key times of every moving support (a sample of at most MAX_CHECK_TIMES)."""
    times = {0.0}
    for con in constraints:
        motion = getattr(con, "motion", None)
        if motion is not None and motion.times is not None:
            times.update(float(t) for t in motion.times)
    times = sorted(times)
    if len(times) > MAX_CHECK_TIMES:
        times = [times[int(i)] for i in np.linspace(0, len(times) - 1, MAX_CHECK_TIMES)]
    return times

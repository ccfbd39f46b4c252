"""Scene files (TOML) -> Scene: the Model, the analysis settings and what to write.

Loading checks everything that can be checked without solving (keys, types, names, arc lengths,
geometry, conflicting constraints), so a scene that loads can be run. Every problem becomes one
SceneError "FILE: key.path: reason".
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Iterator

import numpy as np

from ..constraints import reduce
from ..errors import ModelError, SceneError
from ..model import (
    Arc, Circle, Clamp, Curve, DistributedForce, Fix, Helix, Joint, Line, Material, Model, Pin,
    PointForce, PointMoment, Rod, circle, ellipse, rectangle, tube,
)
from ..solvers.static import StaticSettings
from .schema import SCENE, Invalid, KeyPath, format_path, suggest


@dataclass(frozen=True)
class Analysis:
    """What to compute: `kind` ("static") and the solver's settings."""

    kind: str
    settings: StaticSettings


@dataclass(frozen=True)
class Probe:
    """A point reported in summary.json: `at` as written, `s` the arc length it resolves to [m]."""

    rod: str
    at: str | float
    s: float


@dataclass(frozen=True)
class Output:
    """Output folder (relative to the working directory unless absolute) and probes."""

    dir: str
    probes: tuple[Probe, ...] = ()


@dataclass(frozen=True)
class Scene:
    """A loaded, fully checked scene."""

    name: str
    model: Model
    analysis: Analysis
    output: Output
    source: str


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and check a scene file; every problem raises one SceneError naming the file."""
    source = os.fspath(path)
    try:
        with open(source, "rb") as fh:
            doc = tomllib.load(fh)
    except FileNotFoundError:
        raise SceneError("no such file", file=source) from None
    except IsADirectoryError:
        raise SceneError("is a folder, not a scene file", file=source) from None
    except OSError as exc:
        raise SceneError(f"cannot read the file: {exc.strerror or exc}", file=source) from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"invalid TOML: {exc}", file=source) from None
    except UnicodeDecodeError as exc:
        raise SceneError(f"invalid TOML: not UTF-8 text (byte {exc.start})", file=source) from None
    return scene_from_dict(doc, source=source)


def scene_from_dict(doc: Any, source: str = "<dict>") -> Scene:
    """Check a parsed scene document (as tomllib returns it) and build the Scene."""
    try:
        data = SCENE.convert(doc, ())
    except Invalid as exc:
        raise SceneError(exc.reason, file=source, key=format_path(exc.path)) from None
    return _Builder(source).scene(data)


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
                          residual_tolerance=p["tolerance"], line_search=p["line_search"])


_ANALYSES = {"static": _static}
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
        constraints = [self.constraint(c, ("constraints", i)) for i, c in enumerate(data["constraints"])]
        loads = [self.load(item, ("loads", i)) for i, item in enumerate(data["loads"])]
        with self.at(()):
            model = Model(tuple(self.rods.values()), tuple(constraints), tuple(loads),
                          np.array(data["scene"]["gravity"]), name)
        if constraints:
            with self.at(("constraints",)):
                reduction = reduce(model, 1.0)
                if not np.all(np.isfinite(reduction.particular)):
                    raise ModelError("the constraints cannot be resolved (non-finite prescribed values)")
        analysis = data["analysis"]
        with self.at(("analysis",)):
            settings = _ANALYSES[analysis["kind"]](analysis)
        out = data["output"]
        probes = []
        for i, p in enumerate(out["probes"]):
            path = ("output", "probes", i)
            probes.append(Probe(p["rod"], p["at"], self.arc_length(p["rod"], p["at"], path)))
        return Scene(name, model, Analysis(analysis["kind"], settings),
                     Output(out["dir"] if out["dir"] is not None else os.path.join("out", name), tuple(probes)),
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
            centerline = _CENTERLINES[c["kind"]](c, math.radians(c["section_roll"]))
            length = centerline.length
            if not (math.isfinite(length) and length > 0):
                raise ModelError(f"the centerline's length is not a positive finite number ({length!r} m)")
            points = centerline.evaluate(np.linspace(0.0, length, 5))
            if not all(np.all(np.isfinite(a)) for a in points):
                raise ModelError("the centerline cannot be evaluated (coordinates out of range)")
        if centerline.closed and r["elements"] < 3:
            self.fail(path + ("elements",), f"a closed rod needs at least 3 elements, got {r['elements']}")
        material = materials[r["material"]]
        stiffness = [material.youngs_modulus * section.area, material.shear_modulus * section.torsion_constant,
                     material.youngs_modulus * section.i2, material.density * section.area]
        if not all(math.isfinite(x) for x in stiffness) or not all(x > 0 for x in stiffness[:3]):
            self.fail(path, "the stiffness (E A, G J, E I) or the mass per length is out of range")
        with self.at(path):
            return Rod(key, centerline, section, material, r["elements"])

    def rod_named(self, name: str, path: KeyPath) -> Rod:
        if name not in self.rods:
            self.fail(path, f"unknown rod {name!r}{suggest(name, self.rods)}; rods are: {', '.join(self.rods)}")
        return self.rods[name]

    def arc_length(self, rod_name: str, at: str | float, path: KeyPath, key: str = "at") -> float:
        rod = self.rod_named(rod_name, path + ("rod",))
        with self.at(path + (key,)):
            return rod.arc_length(at, "arc length")

    def constraint(self, c: dict, path: KeyPath):
        kind = c["kind"]
        s = self.arc_length(c["rod"], c["at"], path)
        if kind == "pin":
            return Pin(c["rod"], c["at"], _array(c["position"]))
        if kind == "clamp":
            return Clamp(c["rod"], c["at"], _array(c["position"]), _array(c["direction"]), math.radians(c["roll"]))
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


def _array(value) -> np.ndarray | None:
    return None if value is None else np.array(value, dtype=float)

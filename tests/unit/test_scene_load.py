"""Scene loading: good files build the right model; every kind of bad input is one SceneError
"FILE: key.path: reason"."""

from __future__ import annotations

import copy
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

from ropekit import (
    Arc, Circle, Clamp, Curve, Damping, DistributedForce, Fix, Helix, Joint, Keyframes, Line, Pin, PointForce,
    PointMoment, Spin,
)
from ropekit.errors import SceneError
from ropekit.scene import load_scene, scene_from_dict, schema
from ropekit.solvers.dynamic import DynamicSettings
from ropekit.solvers.static import StaticSettings

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "scene-format.md"


def base() -> dict:
    """A small valid scene document."""
    return {
        "scene": {"name": "test", "gravity": [0, 0, -9.81]},
        "materials": {"steel": {"youngs_modulus": 200e9, "poisson_ratio": 0.3, "density": 7850}},
        "rods": {"rope": {
            "material": "steel", "elements": 10,
            "section": {"shape": "circle", "diameter": 0.01},
            "centerline": {"kind": "line", "start": [0, 0, 0], "end": [1, 0, 0]},
        }},
        "constraints": [{"kind": "clamp", "rod": "rope", "at": "start"}],
        "loads": [{"kind": "point_force", "rod": "rope", "at": "end", "force": [0, 0, -1]}],
    }


def error_of(doc, source="scene.toml") -> SceneError:
    with pytest.raises(SceneError) as info:
        scene_from_dict(doc, source=source)
    return info.value


def edited(edit) -> dict:
    doc = copy.deepcopy(base())
    edit(doc)
    return doc


def rope(doc):
    return doc["rods"]["rope"]


# ----------------------------------------------------------------------------- good scenes


def test_base_scene_builds_the_model():
    scene = scene_from_dict(base())
    model = scene.model
    assert scene.name == "test" and model.name == "test" and scene.source == "<dict>"
    (rod,) = model.rods
    assert rod.name == "rope" and rod.elements == 10 and rod.length == pytest.approx(1.0)
    assert rod.section.shape == "circle" and rod.section.width == 0.01
    assert rod.material.shear_modulus == pytest.approx(200e9 / (2 * 1.3))
    assert rod.material.density == 7850
    np.testing.assert_array_equal(model.gravity, [0, 0, -9.81])
    assert isinstance(model.constraints[0], Clamp) and model.constraints[0].roll == 0.0
    assert isinstance(model.loads[0], PointForce)
    np.testing.assert_array_equal(model.loads[0].force, [0, 0, -1])


def test_defaults():
    doc = base()
    del doc["scene"], doc["constraints"], doc["loads"]
    scene = scene_from_dict(doc, source="some/dir/my-scene.toml")
    defaults = StaticSettings()
    assert scene.name == "my-scene"
    assert scene.analysis.kind == "static"
    assert scene.analysis.settings == defaults
    assert scene.output.dir == str(Path("out") / "my-scene") and scene.output.probes == ()
    np.testing.assert_array_equal(scene.model.gravity, [0, 0, 0])
    assert scene.model.constraints == () and scene.model.loads == ()
    line = scene.model.rods[0].centerline
    np.testing.assert_allclose(line.evaluate(0.0).frames[0], np.eye(3))  # up defaults to +z
    assert scene_from_dict(doc).name == "scene"


def test_analysis_and_output_settings():
    doc = base()
    doc["analysis"] = {"kind": "static", "load_steps": 4, "max_iterations": 7, "tolerance": 1e-6, "line_search": False}
    doc["output"] = {"dir": "results/x", "probes": [{"rod": "rope", "at": "end"}, {"rod": "rope", "at": 0.25}]}
    scene = scene_from_dict(doc)
    assert scene.analysis.settings == StaticSettings(load_steps=4, max_iterations=7, residual_tolerance=1e-6,
                                                     line_search=False)
    assert scene.output.dir == "results/x"
    assert [(p.rod, p.at, p.s) for p in scene.output.probes] == [("rope", "end", 1.0), ("rope", 0.25, 0.25)]


def test_chart_and_twisted_rings():
    doc = base()
    doc["analysis"] = {"chart": "euler321"}
    assert scene_from_dict(doc).analysis.settings.chart == "euler321"
    assert scene_from_dict(base()).analysis.settings.chart == "adaptive"
    rope(doc)["centerline"] = {"kind": "circle", "center": [0, 0, 0], "radius": 0.2, "normal": [0, 0, 1],
                               "start_direction": [1, 0, 0]}
    rope(doc)["twist_turns"] = -2
    doc["constraints"], doc["loads"] = [], []
    assert scene_from_dict(doc).model.rods[0].twist_turns == -2


def test_rest_shape():
    doc = base()
    assert scene_from_dict(doc).model.rods[0].rest_shape == "centerline"
    rope(doc)["rest_shape"] = "straight"
    assert scene_from_dict(doc).model.rods[0].rest_shape == "straight"


def test_degrees_become_radians():
    doc = base()
    rope(doc)["centerline"] = {"kind": "arc", "start": [0, 0, 0], "tangent": [1, 0, 0], "normal": [0, 0, 1],
                               "radius": 2.0, "angle": 90, "section_roll": 30}
    doc["constraints"][0]["roll"] = 45
    scene = scene_from_dict(doc)
    arc = scene.model.rods[0].centerline
    assert isinstance(arc, Arc)
    assert arc.angle == pytest.approx(math.pi / 2) and arc.length == pytest.approx(math.pi)
    assert arc.section_roll == pytest.approx(math.pi / 6)
    assert scene.model.constraints[0].roll == pytest.approx(math.pi / 4)


def test_every_section_and_centerline():
    sections = [
        ({"shape": "rectangle", "width": 0.02, "height": 0.001}, ("rectangle", 0.02, 0.001)),
        ({"shape": "tube", "outer_diameter": 0.01, "inner_diameter": 0.008}, ("tube", 0.01, 0.01)),
        ({"shape": "ellipse", "width": 0.006, "height": 0.003}, ("ellipse", 0.006, 0.003)),
    ]
    for table, (shape, width, height) in sections:
        section = scene_from_dict(edited(lambda d, t=table: rope(d).update(section=t))).model.rods[0].section
        assert (section.shape, section.width, section.height) == (shape, width, height)
    centerlines = [
        ({"kind": "circle", "center": [0, 0, 0], "radius": 0.5, "normal": [0, 1, 0], "start_direction": [0, 0, 1]},
         Circle, math.pi, True),
        ({"kind": "helix", "center": [0, 0, 0], "axis": [0, 0, 1], "radius": 0.02, "pitch": 0.0, "turns": 2},
         Helix, 2 * 2 * math.pi * 0.02, False),
        ({"kind": "curve", "points": [[0, 0, 0], [1, 0, 0], [1, 1, 0]], "up": [0, 0, 1]}, Curve, None, False),
        ({"kind": "curve", "points": [[0, 0, 0], [1, 0, 0], [1, 1, 0]], "closed": True}, Curve, None, True),
    ]
    for table, cls, length, closed in centerlines:
        rod = scene_from_dict(edited(lambda d, t=table: rope(d).update(centerline=t))).model.rods[0]
        assert isinstance(rod.centerline, cls) and rod.closed == closed
        if length is not None:
            assert rod.length == pytest.approx(length)


def test_every_constraint_and_load():
    doc = base()
    rope(doc)["centerline"]["up"] = [0, 1, 0]
    doc["rods"]["other"] = copy.deepcopy(rope(doc))
    doc["rods"]["other"]["material"] = "soft"
    doc["materials"]["soft"] = {"youngs_modulus": 1e6, "shear_modulus": 4e5, "density": 0}
    doc["constraints"] = [
        {"kind": "clamp", "rod": "rope", "at": "start", "position": [0, 0, 0.1], "direction": [0, 0, -1], "roll": 0},
        {"kind": "pin", "rod": "other", "at": "end", "position": [1, 0, 0.2]},
        {"kind": "fix", "rod": "other", "at": 0.5, "values": {"phi": 0.25, "w": 0.0}},
        {"kind": "joint", "rod": "rope", "at": "end", "other": "other", "other_at": "start"},
    ]
    doc["loads"] = [
        {"kind": "point_moment", "rod": "rope", "at": 0.3, "moment": [0, 1, 0], "follower": True},
        {"kind": "point_moment", "rod": "rope", "at": 0.3, "moment": [0, 1, 0]},
        {"kind": "distributed_force", "rod": "other", "force": [0, 0, -2]},
    ]
    model = scene_from_dict(doc).model
    clamp, pin, fix, joint = model.constraints
    assert isinstance(clamp, Clamp) and list(clamp.direction) == [0, 0, -1] and list(clamp.position) == [0, 0, 0.1]
    assert isinstance(pin, Pin) and list(pin.position) == [1, 0, 0.2]
    assert isinstance(fix, Fix) and fix.values == {"phi": 0.25, "w": 0.0}
    assert isinstance(joint, Joint) and (joint.other, joint.other_at) == ("other", "start")
    follower, dead, distributed = model.loads
    assert isinstance(follower, PointMoment) and follower.follower and not dead.follower
    assert isinstance(distributed, DistributedForce)
    assert model.rod("other").material.shear_modulus == 4e5


def test_load_scene_reads_toml(tmp_path):
    path = tmp_path / "blade.toml"
    path.write_text(
        '[materials.ti]\nyoungs_modulus = 127e9\npoisson_ratio = 0.36\ndensity = 4430\n'
        '[rods.blade]\nmaterial = "ti"\nelements = 4\n'
        'section = { shape = "rectangle", width = 0.0508, height = 0.00045 }\n'
        'centerline = { kind = "line", start = [0, 0, 0], end = [0.479, 0, 0] }\n'
    )
    scene = load_scene(path)
    assert scene.name == "blade" and scene.source == str(path)
    assert isinstance(scene.model.rods[0].centerline, Line)


def test_dynamic_analysis_settings():
    doc = base()
    doc["analysis"] = {"kind": "dynamic", "duration": 2.5}
    defaults = DynamicSettings(duration=2.5)
    settings = scene_from_dict(doc).analysis.settings
    assert scene_from_dict(doc).analysis.kind == "dynamic"
    for key in ("duration", "dt", "fps", "integrator", "rho_inf", "adaptive", "start", "initial_velocity", "dt_min",
                "dt_max", "target_iterations", "max_iterations", "residual_tolerance", "line_search", "static"):
        assert getattr(settings, key) == getattr(defaults, key), key
    doc["analysis"] = {"kind": "dynamic", "duration": 4, "dt": 0.002, "fps": 100, "integrator": "generalized_alpha",
                       "rho_inf": 0.5, "adaptive": False, "start": "static", "load_steps": 3, "dt_min": 1e-6,
                       "dt_max": 0.005, "target_iterations": 3, "max_iterations": 9, "tolerance": 1e-7,
                       "line_search": False}
    s = scene_from_dict(doc).analysis.settings
    assert (s.duration, s.dt, s.fps, s.integrator, s.rho_inf, s.adaptive, s.start) == \
        (4.0, 0.002, 100.0, "generalized_alpha", 0.5, False, "static")
    assert (s.dt_min, s.dt_max, s.target_iterations, s.max_iterations, s.residual_tolerance, s.line_search) == \
        (1e-6, 0.005, 3, 9, 1e-7, False)
    assert s.static.load_steps == 3 and s.static.line_search is False
    doc["analysis"] = {"kind": "dynamic", "duration": 1, "start": "velocity", "initial_velocity": [0, 1, 2]}
    s = scene_from_dict(doc).analysis.settings
    assert s.start == "velocity" and s.initial_velocity.tolist() == [0.0, 1.0, 2.0]


def test_damping():
    doc = base()
    assert scene_from_dict(doc).model.damping == Damping()
    doc["damping"] = {"alpha": 0.5}
    assert scene_from_dict(doc).model.damping == Damping(0.5, 0.0)
    doc["damping"] = {"alpha": 0.5, "beta": 1e-4}
    assert scene_from_dict(doc).model.damping == Damping(0.5, 1e-4)
    doc["damping"] = {"ratios": [0.02, 0.05], "frequencies": [1, 20]}
    damping = scene_from_dict(doc).model.damping
    expected = Damping.from_ratios((0.02, 0.05), (1.0, 20.0))
    assert damping.alpha == pytest.approx(expected.alpha) and damping.beta == pytest.approx(expected.beta)
    for f, z in ((1.0, 0.02), (20.0, 0.05)):
        w = 2 * math.pi * f
        assert damping.alpha / (2 * w) + damping.beta * w / 2 == pytest.approx(z)


def test_motions():
    doc = base()
    doc["constraints"] = [{"kind": "clamp", "rod": "rope", "at": "start",
                           "motion": {"kind": "spin", "axis": [0, 0, 2], "omega0": 1.0, "alpha": 6.5}}]
    (clamp,) = scene_from_dict(doc).model.constraints
    assert isinstance(clamp.motion, Spin)
    assert clamp.motion.axis.tolist() == [0, 0, 1] and (clamp.motion.omega0, clamp.motion.alpha) == (1.0, 6.5)
    assert clamp.motion.angle(2.0) == pytest.approx(1.0 * 2 + 6.5 * 4 / 2)
    doc["constraints"][0]["motion"] = {"kind": "spin", "axis": [1, 0, 0], "alpha": 2}
    assert scene_from_dict(doc).model.constraints[0].motion.omega0 == 0.0
    doc["constraints"][0]["motion"] = {"kind": "spin", "axis": [1, 0, 0], "times": [0, 1, 2], "omega": [0, 1, 1]}
    spin = scene_from_dict(doc).model.constraints[0].motion
    assert spin.times.tolist() == [0, 1, 2] and spin.omega.tolist() == [0, 1, 1]
    doc["constraints"][0]["motion"] = {
        "kind": "keyframes", "times": [0, 0.5, 1], "positions": [[0, 0, 0], [0, 0, 0.1], [0, 0, 0.2]],
        "rotations": [[1, 0, 0, 0], [2, 0, 0, 0], [0, 0, 0, 3]], "interpolation": "linear"}
    doc["constraints"].append({"kind": "pin", "rod": "rope", "at": "end", "motion": {
        "kind": "keyframes", "times": [0, 1], "positions": [[1, 0, 0], [1, 0, 0.5]]}})
    clamp, pin = scene_from_dict(doc).model.constraints
    assert isinstance(clamp.motion, Keyframes) and clamp.motion.interpolation == "linear"
    np.testing.assert_allclose(clamp.motion.rotations, [[1, 0, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]])  # normalized
    np.testing.assert_allclose(clamp.motion.position(0.75, None), [0, 0, 0.15])
    assert isinstance(pin, Pin) and pin.motion.rotations is None and pin.motion.interpolation == "smooth"
    np.testing.assert_allclose(pin.motion.position(1.0, None), [1, 0, 0.5])


# ----------------------------------------------------------------------------- bad scenes

BAD = [
    # (edit, key path, reason pattern)
    (lambda d: d["materials"]["steel"].update(youngs_modulos=1.0), "materials.steel",
     r"unknown key 'youngs_modulos' \(did you mean 'youngs_modulus'\?\)"),
    (lambda d: d.update(rodz={}), None, r"unknown key 'rodz' \(did you mean 'rods'\?\)"),
    (lambda d: rope(d).update(colour="red"), "rods.rope", r"unknown key 'colour'"),
    (lambda d: rope(d)["section"].update(diameter=-1), "rods.rope.section.diameter",
     r"must be a positive number, got -1$"),
    (lambda d: rope(d)["section"].update(diameter=0), "rods.rope.section.diameter",
     r"must be a positive number, got 0"),
    (lambda d: rope(d)["section"].pop("diameter"), "rods.rope.section", r"missing required key 'diameter'"),
    (lambda d: rope(d).update(section={"shape": "rectangle", "width": 0.01}), "rods.rope.section",
     r"missing required key 'height'"),
    (lambda d: rope(d).update(section={"shape": "tube", "outer_diameter": 0.01, "inner_diameter": 0.01}),
     "rods.rope.section.inner_diameter", r"must be less than outer_diameter"),
    (lambda d: rope(d)["section"].update(shape="circel"), "rods.rope.section.shape",
     r"unknown shape 'circel' \(did you mean 'circle'\?\)"),
    (lambda d: rope(d)["section"].pop("shape"), "rods.rope.section", r"missing required key 'shape'"),
    (lambda d: rope(d).update(section="circle"), "rods.rope.section", r"expected a table, got string \"circle\""),
    (lambda d: d["materials"]["steel"].update(youngs_modulus="200e9"), "materials.steel.youngs_modulus",
     r"expected a number, got string \"200e9\""),
    (lambda d: d["materials"]["steel"].update(youngs_modulus=math.nan), "materials.steel.youngs_modulus",
     r"must be a finite number, got nan"),
    (lambda d: d["materials"]["steel"].update(density=-1), "materials.steel.density",
     r"must be a non-negative number, got -1"),
    (lambda d: d["materials"]["steel"].update(poisson_ratio=0.7), "materials.steel.poisson_ratio",
     r"must be a number in \(-1, 0.5\), got 0.7"),
    (lambda d: d["materials"]["steel"].update(shear_modulus=80e9), "materials.steel",
     r"give only one of 'poisson_ratio' and 'shear_modulus'"),
    (lambda d: d["materials"]["steel"].pop("poisson_ratio"), "materials.steel",
     r"give one of 'poisson_ratio' and 'shear_modulus'"),
    (lambda d: d["materials"]["steel"].pop("density"), "materials.steel", r"missing required key 'density'"),
    (lambda d: rope(d).update(elements=0), "rods.rope.elements", r"must be an integer in \[1, 100000\], got 0"),
    (lambda d: rope(d).update(elements=2.5), "rods.rope.elements", r"expected an integer, got float 2.5"),
    (lambda d: rope(d).update(elements=True), "rods.rope.elements", r"expected an integer, got boolean true"),
    (lambda d: rope(d).update(material="stel"), "rods.rope.material",
     r"unknown material 'stel' \(did you mean 'steel'\?\); materials are: steel"),
    (lambda d: d.pop("rods"), "rods", r"a scene needs at least one rod \(\[rods.NAME\]\) or groom"),
    (lambda d: d.update(rods={}), "rods", r"a scene needs at least one rod"),
    (lambda d: d["rods"].update({"my rope": rope(d)}), 'rods."my rope"', r"is not a valid name"),
    (lambda d: d["scene"].update(name="../elsewhere"), "scene.name", r"is not a valid name"),
    (lambda d: d["scene"].update(gravity=[0, -9.81]), "scene.gravity",
     r"expected an array of 3 numbers \[x, y, z\], got an array of 2 items"),
    (lambda d: d["scene"].update(gravity=[0, "down", 0]), r"scene.gravity[1]", r"expected a number, got string"),
    (lambda d: rope(d)["centerline"].update(end=[0, 0, 0]), "rods.rope.centerline",
     r"line start and end coincide: the centerline is degenerate"),
    (lambda d: rope(d)["centerline"].update(up=[2, 0, 0]), "rods.rope.centerline", r"up is parallel to the centerline"),
    (lambda d: rope(d)["centerline"].update(up=[0, 0, 0]), "rods.rope.centerline.up", r"must be a non-zero vector"),
    (lambda d: rope(d)["centerline"].update(kind="lin"), "rods.rope.centerline.kind",
     r"unknown kind 'lin' \(did you mean 'line'\?\); valid: 'line', 'arc', 'circle', 'helix', 'curve'"),
    (lambda d: rope(d).update(centerline={"kind": "arc", "start": [0, 0, 0], "tangent": [0, 0, 1], "normal": [0, 0, 1],
                                          "radius": 1, "angle": 30}),
     "rods.rope.centerline", r"arc tangent must be normal"),
    (lambda d: rope(d).update(centerline={"kind": "arc", "start": [0, 0, 0], "tangent": [1, 0, 0], "normal": [0, 0, 1],
                                          "radius": 1, "angle": -30}), "rods.rope.centerline.angle",
     r"must be a positive number, got -30"),
    (lambda d: rope(d).update(centerline={"kind": "curve", "points": [[0, 0, 0], [0, 0, 0], [1, 0, 0]]}),
     "rods.rope.centerline", r"repeated consecutive points"),
    (lambda d: rope(d).update(centerline={"kind": "curve", "points": [[0, 0, 0]]}), "rods.rope.centerline.points",
     r"expected an array of at least 2 points"),
    (lambda d: rope(d).update(elements=2, centerline={"kind": "circle", "center": [0, 0, 0], "radius": 1,
                                                      "normal": [0, 0, 1], "start_direction": [1, 0, 0]}),
     "rods.rope.elements", r"a closed rod needs at least 3 elements, got 2"),
    (lambda d: rope(d)["section"].update(diameter=1e300), "rods.rope.section", r"numbers out of range"),
    (lambda d: d["constraints"][0].update(at=1.5), "constraints[0].at",
     r"arc length = 1.5 lies outside rod 'rope' \(length 1 m\)"),
    (lambda d: d["constraints"][0].update(at=-0.5), "constraints[0].at", r"must be a non-negative number, got -0.5"),
    (lambda d: d["constraints"][0].update(at="middle"), "constraints[0].at",
     r"expected \"start\", \"end\" or an arc length in m, got string \"middle\""),
    (lambda d: d["constraints"][0].update(rod="rop"), "constraints[0].rod",
     r"unknown rod 'rop' \(did you mean 'rope'\?\); rods are: rope"),
    (lambda d: d["constraints"][0].update(kind="clmap"), "constraints[0].kind",
     r"unknown kind 'clmap' \(did you mean 'clamp'\?\)"),
    (lambda d: d["constraints"][0].pop("kind"), "constraints[0]", r"missing required key 'kind'"),
    (lambda d: d["constraints"][0].update(roll="90"), "constraints[0].roll", r"expected a number, got string"),
    (lambda d: d.update(constraints={"kind": "pin"}), "constraints", r"expected an array of tables, got a table"),
    (lambda d: d["constraints"].append({"kind": "pin", "rod": "rope", "at": "start", "position": [0, 0, 1]}),
     "constraints",
     r"conflicting constraints: constraints\[0\] \(clamp on 'rope'\), constraints\[1\] \(pin on 'rope'\)"),
    (lambda d: d["constraints"].append({"kind": "fix", "rod": "rope", "at": 0.55, "values": {"phi": 0}}),
     "constraints[1].at", r"arc length = 0.55 is not at a node of rod 'rope'"),
    (lambda d: d["constraints"].append({"kind": "fix", "rod": "rope", "at": 0.5, "values": {}}),
     "constraints[1].values", r"give at least one of u, v, w, du, dv, dw, phi"),
    (lambda d: d["constraints"].append({"kind": "fix", "rod": "rope", "at": 0.5, "values": {"ph": 0}}),
     "constraints[1].values", r"unknown key 'ph' \(did you mean 'phi'\?\)"),
    (lambda d: d["constraints"].append({"kind": "joint", "rod": "rope", "at": 0.5, "other": "ropes", "other_at": 0}),
     "constraints[1].other", r"unknown rod 'ropes' \(did you mean 'rope'\?\)"),
    (lambda d: d["constraints"].append({"kind": "joint", "rod": "rope", "at": 0.5, "other": "rope", "other_at": 2}),
     "constraints[1].other_at", r"lies outside rod 'rope'"),
    (lambda d: d["loads"][0].update(at=3), "loads[0].at", r"lies outside rod 'rope'"),
    (lambda d: d["loads"][0].update(force=[0, 0, math.inf]), "loads[0].force[2]", r"must be a finite number, got inf"),
    (lambda d: d["loads"][0].update(follower=True), "loads[0]", r"unknown key 'follower'"),
    (lambda d: d["loads"].append({"kind": "distributed_force", "rod": "rope", "at": 1, "force": [0, 0, 1]}), "loads[1]",
     r"unknown key 'at'"),
    (lambda d: d["loads"].append({"kind": "point_moment", "rod": "rope", "at": 1, "moment": [0, 0, 1],
                                  "follower": "yes"}), "loads[1].follower", r"expected a boolean"),
    (lambda d: d.update(analysis={"kind": "dynamc"}), "analysis.kind",
     r"unknown kind 'dynamc' \(did you mean 'dynamic'\?\); valid: 'static', 'dynamic', 'arclength'$"),
    (lambda d: d.update(analysis={"load_steps": 0}), "analysis.load_steps", r"must be an integer"),
    (lambda d: d.update(analysis={"chart": "euler"}), "analysis.chart",
     r"unknown chart 'euler' \(did you mean 'euler321'\?\); valid: 'adaptive', 'euler321'$"),
    (lambda d: rope(d).update(twist_turns=2), "rods.rope.twist_turns", r"needs a closed centerline"),
    (lambda d: rope(d).update(twist_turns=1.5), "rods.rope.twist_turns", r"expected an integer, got"),
    (lambda d: rope(d).update(rest_shape="bent"), "rods.rope.rest_shape",
     r"unknown rest_shape 'bent'; valid: 'centerline', 'straight'$"),
    (lambda d: (rope(d).update(rest_shape="straight"), d.update(analysis={"kind": "arclength"})),
     "rods.rope.rest_shape", r"a rod laid bent needs a static or dynamic analysis"),
    (lambda d: d.update(analysis={"tolerance": -1e-9}), "analysis.tolerance", r"must be a positive number"),
    (lambda d: d.update(analysis={"tolerence": 1e-9}), "analysis",
     r"unknown key 'tolerence' \(did you mean 'tolerance'\?\)"),
    *[(lambda d, e=e: (d.update(analysis={"kind": "dynamic", "duration": 1.0}), e(d)), k, r) for e, k, r in [
        # [analysis] kind = "dynamic"
        (lambda d: d["analysis"].pop("duration"), "analysis", r"missing required key 'duration'"),
        (lambda d: d["analysis"].update(duration=0), "analysis.duration", r"must be a positive number, got 0"),
        (lambda d: d["analysis"].update(dt=-1e-3), "analysis.dt", r"must be a positive number"),
        (lambda d: d["analysis"].update(fps=math.inf), "analysis.fps", r"must be a finite number, got inf"),
        (lambda d: d["analysis"].update(fps=0.5), "analysis.duration",
         r"gives no output frame: duration \* fps = 0.5 is less than 1"),
        (lambda d: d["analysis"].update(duration=1e300, fps=1e300), "analysis.duration", r"too many output frames"),
        (lambda d: d["analysis"].update(integrator="newmarc"), "analysis.integrator",
         r"unknown integrator 'newmarc' \(did you mean 'newmark'\?\); valid: 'newmark', 'generalized_alpha'$"),
        (lambda d: d["analysis"].update(integrator=1), "analysis.integrator", r"expected a string"),
        (lambda d: d["analysis"].update(integrator="generalized_alpha", rho_inf=1.5), "analysis.rho_inf",
         r"must be a number in \[0, 1\], got 1.5"),
        (lambda d: d["analysis"].update(integrator="generalized_alpha", rho_inf=-0.1), "analysis.rho_inf",
         r"must be a number in \[0, 1\]"),
        (lambda d: d["analysis"].update(rho_inf=0.5), "analysis.rho_inf",
         r"applies only to integrator = \"generalized_alpha\" \(here integrator = \"newmark\"\)"),
        (lambda d: d["analysis"].update(adaptive="yes"), "analysis.adaptive", r"expected a boolean"),
        (lambda d: d["analysis"].update(start="moving"), "analysis.start",
         r"unknown start 'moving'; valid: 'rest', 'static', 'velocity'$"),
        (lambda d: d["analysis"].update(start="velocity"), "analysis",
         r"start = \"velocity\" needs 'initial_velocity'"),
        (lambda d: d["analysis"].update(start="velocity", initial_velocity=[1, 0]), "analysis.initial_velocity",
         r"expected an array of 3 numbers"),
        (lambda d: d["analysis"].update(initial_velocity=[1, 0, 0]), "analysis.initial_velocity",
         r"applies only to start = \"velocity\" \(here start = \"rest\"\)"),
        (lambda d: d["analysis"].update(load_steps=5), "analysis.load_steps", r"applies only to start = \"static\""),
        (lambda d: d["analysis"].update(start="static", load_steps=0), "analysis.load_steps", r"must be an integer"),
        (lambda d: d["analysis"].update(dt_min=0.01, dt=0.001), "analysis.dt_min", r"must not exceed dt \(0.001\)"),
        (lambda d: d["analysis"].update(dt_min=1e-4, dt_max=1e-5), "analysis.dt_min", r"must not exceed dt_max"),
        (lambda d: d["analysis"].update(target_iterations=0), "analysis.target_iterations", r"must be an integer"),
        (lambda d: d["analysis"].update(max_iterations=0), "analysis.max_iterations", r"must be an integer"),
        (lambda d: d["analysis"].update(tolerence=1e-9), "analysis",
         r"unknown key 'tolerence' \(did you mean 'tolerance'\?\)"),
        (lambda d: d["analysis"].update(duration=[1]), "analysis.duration", r"expected a number"),
        # [damping]
        (lambda d: d.update(damping={}), "damping", r"give 'alpha' and/or 'beta', or 'ratios' and 'frequencies'$"),
        (lambda d: d.update(damping={"alpha": -1}), "damping.alpha", r"must be a non-negative number, got -1"),
        (lambda d: d.update(damping={"alpha": 1, "ratios": [0.1, 0.1], "frequencies": [1, 2]}), "damping",
         r"give 'alpha' and 'beta' or 'ratios' and 'frequencies', not both"),
        (lambda d: d.update(damping={"ratios": [0.1, 0.1]}), "damping", r"'ratios' needs 'frequencies'"),
        (lambda d: d.update(damping={"frequencies": [1, 2]}), "damping", r"'frequencies' needs 'ratios'"),
        (lambda d: d.update(damping={"ratios": [0.1], "frequencies": [1, 2]}), "damping.ratios",
         r"expected an array of 2 numbers, got an array of 1 item$"),
        (lambda d: d.update(damping={"ratios": [0.1, -0.1], "frequencies": [1, 2]}), "damping.ratios[1]",
         r"must be a non-negative number"),
        (lambda d: d.update(damping={"ratios": [0.1, 0.1], "frequencies": [0, 2]}), "damping.frequencies[0]",
         r"must be a positive number"),
        (lambda d: d.update(damping={"ratios": [0.1, 0.1], "frequencies": [2, 2]}), "damping.frequencies",
         r"the two frequencies must differ"),
        (lambda d: d.update(damping={"ratios": [0.5, 0.0], "frequencies": [1, 10]}), "damping",
         r"negative Rayleigh coefficient"),
        (lambda d: d.update(damping={"alfa": 1}), "damping", r"unknown key 'alfa' \(did you mean 'alpha'\?\)"),
        # motion
        (lambda d: d["constraints"][0].update(motion={"kind": "spun", "axis": [0, 0, 1]}), "constraints[0].motion.kind",
         r"unknown kind 'spun' \(did you mean 'spin'\?\); valid: 'spin', 'keyframes'"),
        (lambda d: d["constraints"][0].update(motion={"axis": [0, 0, 1]}), "constraints[0].motion",
         r"missing required key 'kind'"),
        (lambda d: d["constraints"][0].update(motion="spin"), "constraints[0].motion", r"expected a table"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "omega0": 1}), "constraints[0].motion",
         r"missing required key 'axis'"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "axis": [0, 0, 0], "omega0": 1}),
         "constraints[0].motion.axis", r"must be a non-zero vector"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "axis": [0, 0, 1]}), "constraints[0].motion",
         r"give 'omega0' and/or 'alpha', or 'times' and 'omega'$"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "axis": [0, 0, 1], "alpha": 1, "times": [0, 1],
                                                      "omega": [0, 1]}), "constraints[0].motion",
         r"give 'omega0' and 'alpha' or 'times' and 'omega', not both"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "axis": [0, 0, 1], "times": [0, 1]}),
         "constraints[0].motion", r"'times' needs 'omega'"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "axis": [0, 0, 1], "times": [0, 1, 2],
                                                      "omega": [0, 1]}),
         "constraints[0].motion.omega", r"expected 3 speeds \(one per item of times\), got 2"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "axis": [0, 0, 1], "times": [0, 1, 1],
                                                      "omega": [0, 1, 2]}),
         "constraints[0].motion.times[2]", r"must be increasing: 1 does not follow 1"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "axis": [0, 0, 1], "times": [0],
                                                      "omega": [0]}),
         "constraints[0].motion.times", r"expected an array of at least 2 numbers, got an array of 1 item"),
        (lambda d: d["constraints"][0].update(motion={"kind": "spin", "axis": [0, 0, 1], "omega0": "fast"}),
         "constraints[0].motion.omega0", r"expected a number, got string"),
        (lambda d: d["constraints"][0].update(kind="pin", motion={"kind": "spin", "axis": [0, 0, 1], "omega0": 1}),
         "constraints[0].motion.kind", r"a spin turns the held frame .* use a clamp"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [0, 1]}), "constraints[0].motion",
         r"give at least one of positions, rotations"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [0, 1, 2],
                                                      "positions": [[0, 0, 0], [0, 0, 1]]}),
         "constraints[0].motion.positions", r"expected 3 positions \(one per item of times\), got 2"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [0, 1],
                                                      "positions": [[0, 0, 0], [0, 0]]}),
         "constraints[0].motion.positions[1]", r"expected an array of 3 numbers"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [0, 1],
                                                      "rotations": [[1, 0, 0, 0]]}),
         "constraints[0].motion.rotations", r"expected 2 rotations \(one per item of times\), got 1"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [0, 1],
                                                      "rotations": [[1, 0, 0, 0], [1, 0, 0]]}),
         "constraints[0].motion.rotations[1]", r"expected a quaternion \[w, x, y, z\] \(4 numbers\)"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [0, 1],
                                                      "rotations": [[1, 0, 0, 0], [0, 0, 0, 0]]}),
         "constraints[0].motion.rotations[1]", r"must be a non-zero quaternion"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [1, 0],
                                                      "positions": [[0, 0, 0], [0, 0, 1]]}),
         "constraints[0].motion.times[1]", r"must be increasing: 0 does not follow 1"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [0, 1], "interpolation": "cubic",
                                                      "positions": [[0, 0, 0], [0, 0, 1]]}),
         "constraints[0].motion.interpolation", r"unknown interpolation 'cubic'; valid: 'smooth', 'linear'$"),
        (lambda d: d["constraints"][0].update(motion={"kind": "keyframes", "times": [0, 1], "omega0": 1,
                                                      "positions": [[0, 0, 0], [0, 0, 1]]}),
         "constraints[0].motion", r"unknown key 'omega0'"),
        (lambda d: d["constraints"][0].update(kind="pin", motion={"kind": "keyframes", "times": [0, 1],
                                                                  "rotations": [[1, 0, 0, 0], [0, 0, 0, 1]]}),
         "constraints[0].motion.rotations", r"a pin holds only the point"),
        (lambda d: d["constraints"][0].update(position=[0, 0, 0], motion={"kind": "keyframes", "times": [0, 1],
                                                                          "positions": [[0, 0, 0], [0, 0, 1]]}),
         "constraints[0].position", r"give position or motion positions, not both"),
        (lambda d: d["constraints"].append({"kind": "fix", "rod": "rope", "at": 0.5, "values": {"w": 0},
                                            "motion": {"kind": "spin", "axis": [0, 0, 1], "omega0": 1}}),
         "constraints[1].motion", r"only a pin or a clamp can move"),
        (lambda d: d["constraints"].append({"kind": "joint", "rod": "rope", "at": 0.5, "other": "rope",
                                            "other_at": 0.7, "motion": {}}),
         "constraints[1].motion", r"only a pin or a clamp can move"),
        # supports that meet only once they move
        (lambda d: d["constraints"].append({"kind": "pin", "rod": "rope", "at": "start", "motion": {
            "kind": "keyframes", "times": [0, 1], "positions": [[0, 0, 0], [0, 0, 1]]}}),
         "constraints", r"conflicting constraints: constraints\[0\] \(clamp on 'rope'\), constraints\[1\]"),
    ]],
    # a collider's motion is checked as a support's is
    (lambda d: d.update(colliders=[{"kind": "sphere", "center": [0, 0, -1], "radius": 0.5, "motion": {
        "kind": "keyframes", "times": [0, 1], "positions": [[0, 0, -1]]}}]), "colliders[0].motion.positions",
     r"expected an array of at least 2 points"),
    (lambda d: d.update(colliders=[{"kind": "box", "center": [0, 0, -1], "size": [1, 1, 1], "motion": {
        "kind": "spin", "axis": [0, 0, 0], "omega0": 1}}]), "colliders[0].motion.axis", r"must be a non-zero vector"),
    (lambda d: d.update(analysis={"duration": 1.0}), "analysis.duration",
     r"is a key of a dynamic analysis: add kind = \"dynamic\""),
    (lambda d: d.update(analysis={"kind": "static", "start": "rest"}), "analysis.start", r"add kind = \"dynamic\""),
    (lambda d: d.update(output={"probes": [{"rod": "rope", "at": 9}]}), "output.probes[0].at", r"lies outside rod"),
    (lambda d: d.update(output={"probes": [{"rod": "x", "at": 0}]}), "output.probes[0].rod", r"unknown rod 'x'"),
    (lambda d: d.update(output={"dir": 3}), "output.dir", r"expected a string, got integer 3"),
]


@pytest.mark.parametrize("edit, key, reason", BAD, ids=[f"{i}-{b[1]}" for i, b in enumerate(BAD)])
def test_bad_input_is_one_scene_error(edit, key, reason):
    err = error_of(edited(edit))
    assert err.file == "scene.toml" and err.key == key
    assert re.search(reason, err.reason), err.reason
    assert str(err) == (f"scene.toml: {key}: {err.reason}" if key else f"scene.toml: {err.reason}")
    assert "\n" not in str(err)


def test_document_must_be_a_table():
    assert str(error_of([1, 2])) == "scene.toml: expected a table, got an array of 2 items"
    assert "keys must be strings" in str(error_of({1: 2}))


def test_model_errors_keep_their_cause():
    err = error_of(edited(lambda d: rope(d)["centerline"].update(end=[0, 0, 0])))
    assert type(err.__cause__).__name__ == "ModelError"


def test_missing_file(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(SceneError, match=re.escape(f"{missing}: no such file")):
        load_scene(missing)
    with pytest.raises(SceneError, match="is a folder"):
        load_scene(tmp_path)


def test_invalid_toml_names_the_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('[scene]\nname = "x"\ngravity = [0, 0 -9.81]\n')
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value).startswith(f"{path}: invalid TOML: ")
    assert "line 3" in str(info.value)
    path.write_bytes(b'\xff\xfe[scene]\n')
    with pytest.raises(SceneError, match="not UTF-8"):
        load_scene(path)


def test_errors_in_files_name_the_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text('[materials.steel]\nyoungs_modulos = 1.0\n')
    with pytest.raises(SceneError) as info:
        load_scene(path)
    assert str(info.value) == f"{path}: materials.steel: unknown key 'youngs_modulos' (did you mean 'youngs_modulus'?)"


# ----------------------------------------------------------------------------- the documentation


def test_docs_list_every_key():
    text = DOCS.read_text(encoding="utf-8")
    missing = sorted(k for k in schema.all_keys() if f"`{k}`" not in text and f'"{k}"' not in text)
    assert not missing, f"keys missing from {DOCS.name}: {missing}"


def test_docs_key_reference_is_current():
    text = DOCS.read_text(encoding="utf-8")
    assert schema.update_reference(text) == text, (
        "docs/scene-format.md is out of date; regenerate it with "
        "python -c 'from ropekit.scene.schema import write_reference; write_reference()'"
    )


def test_docs_complete_example_loads():
    text = DOCS.read_text(encoding="utf-8")
    example = text.split("## A complete example", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    scene = scene_from_dict(tomllib.loads(example), source="docs example")
    assert scene.name == "hanging_weight" and len(scene.output.probes) == 2


def test_docs_dynamics_example_loads():
    text = DOCS.read_text(encoding="utf-8")
    example = text.split("## Dynamics", 1)[1].split("```toml\n", 1)[1].split("```", 1)[0]
    scene = scene_from_dict(tomllib.loads(example), source="docs example")
    assert scene.name == "spinning_blade" and scene.analysis.kind == "dynamic"
    assert isinstance(scene.model.constraints[0].motion, Spin) and scene.model.damping.active

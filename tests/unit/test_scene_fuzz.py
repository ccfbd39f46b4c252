"""Random scene documents, valid and not: loading returns a Scene or raises SceneError, never
anything else. Nothing is solved."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ropekit.errors import SceneError
from ropekit.scene import Scene, load_scene, scene_from_dict, schema

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = [tomllib.loads(p.read_text(encoding="utf-8")) for p in sorted((ROOT / "assets" / "scenes").glob("*.toml"))]

def fuzz(examples: int):
    return settings(max_examples=examples, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])


KNOWN = sorted(schema.all_keys() | {"start", "end", "steel", "rope", "beam", "blade"})

numbers = st.one_of(
    st.integers(-5, 40),
    st.integers(min_value=10**6, max_value=10**400),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-3.0, 3.0),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 5e-324, 1e300, -1e308, 1e308, math.nan, math.inf, -math.inf]),
)
keys = st.one_of(st.sampled_from(KNOWN), st.text(max_size=6))
leaves = st.one_of(st.none(), st.booleans(), numbers, keys, st.text(max_size=10))
values = st.recursive(
    leaves,
    lambda inner: st.one_of(st.lists(inner, max_size=4), st.lists(numbers, min_size=3, max_size=3),
                            st.dictionaries(keys, inner, max_size=4)),
    max_leaves=10,
)


def _containers(node, path=()):
    """Paths of every table and array inside a document."""
    if isinstance(node, (dict, list)):
        yield path
        items = node.items() if isinstance(node, dict) else enumerate(node)
        for key, child in items:
            yield from _containers(child, path + (key,))


def _get(node, path):
    for key in path:
        node = node[key]
    return node


def _edit(draw, doc: dict, edits: int) -> dict:
    """`doc` with `edits` random replacements, deletions and additions anywhere inside it."""
    for _ in range(edits):
        node = _get(doc, draw(st.sampled_from(list(_containers(doc)))))
        action = draw(st.sampled_from(["replace", "replace", "delete", "add"]))
        if isinstance(node, dict):
            if action == "add" or not node:
                node[draw(keys)] = draw(values)
            else:
                key = draw(st.sampled_from(list(node)))
                if action == "delete":
                    del node[key]
                else:
                    node[key] = draw(values)
        else:
            if action == "add" or not node:
                node.append(draw(values))
            else:
                i = draw(st.integers(0, len(node) - 1))
                if action == "delete":
                    del node[i]
                else:
                    node[i] = draw(values)
    return doc


# plausible parts: the geometry can still be degenerate (integer vectors are often parallel or
# zero), points can lie off the rods, names can be undefined and constraints can conflict
vectors = st.one_of(st.lists(st.integers(-1, 1), min_size=3, max_size=3),
                    st.lists(st.floats(-2, 2), min_size=3, max_size=3))
sizes = st.floats(1e-4, 0.05)
lengths = st.floats(0.1, 3.0)
locations = st.one_of(st.sampled_from(["start", "end"]), st.floats(0.0, 1.5), st.integers(0, 2))
rod_names = st.sampled_from(["a", "b", "c"])
sections = st.one_of(
    st.fixed_dictionaries({"shape": st.just("circle"), "diameter": sizes}),
    st.fixed_dictionaries({"shape": st.sampled_from(["rectangle", "ellipse"]), "width": sizes, "height": sizes}),
    st.fixed_dictionaries({"shape": st.just("tube"), "outer_diameter": sizes, "inner_diameter": st.floats(0, 2e-4)}),
)
centerlines = st.one_of(
    st.fixed_dictionaries({"kind": st.just("line"), "start": vectors,
                           "end": st.lists(st.floats(1, 2), min_size=3, max_size=3)},
                          optional={"up": vectors, "section_roll": st.floats(-360, 360)}),
    st.fixed_dictionaries({"kind": st.just("arc"), "start": vectors, "tangent": vectors, "normal": vectors,
                           "radius": lengths, "angle": st.floats(1, 400)}),
    st.fixed_dictionaries({"kind": st.just("circle"), "center": vectors, "radius": lengths, "normal": vectors,
                           "start_direction": vectors}),
    st.fixed_dictionaries({"kind": st.just("helix"), "center": vectors, "axis": vectors, "radius": lengths,
                           "pitch": st.floats(-1, 1), "turns": st.floats(0.1, 3)},
                          optional={"start_direction": vectors}),
    st.fixed_dictionaries({"kind": st.just("curve"), "points": st.lists(vectors, min_size=0, max_size=5)},
                          optional={"up": vectors, "closed": st.booleans()}),
)
rods = st.fixed_dictionaries({
    "material": st.sampled_from(["steel"] * 7 + ["steal"]), "elements": st.integers(2, 12),
    "section": sections, "centerline": centerlines,
})
times = st.one_of(st.lists(st.floats(-1, 3), min_size=0, max_size=4),
                  st.lists(st.integers(0, 3), min_size=2, max_size=4, unique=True).map(sorted))
quaternions = st.lists(st.one_of(st.lists(st.floats(-1, 1), min_size=4, max_size=4),
                                 st.lists(st.integers(-1, 1), min_size=3, max_size=5)), max_size=4)
motions = st.one_of(
    st.fixed_dictionaries({"kind": st.just("spin"), "axis": vectors},
                          optional={"omega0": numbers, "alpha": st.floats(-10, 10), "times": times,
                                    "omega": st.lists(st.floats(-20, 20), max_size=4)}),
    st.fixed_dictionaries({"kind": st.just("keyframes"), "times": times},
                          optional={"positions": st.lists(vectors, max_size=4), "rotations": quaternions,
                                    "interpolation": st.sampled_from(["smooth", "linear", "cubic"])}),
)
constraints = st.one_of(
    st.fixed_dictionaries({"kind": st.sampled_from(["pin", "clamp"]), "rod": rod_names, "at": locations},
                          optional={"position": vectors, "direction": vectors, "roll": st.floats(-180, 180),
                                    "motion": motions}),
    st.fixed_dictionaries({"kind": st.just("fix"), "rod": rod_names, "at": locations,
                           "values": st.dictionaries(st.sampled_from(["u", "w", "dv", "phi"]), st.floats(-1, 1),
                                                     max_size=3)}),
    st.fixed_dictionaries({"kind": st.just("joint"), "rod": rod_names, "at": locations, "other": rod_names,
                           "other_at": locations}),
)
loads = st.one_of(
    st.fixed_dictionaries({"kind": st.just("point_force"), "rod": rod_names, "at": locations, "force": vectors}),
    st.fixed_dictionaries({"kind": st.just("point_moment"), "rod": rod_names, "at": locations, "moment": vectors},
                          optional={"follower": st.booleans()}),
    st.fixed_dictionaries({"kind": st.just("distributed_force"), "rod": rod_names, "force": vectors}),
)
scene_parts = st.fixed_dictionaries(
    {
        "materials": st.fixed_dictionaries({"steel": st.one_of(
            st.fixed_dictionaries({"youngs_modulus": st.floats(1e6, 1e12), "density": st.floats(0, 1e4),
                                   "poisson_ratio": st.floats(-0.9, 0.49)}),
            st.fixed_dictionaries({"youngs_modulus": st.floats(1e6, 1e12), "density": st.floats(0, 1e4),
                                   "shear_modulus": st.floats(1e5, 1e11)}),
        )}),
        "rods": st.dictionaries(rod_names, rods, min_size=1, max_size=2),
    },
    optional={
        "scene": st.fixed_dictionaries({}, optional={"name": st.sampled_from(["s", "my-scene", "2x"]),
                                                     "gravity": vectors}),
        "constraints": st.lists(constraints, max_size=3),
        "loads": st.lists(loads, max_size=2),
        "analysis": st.one_of(
            st.fixed_dictionaries({}, optional={"kind": st.sampled_from(["static"] * 5 + ["dynamic"]),
                                                "load_steps": st.integers(0, 20),
                                                "tolerance": st.floats(0, 1e-3),
                                                "line_search": st.booleans()}),
            st.fixed_dictionaries({"kind": st.sampled_from(["dynamic"] * 5 + ["static"])}, optional={
                "duration": st.one_of(st.floats(0, 10), numbers), "dt": st.floats(0, 0.1), "fps": numbers,
                "integrator": st.sampled_from(["newmark", "generalized_alpha", "euler"]),
                "rho_inf": st.floats(-0.5, 1.5), "adaptive": st.booleans(),
                "start": st.sampled_from(["rest", "static", "velocity", "moving"]), "initial_velocity": vectors,
                "dt_min": st.floats(0, 0.01), "dt_max": st.floats(0, 0.1), "target_iterations": st.integers(0, 30),
                "max_iterations": st.integers(0, 30), "tolerance": st.floats(0, 1e-3), "load_steps": st.integers(0, 5),
            }),
        ),
        "damping": st.one_of(
            st.fixed_dictionaries({}, optional={"alpha": numbers, "beta": st.floats(-1e-3, 1e-2)}),
            st.fixed_dictionaries({}, optional={"ratios": st.lists(st.floats(-0.1, 1), max_size=3),
                                                "frequencies": st.lists(st.floats(-1, 100), max_size=3)}),
        ),
        "output": st.fixed_dictionaries({}, optional={"dir": st.text(max_size=5), "probes": st.lists(
            st.fixed_dictionaries({"rod": rod_names, "at": locations}), max_size=2)}),
    },
)


EDITS = st.sampled_from([0, 0, 1, 1, 1, 2, 3])


@st.composite
def mutated_scenes(draw):
    """A shipped scene with a few random edits."""
    return _edit(draw, copy.deepcopy(draw(st.sampled_from(SHIPPED))), draw(EDITS))


@st.composite
def built_scenes(draw):
    """A scene put together from random, mostly plausible parts, then edited at random."""
    return _edit(draw, draw(scene_parts), draw(EDITS))


def _loads_or_scene_error(doc) -> None:
    try:
        scene = scene_from_dict(doc, source="fuzz.toml")
    except SceneError as exc:
        assert str(exc).startswith("fuzz.toml"), str(exc)
        assert "\n" not in str(exc)
        return
    assert isinstance(scene, Scene)


@fuzz(80)
@given(mutated_scenes())
def test_mutated_scenes(doc):
    _loads_or_scene_error(doc)


@fuzz(80)
@given(built_scenes())
def test_scenes_built_from_random_parts(doc):
    _loads_or_scene_error(doc)


@fuzz(25)
@given(st.dictionaries(keys, values, max_size=6))
def test_random_documents(doc):
    _loads_or_scene_error(doc)


@fuzz(15)
@given(st.text(alphabet='[]{}=,."#\n abcdefmnorstuvz0123456789_-+.e', max_size=80))
def test_random_files(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "scene.toml"
    path.write_text(text, encoding="utf-8")
    try:
        load_scene(path)
    except SceneError as exc:
        assert str(exc).startswith(str(path))

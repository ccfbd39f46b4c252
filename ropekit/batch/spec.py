"""Batch files (BATCH.toml) -> Batch: a base scene and its variations, expanded into jobs.

    [batch]
    name = "rope_variants"                 # default: the file's name
    scene = "../scenes/pendulum_rope.toml" # the base scene, relative to this file
    output = "out/rope_variants"           # default: out/<name>, relative to where it runs
    record = ["probes[0].position"]        # extra index columns, key paths into summary.json

    [set]                                  # the same value in every job
    "analysis.duration" = 0.5

    [grid]                                 # every combination, the first key slowest
    "rods.rope.elements" = [8, 16]
    "materials.rubber.youngs_modulus" = [10e6, 20e6]

    [random]                               # `count` seeded draws for every grid point
    count = 4
    seed = 7
    "rods.rope.section.diameter" = { log_uniform = [0.005, 0.02] }

Keys are key paths into the scene document (ropekit.batch.keys). Random draws come from
distributions `uniform`, `log_uniform`, `normal` ([mean, standard deviation]), `integers`
(inclusive bounds) and `choice` (a list). Each draw has its own generator, seeded by the batch's
seed, the grid point, the draw's number and the key, so adding a key or more draws leaves the
other values as they were (a resumed, extended batch reruns nothing it has).
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import numbers
import os
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ..errors import SceneError
from ..scene.load import portable, read_toml, scene_from_dict
from ..scene.schema import NAME_PATTERN, KeyPath, describe, format_path, suggest
from .keys import assign, locate, parse_key

DISTRIBUTIONS = ("uniform", "log_uniform", "normal", "integers", "choice")
_SECTIONS = {"batch", "set", "grid", "random"}
_BATCH_KEYS = {"name", "scene", "output", "record"}


class BatchError(SceneError):
    """A batch file that cannot be expanded into jobs; names the file and the key."""


@dataclass(frozen=True)
class Job:
    """One scene of a batch: `id` (also its folder's name), the varied values by key path,
    the whole scene document, and its digest (a resumed batch reruns a job whose scene changed)."""

    id: str
    params: Mapping[str, Any]
    document: dict = field(repr=False)
    digest: str = ""


@dataclass(frozen=True)
class Batch:
    """The jobs of a batch, the index columns taken from each job's summary.json (`record`, key
    texts), the default output folder and where it came from (`source`, for error messages)."""

    name: str
    jobs: tuple[Job, ...]
    source: str = "<batch>"
    output: str = ""
    record: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.output:
            object.__setattr__(self, "output", os.path.join("out", self.name))


def digest(document: Mapping) -> str:
    """SHA-256 of a scene document's canonical JSON."""
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def make_job(index: int, document: dict, params: Mapping[str, Any] | None = None) -> Job:
    """Job number `index` (id job_0000, ...) running `document`."""
    return Job(f"job_{index:04d}", dict(params or {}), document, digest(document))


def load_batch(path: str | os.PathLike) -> Batch:
    """Read a batch file and expand it into its jobs; every problem raises one BatchError."""
    source = os.fspath(path)
    return batch_from_dict(read_toml(source, BatchError, "batch file"), source)


def batch_from_dict(data: Mapping, source: str = "<batch>") -> Batch:
    """A parsed batch document (as tomllib returns it) expanded into its jobs."""

    def fail(path: KeyPath, reason: str):
        raise BatchError(reason, file=source, key=format_path(path))

    for key in data:
        if key not in _SECTIONS:
            fail((key,), f"unknown table{suggest(key, _SECTIONS)}; a batch file has [batch], [set], [grid] and [random]")
    head = _table(data, "batch", fail)
    for key in head:
        if key not in _BATCH_KEYS:
            fail(("batch", key), f"unknown key{suggest(key, _BATCH_KEYS)}; [batch] has {', '.join(sorted(_BATCH_KEYS))}")
    folder = Path(source).resolve().parent if not source.startswith("<") else Path.cwd()
    name = head.get("name", Path(source).stem if not source.startswith("<") else "batch")
    if not isinstance(name, str) or not NAME_PATTERN.match(name):
        fail(("batch", "name"), f"expected a name of letters, digits, _ and -, got {describe(name)}")
    base = _base_scene(head, folder, fail)
    output = head.get("output", "")
    if not isinstance(output, str):
        fail(("batch", "output"), f"expected a folder name, got {describe(output)}")
    record = head.get("record", [])
    if not isinstance(record, list):
        fail(("batch", "record"), f"expected a list of key paths into summary.json, got {describe(record)}")
    for i, text in enumerate(record):
        _key(text, ("batch", "record", i), fail)

    settings = _table(data, "set", fail)
    grid = _table(data, "grid", fail)
    random = dict(_table(data, "random", fail))
    count = random.pop("count", 1 if random else 0)
    seed = random.pop("seed", 0)
    if isinstance(count, bool) or not isinstance(count, int) or count < (1 if random else 0):
        fail(("random", "count"), f"expected a whole number of draws of at least 1, got {describe(count)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        fail(("random", "seed"), f"expected a whole number of at least 0, got {describe(seed)}")
    if random and count == 0:
        count = 1

    for section, table in (("set", settings), ("grid", grid), ("random", random)):
        for text in table:
            key = _key(text, (section, text), fail)
            try:
                locate(base, key, create=True)
            except KeyError as exc:
                fail((section, text), f"not in the base scene: {exc.args[0]}")
    for text, values in grid.items():
        if not isinstance(values, list) or not values:
            fail(("grid", text), f"expected a non-empty list of values, got {describe(values)}")
    draws = {text: _distribution(spec, ("random", text), fail) for text, spec in random.items()}

    for text, value in settings.items():
        assign(base, parse_key(text), value)
    jobs = []
    points = list(itertools.product(*grid.values())) if grid else [()]
    for g, point in enumerate(points):
        for r in range(max(count, 1)):
            params = dict(zip(grid, point))
            for text, draw in draws.items():
                params[text] = draw(np.random.default_rng([seed, g, r, zlib.crc32(text.encode("utf-8"))]))
            document = copy.deepcopy(base)
            for text, value in params.items():
                assign(document, parse_key(text), copy.deepcopy(value))
            jobs.append(make_job(len(jobs), document, params))
    return Batch(name, tuple(jobs), source, output, tuple(record))


def batch_of_documents(documents: Sequence[dict], name: str = "scenes") -> Batch:
    """A Batch that runs each scene document as it is (the Python API's run_scenes)."""
    return Batch(name, tuple(make_job(i, copy.deepcopy(doc)) for i, doc in enumerate(documents)), f"<{name}>")


def _table(data: Mapping, key: str, fail) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        fail((key,), f"expected a table, got {describe(value)}")
    return value


def _key(text: Any, path: KeyPath, fail) -> KeyPath:
    try:
        return parse_key(text)
    except ValueError as exc:
        fail(path, str(exc))


def _base_scene(head: Mapping, folder: Path, fail) -> dict:
    """The base scene's document (its file names made absolute); the scene must load by itself."""
    if "scene" not in head:
        fail(("batch", "scene"), "missing: the base scene file that the variations change")
    name = head["scene"]
    if not isinstance(name, str):
        fail(("batch", "scene"), f"expected a scene file name, got {describe(name)}")
    path = folder / name
    try:
        doc = read_toml(path)  # names the file and what is wrong with it
        scene_from_dict(doc, source=str(path))
    except SceneError as exc:
        fail(("batch", "scene"), f"the base scene does not load: {exc}")
    return portable(doc, str(path.parent))


def _distribution(spec: Any, path: KeyPath, fail):
    """A function rng -> one draw, from a table such as { uniform = [0, 1] }."""
    if not isinstance(spec, dict) or len(spec) != 1:
        fail(path, f"expected one distribution, e.g. {{ uniform = [0.5, 1.0] }} ({', '.join(DISTRIBUTIONS)}), "
                   f"got {describe(spec)}")
    (kind, args), = spec.items()
    where = path + (kind,)
    if kind not in DISTRIBUTIONS:
        fail(where, f"unknown distribution{suggest(kind, DISTRIBUTIONS)}; choose {', '.join(DISTRIBUTIONS)}")
    if kind == "choice":
        if not isinstance(args, list) or not args:
            fail(where, f"expected a non-empty list of values, got {describe(args)}")
        return lambda rng: copy.deepcopy(args[int(rng.integers(len(args)))])
    if (not isinstance(args, list) or len(args) != 2
            or not all(isinstance(a, numbers.Real) and not isinstance(a, bool) and math.isfinite(a) for a in args)):
        fail(where, f"expected two numbers, got {describe(args)}")
    a, b = args
    if kind == "normal":
        if b < 0:
            fail(where, f"the standard deviation must be at least 0, got {b}")
        return lambda rng: float(rng.normal(a, b))
    if b < a:
        fail(where, f"the bounds must be [low, high], got [{a}, {b}]")
    if kind == "integers":
        if not all(isinstance(x, int) for x in args):
            fail(where, f"expected two whole numbers, got {describe(args)}")
        return lambda rng: int(rng.integers(a, b, endpoint=True))
    if kind == "log_uniform":
        if a <= 0:
            fail(where, f"the bounds must be positive, got [{a}, {b}]")
        return lambda rng: float(math.exp(rng.uniform(math.log(a), math.log(b))))
    return lambda rng: float(rng.uniform(a, b))

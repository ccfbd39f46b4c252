"""The scene file's keys as one declarative table: name -> type, unit, default, meaning.

`SCENE.convert(document)` checks a parsed TOML document against the table and returns plain
Python values with every default filled in (vectors as tuples, angles still in the file's units).
The first problem found raises `Invalid(path, reason)`; the loader turns it into a SceneError.
`reference_markdown()` renders the same table as the key reference of docs/scene-format.md, so
the documentation cannot drift from what the loader accepts.

To add a key, add a Field to its Table; to add a kind of analysis, constraint, load, section or
centerline, add a Table to the matching Tagged (and a builder in load.py).
"""

from __future__ import annotations

import difflib
import json
import math
import numbers
import re
from dataclasses import dataclass
from typing import Any, Callable

from ..bake.choices import CURVE_KINDS, JOINT_PLACEMENTS, STAGE_FORMATS, UP_AXES
from ..bake.options import BakeOptions
from ..fem.chart import CHARTS
from ..model.model import DOF_NAMES
from ..preview.options import FIELDS, MODES, MOVIE_FORMATS, PreviewOptions
from ..solvers.arclength import ArcLengthSettings
from ..solvers.dynamic import INTEGRATORS, STARTS, DynamicSettings
from ..solvers.static import StaticSettings

KeyPath = tuple  # of str (table keys) and int (array indices)


class Invalid(Exception):
    """One problem with a document: where (`path`, a key path) and what (`reason`)."""

    def __init__(self, path: KeyPath, reason: str):
        super().__init__(reason)
        self.path = tuple(path)
        self.reason = reason


_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
NAME_PATTERN = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")


def format_path(path: KeyPath) -> str | None:
    """A key path as the user would write it: rods.rope.section, constraints[0].at."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            text = part if _BARE_KEY.match(part) else _quote(part)
            out += f".{text}" if out else text
    return out or None


def _quote(text: str) -> str:
    """A TOML basic string: quotes, backslashes and control characters escaped (one line)."""
    return json.dumps(text)


def _short_repr(value: Any, limit: int = 60) -> str:
    try:
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, str):
            text = _quote(value)
        else:
            text = repr(value)
    except Exception:  # reprs of arbitrary objects (or ints past the digit limit) may fail
        return f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def describe(value: Any) -> str:
    """A value's TOML type and a short rendering of it, for "expected X, got Y" messages."""
    if isinstance(value, bool):
        kind = "boolean"
    elif isinstance(value, numbers.Integral):
        kind = "integer"
    elif isinstance(value, numbers.Real):
        kind = "float"
    elif isinstance(value, str):
        kind = "string"
    elif isinstance(value, dict):
        return "a table"
    elif isinstance(value, (list, tuple)):
        return f"an array of {len(value)} item{'s' if len(value) != 1 else ''}"
    else:
        return f"a value of type {type(value).__name__}"
    return f"{kind} {_short_repr(value)}"


def suggest(word: str, choices) -> str:
    """' (did you mean 'x'?)' for the closest of `choices`, or ''."""
    close = difflib.get_close_matches(word, [str(c) for c in choices], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def as_float(value: Any, path: KeyPath) -> float:
    """A TOML integer or float as a finite float."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise Invalid(path, f"expected a number, got {describe(value)}")
    try:
        number = float(value)
    except (OverflowError, ValueError):
        number = math.inf
    if not math.isfinite(number):
        raise Invalid(path, f"must be a finite number, got {_short_repr(value)}")
    return number


# ----------------------------------------------------------------------------- value types


class Type:
    """A kind of value: `convert` checks and converts it, `text` describes it for the docs."""

    text = "value"

    def convert(self, value: Any, path: KeyPath) -> Any:  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(frozen=True)
class Number(Type):
    """A finite number, optionally limited to (lower, upper) or [lower, upper]."""

    lower: float | None = None
    upper: float | None = None
    closed: bool = False  # whether the bounds themselves are allowed

    @property
    def text(self) -> str:
        if self.lower == 0 and self.upper is None:
            return "number >= 0" if self.closed else "number > 0"
        if self.lower is None and self.upper is None:
            return "number"
        lo, hi = "[" if self.closed else "(", "]" if self.closed else ")"
        return f"number in {lo}{_g(self.lower, '-inf')}, {_g(self.upper, 'inf')}{hi}"

    def convert(self, value, path):
        number = as_float(value, path)
        ok = True
        if self.lower is not None:
            ok &= number >= self.lower if self.closed else number > self.lower
        if self.upper is not None:
            ok &= number <= self.upper if self.closed else number < self.upper
        if not ok:
            if self.lower == 0 and self.upper is None:
                rule = "a non-negative number" if self.closed else "a positive number"
            else:
                rule = f"a {self.text}"
            raise Invalid(path, f"must be {rule}, got {_short_repr(value)}")
        return number


def _g(value: float | None, missing: str) -> str:
    return missing if value is None else f"{value:g}"


POSITIVE = Number(lower=0.0)
NON_NEGATIVE = Number(lower=0.0, closed=True)
FINITE = Number()


@dataclass(frozen=True)
class Integer(Type):
    minimum: int = 1
    maximum: int | None = None

    @property
    def text(self) -> str:
        if self.maximum is None:
            return f"integer >= {self.minimum}"
        return f"integer in [{self.minimum}, {self.maximum}]"

    def convert(self, value, path):
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise Invalid(path, f"expected an integer, got {describe(value)}")
        number = int(value)
        if number < self.minimum or (self.maximum is not None and number > self.maximum):
            raise Invalid(path, f"must be an {self.text}, got {_short_repr(value)}")
        return number


@dataclass(frozen=True)
class Boolean(Type):
    text = "boolean"

    def convert(self, value, path):
        if not isinstance(value, bool):
            raise Invalid(path, f"expected a boolean (true or false), got {describe(value)}")
        return value


@dataclass(frozen=True)
class String(Type):
    """A string; with `name=True` an identifier (letters, digits, '_', '-')."""

    name: bool = False

    @property
    def text(self) -> str:
        return "name" if self.name else "string"

    def convert(self, value, path):
        if not isinstance(value, str):
            raise Invalid(path, f"expected a string, got {describe(value)}")
        if self.name:
            check_name(value, path)
        return value


def check_name(value: str, path: KeyPath) -> str:
    if not NAME_PATTERN.match(value):
        raise Invalid(path, f"{_quote(value)} is not a valid name: use letters, digits, '_' and '-', "
                            "starting with a letter or '_'")
    return value


@dataclass(frozen=True)
class Vector(Type):
    """Three finite numbers [x, y, z]; `nonzero` rejects the zero vector."""

    nonzero: bool = False

    @property
    def text(self) -> str:
        return "non-zero [x, y, z]" if self.nonzero else "[x, y, z]"

    def convert(self, value, path):
        if not isinstance(value, (list, tuple)) or len(value) != 3:
            raise Invalid(path, f"expected an array of 3 numbers [x, y, z], got {describe(value)}")
        vector = tuple(as_float(x, path + (i,)) for i, x in enumerate(value))
        if self.nonzero and not any(vector):
            raise Invalid(path, "must be a non-zero vector, got [0, 0, 0]")
        return vector


@dataclass(frozen=True)
class PointList(Type):
    minimum: int = 2

    @property
    def text(self) -> str:
        return f"array of >= {self.minimum} [x, y, z]"

    def convert(self, value, path):
        if not isinstance(value, (list, tuple)) or len(value) < self.minimum:
            raise Invalid(path, f"expected an array of at least {self.minimum} points [x, y, z], "
                                f"got {describe(value)}")
        return tuple(Vector().convert(p, path + (i,)) for i, p in enumerate(value))


@dataclass(frozen=True)
class Location(Type):
    """Where along a rod: "start", "end" or an arc length [m] from the start."""

    text = '"start", "end" or number >= 0'

    def convert(self, value, path):
        if isinstance(value, str):
            if value in ("start", "end"):
                return value
            raise Invalid(path, f"expected \"start\", \"end\" or an arc length in m, got {describe(value)}"
                                + suggest(value, ("start", "end")))
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise Invalid(path, f"expected \"start\", \"end\" or an arc length in m, got {describe(value)}")
        return NON_NEGATIVE.convert(value, path)


@dataclass(frozen=True)
class Choice(Type):
    """One of a few strings."""

    options: tuple[str, ...]

    @property
    def text(self) -> str:
        return " or ".join(f'"{o}"' for o in self.options)

    def convert(self, value, path):
        choices = ", ".join(repr(o) for o in self.options)
        if not isinstance(value, str):
            raise Invalid(path, f"expected a string (one of {choices}), got {describe(value)}")
        if value not in self.options:
            noun = path[-1] if path and isinstance(path[-1], str) else "value"
            shown = repr(value) if len(value) <= 40 else _short_repr(value, 40)
            raise Invalid(path, f"unknown {noun} {shown}{suggest(value, self.options)}; valid: {choices}")
        return value


@dataclass(frozen=True)
class Numbers(Type):
    """An array of numbers (each checked by `item`): exactly `length` of them, or at least
    `minimum`; with `increasing`, strictly increasing."""

    item: Number = Number()
    length: int | None = None
    minimum: int = 1
    increasing: bool = False

    @property
    def text(self) -> str:
        what = "numbers" if self.item == FINITE else f"{self.item.text.replace('number', 'numbers', 1)}"
        if self.length is not None:
            return f"array of {self.length} {what}"
        return f"array of >= {self.minimum} {'increasing ' if self.increasing else ''}{what}"

    def convert(self, value, path):
        count = f"{self.length}" if self.length is not None else f"at least {self.minimum}"
        if not isinstance(value, (list, tuple)) or (
                len(value) != self.length if self.length is not None else len(value) < self.minimum):
            raise Invalid(path, f"expected an array of {count} numbers, got {describe(value)}")
        numbers_ = tuple(self.item.convert(x, path + (i,)) for i, x in enumerate(value))
        if self.increasing:
            for i in range(1, len(numbers_)):
                if not numbers_[i] > numbers_[i - 1]:
                    raise Invalid(path + (i,), f"must be increasing: {numbers_[i]:g} does not follow "
                                               f"{numbers_[i - 1]:g}")
        return numbers_


@dataclass(frozen=True)
class Quaternion(Type):
    """A rotation as a quaternion [w, x, y, z], normalized to unit length."""

    text = "[w, x, y, z]"

    def convert(self, value, path):
        if not isinstance(value, (list, tuple)) or len(value) != 4:
            raise Invalid(path, f"expected a quaternion [w, x, y, z] (4 numbers), got {describe(value)}")
        quat = tuple(as_float(x, path + (k,)) for k, x in enumerate(value))
        norm = math.hypot(*quat)
        if not (norm > 0 and math.isfinite(norm)):
            raise Invalid(path, "must be a non-zero quaternion, got [0, 0, 0, 0]")
        return tuple(x / norm for x in quat)


@dataclass(frozen=True)
class QuaternionList(Type):
    """An array of rotations as quaternions [w, x, y, z], each normalized to unit length."""

    text = "array of [w, x, y, z]"

    def convert(self, value, path):
        if not isinstance(value, (list, tuple)):
            raise Invalid(path, f"expected an array of quaternions [w, x, y, z], got {describe(value)}")
        return tuple(Quaternion().convert(item, path + (i,)) for i, item in enumerate(value))


# ----------------------------------------------------------------------------- structure


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()
"""Default of a field that must be given."""


@dataclass(frozen=True)
class Field:
    """One key of a table. `default` None means optional with no value (the model's default)."""

    name: str
    type: Any  # a Type or a structure (Table, Tagged, NamedTables, ArrayOf)
    default: Any = REQUIRED
    unit: str = ""
    doc: str = ""

    @property
    def required(self) -> bool:
        return self.default is REQUIRED


@dataclass(frozen=True)
class Rule:
    """A check across the keys of one table (after each key has been converted)."""

    doc: str
    check: Callable[[dict, KeyPath], None]


def exactly_one(*keys: str) -> Rule:
    names = " and ".join(f"`{k}`" for k in keys)
    quoted = " and ".join(repr(k) for k in keys)

    def check(values: dict, path: KeyPath) -> None:
        given = [k for k in keys if values.get(k) is not None]
        if not given:
            raise Invalid(path, f"give one of {quoted}")
        if len(given) > 1:
            raise Invalid(path, f"give only one of {quoted}, not both" if len(keys) == 2
                          else f"give only one of {quoted}")

    return Rule(f"Give exactly one of {names}.", check)


def at_least_one(*keys: str) -> Rule:
    def check(values: dict, path: KeyPath) -> None:
        if all(values.get(k) is None for k in keys):
            raise Invalid(path, f"give at least one of {', '.join(keys)}")

    return Rule(f"Give at least one of {', '.join(f'`{k}`' for k in keys)}.", check)


def less_than(small: str, large: str) -> Rule:
    def check(values: dict, path: KeyPath) -> None:
        if not values[small] < values[large]:
            raise Invalid(path + (small,), f"must be less than {large} ({values[large]:g}), "
                                           f"got {values[small]:g}")

    return Rule(f"`{small}` must be less than `{large}`.", check)


def not_more_than(small: str, large: str) -> Rule:
    """`small` <= `large` where both are given."""

    def check(values: dict, path: KeyPath) -> None:
        if values[small] is not None and values[large] is not None and values[small] > values[large]:
            raise Invalid(path + (small,), f"must not exceed {large} ({values[large]:g}), got {values[small]:g}")

    return Rule(f"`{small}` must not exceed `{large}`.", check)


def together(first: str, second: str) -> Rule:
    """Both keys or neither."""

    def check(values: dict, path: KeyPath) -> None:
        for a, b in ((first, second), (second, first)):
            if values[a] is not None and values[b] is None:
                raise Invalid(path, f"{a!r} needs {b!r}: give both or neither")

    return Rule(f"`{first}` and `{second}` go together.", check)


def same_length(key: str, other: str, what: str) -> Rule:
    """The array `key` (where given) has one item per item of `other`."""

    def check(values: dict, path: KeyPath) -> None:
        if values[key] is not None and values[other] is not None and len(values[key]) != len(values[other]):
            n = len(values[other])
            raise Invalid(path + (key,), f"expected {n} {what} (one per item of {other}), got {len(values[key])}")

    return Rule(f"`{key}` has one item per item of `{other}`.", check)


def one_form(first: tuple[str, ...], second: tuple[str, ...], *, required: bool = True) -> Rule:
    """Keys of one of two alternative forms, not both (and, if `required`, one of them)."""

    def names(keys):
        return " and ".join(repr(k) for k in keys) if len(keys) == 2 else repr(keys[0])

    a, b = names(first), names(second)

    def check(values: dict, path: KeyPath) -> None:
        has_a = any(values[k] is not None for k in first)
        has_b = any(values[k] is not None for k in second)
        if has_a and has_b:
            raise Invalid(path, f"give {a} or {b}, not both")
        if required and not (has_a or has_b):
            raise Invalid(path, f"give {a.replace(' and ', ' and/or ')}, or {b}")

    doc_a = " and/or ".join(f"`{k}`" for k in first)
    doc_b = " and ".join(f"`{k}`" for k in second)
    return Rule(f"Give {doc_a}, or {doc_b}; not both.", check)


def only_with(key: str, other: str, value: str) -> Rule:
    """`key` applies only where `other` is `value`."""

    def check(values: dict, path: KeyPath) -> None:
        if values[key] is not None and values[other] != value:
            raise Invalid(path + (key,), f"applies only to {other} = {_quote(value)} (here {other} = "
                                         f"{_quote(values[other])})")

    return Rule(f"`{key}` applies only to `{other} = \"{value}\"`.", check)


def needed_by(key: str, other: str, value: str) -> Rule:
    """`other` = `value` needs `key`."""

    def check(values: dict, path: KeyPath) -> None:
        if values[other] == value and values[key] is None:
            raise Invalid(path, f"{other} = {_quote(value)} needs {key!r}")

    return Rule(f"`{other} = \"{value}\"` needs `{key}`.", check)


@dataclass(frozen=True)
class Table:
    """A TOML table with a fixed set of keys."""

    fields: tuple[Field, ...]
    doc: str = ""
    rules: tuple[Rule, ...] = ()
    hints: tuple[tuple[str, str], ...] = ()  # (key, why) for keys that belong elsewhere

    text = "table"

    def convert(self, value, path: KeyPath = (), *, skip: tuple[str, ...] = ()):
        if not isinstance(value, dict):
            raise Invalid(path, f"expected a table, got {describe(value)}")
        known = [f.name for f in self.fields] + list(skip)
        hints = dict(self.hints)
        for key in value:
            if not isinstance(key, str):
                raise Invalid(path, f"keys must be strings, got {describe(key)}")
            if key not in known:
                if key in hints:
                    raise Invalid(path + (key,), hints[key])
                raise Invalid(path, f"unknown key {key!r}{suggest(key, known)}")
        out = {}
        for f in self.fields:
            if f.name in value:
                out[f.name] = f.type.convert(value[f.name], path + (f.name,))
            elif f.required:
                raise Invalid(path, f"missing required key {f.name!r}")
            elif isinstance(f.type, (Table, Tagged)) and f.default is not None:
                out[f.name] = f.type.convert(f.default, path + (f.name,))
            else:
                out[f.name] = f.default
        for rule in self.rules:
            rule.check(out, path)
        return out


@dataclass(frozen=True)
class Tagged:
    """A table whose `tag` key picks one of several variant tables (a section's shape, ...)."""

    tag: str
    variants: dict[str, Table]
    doc: str = ""
    default: str | None = None  # the variant taken when the tag is missing

    text = "table"

    def convert(self, value, path):
        if not isinstance(value, dict):
            raise Invalid(path, f"expected a table, got {describe(value)}")
        choices = ", ".join(repr(v) for v in self.variants)
        tag = value[self.tag] if self.tag in value else self.default
        if self.tag not in value and tag is None:
            raise Invalid(path, f"missing required key {self.tag!r} (one of {choices})")
        if not isinstance(tag, str):
            raise Invalid(path + (self.tag,), f"expected a string (one of {choices}), got {describe(tag)}")
        if tag not in self.variants:
            raise Invalid(path + (self.tag,),
                          f"unknown {self.tag} {tag!r}{suggest(tag, self.variants)}; valid: {choices}")
        out = self.variants[tag].convert(value, path, skip=(self.tag,))
        out[self.tag] = tag
        return out


@dataclass(frozen=True)
class NamedTables:
    """`[group.NAME]` tables: a table of named items, at least `minimum` of them."""

    item: Table | Tagged
    minimum: int = 1

    text = "table of named tables"

    def convert(self, value, path):
        if not isinstance(value, dict):
            raise Invalid(path, f"expected a table of named tables, got {describe(value)}")
        if len(value) < self.minimum:
            raise Invalid(path, f"needs at least {self.minimum} entr{'y' if self.minimum == 1 else 'ies'}")
        out = {}
        for name, item in value.items():
            if not isinstance(name, str):
                raise Invalid(path, f"keys must be strings, got {describe(name)}")
            check_name(name, path + (name,))
            out[name] = self.item.convert(item, path + (name,))
        return out


@dataclass(frozen=True)
class ArrayOf:
    """`[[group]]`: an array of tables."""

    item: Table | Tagged

    text = "array of tables"

    def convert(self, value, path):
        if not isinstance(value, (list, tuple)):
            raise Invalid(path, f"expected an array of tables, got {describe(value)}")
        return [self.item.convert(item, path + (i,)) for i, item in enumerate(value)]


# ----------------------------------------------------------------------------- the scene

_ROLL = Field("section_roll", FINITE, 0.0, "deg", "Turns the section (iy, iz) about the tangent.")


def _rod_field(doc: str = "The rod, a name from `[rods]`.") -> Field:
    return Field("rod", String(name=True), unit="", doc=doc)


_AT = Field("at", Location(), unit="m", doc='Where on the rod: `"start"`, `"end"` or the arc length from the start.')

MATERIAL = Table((
    Field("youngs_modulus", POSITIVE, unit="Pa", doc="Young's modulus E."),
    Field("poisson_ratio", Number(-1.0, 0.5), None, "-", "Poisson's ratio nu; sets G = E / (2 (1 + nu))."),
    Field("shear_modulus", POSITIVE, None, "Pa", "Shear modulus G."),
    Field("density", NON_NEGATIVE, unit="kg/m^3", doc="Mass density (gravity acts through it)."),
), doc="An isotropic linear-elastic material.", rules=(exactly_one("poisson_ratio", "shear_modulus"),))

SECTION = Tagged("shape", {
    "circle": Table((Field("diameter", POSITIVE, unit="m", doc="Diameter."),), doc="Solid circle."),
    "rectangle": Table((
        Field("width", POSITIVE, unit="m", doc="Extent along the section's y axis iy."),
        Field("height", POSITIVE, unit="m", doc="Extent along the section's z axis iz."),
    ), doc="Solid rectangle (Saint-Venant torsion constant)."),
    "tube": Table((
        Field("outer_diameter", POSITIVE, unit="m", doc="Outer diameter."),
        Field("inner_diameter", NON_NEGATIVE, unit="m", doc="Inner diameter (0 gives a solid circle)."),
    ), doc="Hollow circle.", rules=(less_than("inner_diameter", "outer_diameter"),)),
    "ellipse": Table((
        Field("width", POSITIVE, unit="m", doc="Axis along the section's y axis iy."),
        Field("height", POSITIVE, unit="m", doc="Axis along the section's z axis iz."),
    ), doc="Solid ellipse."),
}, doc="The cross section, picked by `shape`.")

_UP = (0.0, 0.0, 1.0)
CENTERLINE = Tagged("kind", {
    "line": Table((
        Field("start", Vector(), unit="m", doc="First point (s = 0)."),
        Field("end", Vector(), unit="m", doc="Last point (s = length)."),
        Field("up", Vector(nonzero=True), _UP, "-", "Section axis iz: `up` made normal to the line."),
        _ROLL,
    ), doc="Straight line."),
    "arc": Table((
        Field("start", Vector(), unit="m", doc="First point."),
        Field("tangent", Vector(nonzero=True), unit="-", doc="Direction at the start; normal to `normal`."),
        Field("normal", Vector(nonzero=True), unit="-",
              doc="Axis the arc turns about (right-handed); the section axis iz."),
        Field("radius", POSITIVE, unit="m", doc="Radius."),
        Field("angle", POSITIVE, unit="deg", doc="Angle swept."),
        _ROLL,
    ), doc="Circular arc (open)."),
    "circle": Table((
        Field("center", Vector(), unit="m", doc="Center."),
        Field("radius", POSITIVE, unit="m", doc="Radius."),
        Field("normal", Vector(nonzero=True), unit="-",
              doc="Axis the ring runs about (right-handed); the section axis iz."),
        Field("start_direction", Vector(nonzero=True), unit="-",
              doc="From the center toward s = 0 (made normal to `normal`)."),
        _ROLL,
    ), doc="Closed ring: a rod with no ends (at least 3 elements)."),
    "helix": Table((
        Field("center", Vector(), unit="m", doc="A point on the axis (the height of s = 0)."),
        Field("axis", Vector(nonzero=True), unit="-", doc="Axis direction; the helix climbs along it."),
        Field("radius", POSITIVE, unit="m", doc="Radius."),
        Field("pitch", FINITE, unit="m", doc="Rise per turn; negative for a left-handed helix."),
        Field("turns", POSITIVE, unit="-", doc="Number of turns (may be fractional)."),
        Field("start_direction", Vector(nonzero=True), (1.0, 0.0, 0.0), "-",
              doc="From the axis toward s = 0 (made normal to `axis`)."),
        _ROLL,
    ), doc="Helix (Frenet frame: iy toward the axis)."),
    "curve": Table((
        Field("points", PointList(), unit="m", doc="Points the curve passes through (a cubic spline)."),
        Field("up", Vector(nonzero=True), _UP, "-", "Section axis iz: `up` made normal to the tangent."),
        Field("closed", Boolean(), False, "-", "Join the last point to the first (a ring)."),
        _ROLL,
    ), doc="Smooth curve through points."),
    "usd": Table((
        Field("file", String(), unit="", doc="A USD file (.usda, .usdc, .usdz), relative to the scene file's folder."),
        Field("prim", String(), unit="", doc='Path of a BasisCurves prim in it, e.g. `"/World/rope/curve"`.'),
        Field("curve", Integer(0), 0, "", "Which curve of the prim (0 = the first)."),
        Field("time", FINITE, None, "", "Time code to read (default: the earliest time sample, or the default value)."),
        Field("up", Vector(nonzero=True), _UP, "-", "Section axis iz: `up` made normal to the tangent."),
        _ROLL,
    ), doc="A curve drawn in a DCC tool or written by a bake: cubic Bezier, B-spline and Catmull-Rom curves "
           "are taken exactly, linear ones as the smooth curve through their points; the prim's transform "
           "and the stage's metersPerUnit and upAxis are applied."),
}, doc="The reference (unloaded) centerline, picked by `kind`.")

MAX_ELEMENTS = 100_000
"""A guard against typos: the mesh of 100,000 elements alone takes about 450 MB."""

ROD = Table((
    Field("material", String(name=True), unit="", doc="A name from `[materials]`."),
    Field("elements", Integer(1, MAX_ELEMENTS), unit="", doc="Number of equal elements."),
    Field("section", SECTION, unit="", doc="Cross section (see below)."),
    Field("centerline", CENTERLINE, unit="", doc="Reference centerline (see below)."),
    Field("rest_shape", Choice(("centerline", "straight")), "centerline", "",
          "Where the rod is free of stress: along its centerline, or straight (the centerline is then only "
          "its starting shape, bent against its stiffness, as a rope laid or tied along a path is; the "
          "twist of the centerline's frames stays free of stress)."),
    Field("self_contact", Boolean(), False, "-", "The rod may not pass through itself (contact)."),
    Field("contact_radius", POSITIVE, None, "m", "Thickness for contact (default: the section's bounding radius)."),
    Field("stretch_scale", Number(0.0, 1.0, closed=True), 1.0, "-",
          "Factor on the axial stiffness EA alone: below 1 it relieves the membrane locking of very slender rods "
          "(see docs/theory.md); in (0, 1]."),
    Field("twist_turns", Integer(-10_000, 10_000), 0, "",
          "Closed rods only: whole turns of twist closed into the ring (its linking number relative "
          "to the reference frames)."),
), doc="One rod: centerline, section, material and mesh.")

_FIX_VALUES = Table(tuple(
    Field(name, FINITE, None, unit, doc) for name, unit, doc in (
        ("u", "m", "Displacement along ix."), ("v", "m", "Displacement along iy."),
        ("w", "m", "Displacement along iz."), ("du", "-", "du/ds."), ("dv", "-", "dv/ds."),
        ("dw", "-", "dw/ds."), ("phi", "rad", "Torsion angle (radians, unlike the other angles)."),
    )
), doc="Prescribed nodal unknowns, in the reference frame (ix, iy, iz) at the node.",
    rules=(at_least_one(*DOF_NAMES),))

SPIN = Table((
    Field("axis", Vector(nonzero=True), unit="-",
          doc="Axis of rotation, global; it passes through the held point (right-handed)."),
    Field("omega0", FINITE, None, "rad/s", "Angular speed at t = 0 (constant-acceleration form; default 0)."),
    Field("alpha", FINITE, None, "rad/s^2",
          "Angular acceleration: omega = omega0 + alpha t (constant-acceleration form; default 0)."),
    Field("times", Numbers(minimum=2, increasing=True), None, "s", "Times of a table of angular speeds."),
    Field("omega", Numbers(minimum=2), None, "rad/s",
          "Angular speeds at `times`, interpolated without overshoot; before the first time, the first."),
), doc="Turns the held frame about a fixed axis: a spinning hub.", rules=(
    one_form(("omega0", "alpha"), ("times", "omega")), together("times", "omega"),
    same_length("omega", "times", "speeds"),
))

KEYFRAMES = Table((
    Field("times", Numbers(minimum=2, increasing=True), unit="s", doc="Key times."),
    Field("positions", PointList(), None, "m", "Global positions of the held point, one per time."),
    Field("rotations", QuaternionList(), None, "-",
          "Rotations [w, x, y, z] (normalized; about global axes) applied to the held frame, one per "
          "time; clamps only."),
    Field("interpolation", Choice(("smooth", "linear")), "smooth", "-",
          '`"smooth"`: cubic spline (positions) and C2 rotation spline; `"linear"`: piecewise linear and slerp.'),
), doc="Moves the held point (and turns a clamp's frame) through keyed poses; before the first and "
       "after the last time the pose holds.", rules=(
    at_least_one("positions", "rotations"), same_length("positions", "times", "positions"),
    same_length("rotations", "times", "rotations"),
))

MOTION = Tagged("kind", {"spin": SPIN, "keyframes": KEYFRAMES},
                doc="Prescribed motion of a pin or clamp over time (dynamics), picked by `kind`.")

_NO_MOTION = (("motion", "only a pin or a clamp can move (motion); this constraint is fixed in time"),)

ROTATE = Table((
    Field("axis", Vector(nonzero=True), unit="-", doc="Axis of rotation, global; it passes through the held point (right-handed)."),
    Field("angle", FINITE, unit="deg", doc="Angle at full load; at load factor lam the frame is turned by lam * angle (any number of turns)."),
), doc="A prescribed rotation of a clamp's held frame that scales with the load factor, like the loads: a "
       "twist controlled by a static or arc-length analysis.")

CONSTRAINT = Tagged("kind", {
    "pin": Table((
        _rod_field(), _AT,
        Field("position", Vector(), None, "m", "Where the point is held (default: where it is)."),
        Field("motion", MOTION, None, "",
              "Moves the held point over time: keyframes with `positions` (see below)."),
    ), doc="Holds a point of the centerline; the rod turns freely about it."),
    "clamp": Table((
        _rod_field(), _AT,
        Field("position", Vector(), None, "m", "Where the point is held (default: where it is)."),
        Field("direction", Vector(nonzero=True), None, "-", "Held tangent direction (default: the reference tangent)."),
        Field("roll", FINITE, 0.0, "deg", "Roll of the section about the held direction."),
        Field("motion", MOTION, None, "",
              "Moves and turns the held frame over time: a spin or keyframes (see below)."),
        Field("rotate", ROTATE, None, "",
              "Statics: turns the held frame about a global axis by an angle that grows with the load (see below)."),
        Field("slide", Vector(nonzero=True), None, "-",
              "Frees the held point along this global direction (the force along it vanishes)."),
    ), doc="Holds a point, the tangent direction and the section's roll; axial stretch stays free."),
    "fix": Table((
        _rod_field(),
        Field("at", Location(), unit="m", doc='A node of the rod: `"start"`, `"end"` or its arc length.'),
        Field("values", _FIX_VALUES, unit="", doc="The prescribed unknowns (see below)."),
    ), doc="Prescribes nodal unknowns directly.", hints=_NO_MOTION),
    "joint": Table((
        _rod_field("The first rod."), _AT,
        Field("other", String(name=True), unit="", doc="The second rod."),
        Field("other_at", Location(), unit="m", doc="Where on the second rod."),
    ), doc="Socket joint: two points (of two rods, or of one) share their position.", hints=_NO_MOTION),
}, doc="Constraints, picked by `kind`.")

LOAD = Tagged("kind", {
    "point_force": Table((
        _rod_field(), _AT, Field("force", Vector(), unit="N", doc="Force, global components (dead)."),
    ), doc="A dead force at a point."),
    "point_moment": Table((
        _rod_field(), _AT,
        Field("moment", Vector(), unit="N m", doc="Moment, global components (in the reference configuration)."),
        Field("follower", Boolean(), False, "-",
              doc="false: about a fixed global axis; true: turns with the section."),
    ), doc="A point moment."),
    "distributed_force": Table((
        _rod_field(), Field("force", Vector(), unit="N/m", doc="Force per unit length, global components (dead)."),
    ), doc="A dead force per unit length along the whole rod."),
}, doc="Loads, picked by `kind`; all grow together from 0 to full over the load steps.")

_STATIC_DEFAULTS = StaticSettings()
MAX_STEPS = 1_000_000

_DYNAMIC_DEFAULTS = DynamicSettings(duration=1.0)
MAX_FRAMES = 1_000_000


def _frame_count(values: dict, path: KeyPath) -> None:
    frames = values["duration"] * values["fps"]
    if not frames >= 1.0 - 1e-9:
        raise Invalid(path + ("duration",), f"gives no output frame: duration * fps = {frames:g} is less than 1")
    if frames > MAX_FRAMES:
        raise Invalid(path + ("duration",), f"gives too many output frames: duration * fps = {frames:g} exceeds "
                                            f"{MAX_FRAMES}")


def _start_needs(values: dict, path: KeyPath) -> None:
    if values["start"] == "velocity" and values["initial_velocity"] is None:
        raise Invalid(path, "start = \"velocity\" needs 'initial_velocity'")


_CHART = Field("chart", Choice(CHARTS), _STATIC_DEFAULTS.chart, "-",
               '`"adaptive"`: every element has its own pole, re-anchored between steps so a rope may '
               'point anywhere; `"euler321"`: the paper\'s fixed pole (the reference z axis), singular '
               "where a deformed tangent becomes parallel to it.")

_DYNAMIC = Table((
    Field("duration", POSITIVE, unit="s", doc="Simulated time, from t = 0."),
    Field("dt", POSITIVE, _DYNAMIC_DEFAULTS.dt, "s", "Initial time step (then adapted, with `adaptive`)."),
    Field("fps", POSITIVE, _DYNAMIC_DEFAULTS.fps, "1/s",
          "Output frames per second: frames at t = k / fps, for k / fps <= duration; steps land on them."),
    Field("integrator", Choice(INTEGRATORS), _DYNAMIC_DEFAULTS.integrator, "-",
          '`"newmark"`: average acceleration (energy-conserving, the paper\'s); `"generalized_alpha"`: '
          "damps the highest frequencies by `rho_inf`."),
    Field("rho_inf", Number(0.0, 1.0, closed=True), None, "-",
          "Generalized-alpha's spectral radius at infinite frequency: 1 (the default) damps nothing, "
          "0 annihilates the highest modes in one step."),
    Field("adaptive", Boolean(), _DYNAMIC_DEFAULTS.adaptive, "-",
          "Adapt the step to Newton's iteration count; false keeps `dt` (failed steps are still cut, and "
          "the step grows back to `dt` by the growth factor 1.5 per accepted step)."),
    Field("start", Choice(STARTS), _DYNAMIC_DEFAULTS.start, "-",
          '`"rest"`: the reference shape at rest; `"static"`: static equilibrium under the loads and '
          'gravity, at rest; `"velocity"`: the reference shape moving at `initial_velocity`.'),
    Field("initial_velocity", Vector(), None, "m/s",
          'Velocity of every point at t = 0, global components, for `start = "velocity"` (supports keep theirs).'),
    Field("dt_min", POSITIVE, _DYNAMIC_DEFAULTS.dt_min, "s", "Smallest step: a step that fails below it stops the run."),
    Field("dt_max", POSITIVE, None, "s", "Largest step (default: one frame, 1 / fps)."),
    Field("target_iterations", Integer(1, 10_000), _DYNAMIC_DEFAULTS.target_iterations, "",
          "Newton iterations per step that the adaptive step size aims at."),
    Field("error_tolerance", POSITIVE, _DYNAMIC_DEFAULTS.error_tolerance, "-",
          "Local position error per step that the adaptive step size keeps below, relative to the "
          "longest rod (the Newmark estimate of Zienkiewicz & Xie)."),
    Field("max_iterations", Integer(1, 10_000), _DYNAMIC_DEFAULTS.max_iterations, "",
          "Newton iterations per step before the step is cut."),
    Field("tolerance", POSITIVE, _DYNAMIC_DEFAULTS.residual_tolerance, "-",
          "Convergence: residual norm relative to the step's force scale (loads, inertia, reactions)."),
    Field("line_search", Boolean(), _DYNAMIC_DEFAULTS.line_search, "-",
          "Backtrack Newton steps that blow the residual up."),
    Field("load_steps", Integer(1, MAX_STEPS), None, "",
          f'Load steps of the static solve of `start = "static"` (default {_STATIC_DEFAULTS.load_steps}).'),
    _CHART,
), doc="Motion over time: M q'' + C q' + F(q) = R, stepped by Newton at every step; frames are written "
       "at a fixed rate.", rules=(
    Rule("Frames: `duration * fps` must be at least 1 (and at most 1000000).", _frame_count),
    only_with("rho_inf", "integrator", "generalized_alpha"),
    Rule('`start = "velocity"` needs `initial_velocity`.', _start_needs),
    only_with("initial_velocity", "start", "velocity"),
    only_with("load_steps", "start", "static"),
    not_more_than("dt_min", "dt"), not_more_than("dt_min", "dt_max"),
))

_STATIC = Table((
    Field("load_steps", Integer(1, MAX_STEPS), _STATIC_DEFAULTS.load_steps, "",
          "Equal load increments from 0 to the full loads (halved where Newton fails)."),
    Field("max_iterations", Integer(1, 10_000), _STATIC_DEFAULTS.max_iterations, "",
          "Newton iterations per load step before the step is cut."),
    Field("tolerance", POSITIVE, _STATIC_DEFAULTS.residual_tolerance, "-",
          "Convergence: residual norm relative to the load scale."),
    Field("line_search", Boolean(), _STATIC_DEFAULTS.line_search, "-",
          "Backtrack Newton steps that blow the residual up."),
    _CHART,
), doc="Static equilibrium by Newton's method with load stepping.", hints=tuple(
    (f.name, 'is a key of a dynamic analysis: add kind = "dynamic"')
    for f in _DYNAMIC.fields if f.name not in ("load_steps", "max_iterations", "tolerance", "line_search", "chart")
))

_ARCLENGTH_DEFAULTS = ArcLengthSettings()

_ARCLENGTH = Table((
    Field("target", POSITIVE, _ARCLENGTH_DEFAULTS.target, "-",
          "Load factor to stop at (loads, prescribed displacements and rotations scale with it)."),
    Field("initial_step", POSITIVE, _ARCLENGTH_DEFAULTS.initial_step, "-",
          "First step, as a load-factor increment along the initial tangent."),
    Field("max_step", POSITIVE, _ARCLENGTH_DEFAULTS.max_step, "-",
          "Largest step, in the same units (the arc length of a step over that of a unit load "
          "factor along the initial tangent)."),
    Field("min_step", POSITIVE, _ARCLENGTH_DEFAULTS.min_step, "-",
          "Smallest step: a step that fails below it stops the run."),
    Field("target_iterations", Integer(1, 10_000), _ARCLENGTH_DEFAULTS.target_iterations, "",
          "Newton iterations per step that the step control aims at."),
    Field("max_iterations", Integer(1, 10_000), _ARCLENGTH_DEFAULTS.max_iterations, "",
          "Newton iterations per step before the step is cut."),
    Field("max_points", Integer(1, MAX_STEPS), _ARCLENGTH_DEFAULTS.max_points, "",
          "Most path points before the run stops short of the target."),
    Field("tolerance", POSITIVE, _ARCLENGTH_DEFAULTS.residual_tolerance, "-",
          "Convergence: residual norm relative to the loads or the reactions."),
    Field("stops", Numbers(POSITIVE, increasing=True), None, "-",
          "Load factors below the target where the path also lands exactly (their first crossing)."),
    Field("eigenvalues", Integer(0, 100), _ARCLENGTH_DEFAULTS.eigenvalues, "",
          "Tangent eigenvalues nearest zero reported at every point (stability); the count of negative "
          "ones is always reported."),
    _CHART,
), doc="The equilibrium path by arc-length continuation (modified Riks): follows it through limit and "
       "turning points; `result.npz` holds every converged point, `time` its load factor.", rules=(
    not_more_than("min_step", "initial_step"), not_more_than("initial_step", "max_step"),
), hints=tuple(
    (f.name, 'is a key of a dynamic analysis: add kind = "dynamic"')
    for f in _DYNAMIC.fields if f.name not in ("max_iterations", "tolerance", "line_search", "chart",
                                               "target_iterations")
) + (("load_steps", 'is a key of a static analysis: an arc-length path chooses its own steps '
                    '(see initial_step and max_step)'),
     ("line_search", "is a key of a static or dynamic analysis; an arc-length step that fails is cut instead")))

ANALYSIS = Tagged("kind", {"static": _STATIC, "dynamic": _DYNAMIC, "arclength": _ARCLENGTH},
                  doc="What to compute, picked by `kind`.", default="static")

DAMPING = Table((
    Field("alpha", NON_NEGATIVE, None, "1/s", "Mass-proportional coefficient (default 0)."),
    Field("beta", NON_NEGATIVE, None, "s", "Stiffness-proportional coefficient (default 0)."),
    Field("ratios", Numbers(NON_NEGATIVE, length=2), None, "-",
          "Damping ratios [z1, z2] (fractions of critical) wanted at `frequencies`."),
    Field("frequencies", Numbers(POSITIVE, length=2), None, "Hz", "The two frequencies [f1, f2] of `ratios`."),
), doc="Rayleigh damping C = alpha M + beta K of a dynamic analysis: coefficients, or the damping ratios "
       "z = alpha / (2 w) + beta w / 2 at two frequencies (w = 2 pi f).", rules=(
    one_form(("alpha", "beta"), ("ratios", "frequencies")), together("ratios", "frequencies"),
))

PROBE = Table((_rod_field(), _AT), doc="A point whose final fields go into summary.json.")

_BAKE_DEFAULTS = BakeOptions()
UNIT_INTERVAL = Number(0.0, 1.0, closed=True)

BAKE = Table((
    Field("format", Choice(STAGE_FORMATS), _BAKE_DEFAULTS.format, "-",
          '`"usdc"` (binary), `"usda"` (text) or `"usdz"` (a package with the texture).'),
    Field("name", String(name=True), None, "",
          "File name of the stage, without the extension (default: the scene name)."),
    Field("curves", Choice(CURVE_KINDS), _BAKE_DEFAULTS.curves, "-",
          'Centerlines as BasisCurves: `"bezier"` (cubic, exact from the elements), `"catmullRom"` or `"bspline"` '
          '(cubic through the samples, for renderers that want those bases), `"linear"` or `"none"`.'),
    Field("samples", Integer(1, 64), _BAKE_DEFAULTS.samples, "", "Samples (tube rings, curve points) per element."),
    Field("sides", Integer(3, 256), _BAKE_DEFAULTS.sides, "", "Segments around a round or elliptical section."),
    Field("joints", Choice(JOINT_PLACEMENTS), _BAKE_DEFAULTS.joints, "-",
          'Skeleton joints at every sample (`"samples"`: the skin reproduces the tube) or every node (`"nodes"`).'),
    Field("up_axis", Choice(UP_AXES), _BAKE_DEFAULTS.up_axis, "-",
          '`"Z"` as simulated, or `"Y"`: the data rotated so that +z becomes +y.'),
    Field("meters_per_unit", POSITIVE, _BAKE_DEFAULTS.meters_per_unit, "m",
          "Length unit of the stage (0.01: centimetres); lengths are converted."),
    Field("fps", POSITIVE, None, "1/s",
          "Time codes per second (default: the dynamic analysis' fps; for statics 24, one load step per time code)."),
    Field("color", Numbers(UNIT_INTERVAL, length=3), _BAKE_DEFAULTS.color, "-", "Material colour, linear RGB."),
    Field("roughness", UNIT_INTERVAL, _BAKE_DEFAULTS.roughness, "-", "Material roughness."),
    Field("stripes", Boolean(), _BAKE_DEFAULTS.stripes, "-",
          "A stripe texture along the tube that shows its twist (a PNG next to the stage)."),
    Field("clip_frames", Integer(0, 1_000_000), _BAKE_DEFAULTS.clip_frames, "",
          "Time samples per value-clip layer of a groom's curves, in a folder next to the stage, so that a large "
          "groom's bake holds one layer's samples in memory at a time (0: every sample in the stage itself)."),
), doc="How the USD stage of `usd = true` is written (see docs/bake.md).")

_RENDER_DEFAULTS = PreviewOptions()

RENDER = Table((
    Field("width", Integer(16, 8192), _RENDER_DEFAULTS.width, "px", "Image width."),
    Field("height", Integer(16, 8192), _RENDER_DEFAULTS.height, "px", "Image height (an mp4 needs both even)."),
    Field("fps", POSITIVE, None, "1/s",
          "Frames per second (default: the dynamic analysis' fps; for statics 24 load steps per second)."),
    Field("movie", Choice(MOVIE_FORMATS), _RENDER_DEFAULTS.movie, "-",
          '`"mp4"` (H.264), `"gif"` or `"none"`: the movie written next to the frames.'),
    Field("frames", Boolean(), _RENDER_DEFAULTS.frames, "-", "Write every frame as a PNG."),
    Field("mode", Choice(MODES), _RENDER_DEFAULTS.mode, "-",
          '`"animation"` (every frame of the run), `"still"` (one frame), `"turntable"` (the camera turns '
          'once round one frame); `"auto"`: animation of a dynamic run, a still of a static one.'),
    Field("frame", Integer(-MAX_FRAMES, MAX_FRAMES), _RENDER_DEFAULTS.frame, "",
          "Time sample of a still or turntable (negative: from the end; -1 the last)."),
    Field("turntable_seconds", POSITIVE, _RENDER_DEFAULTS.turntable_seconds, "s", "Duration of one turn."),
    Field("camera_position", Vector(), None, "m", "Camera position (default: framed so every rod stays in view)."),
    Field("camera_direction", Vector(nonzero=True), _RENDER_DEFAULTS.camera_direction, "-",
          "Direction from the target to the camera, when it is framed automatically."),
    Field("look_at", Vector(), None, "m", "Point the camera looks at (default: the centre of the rods' bounds)."),
    Field("view_up", Vector(nonzero=True), _RENDER_DEFAULTS.view_up, "-",
          "Up on screen; the ground grid is normal to it."),
    Field("background", Numbers(UNIT_INTERVAL, length=3), _RENDER_DEFAULTS.background, "-", "Background colour, RGB."),
    Field("grid", Boolean(), _RENDER_DEFAULTS.grid, "-", "A ground grid under the lowest point of the run."),
    Field("stripes", Boolean(), _RENDER_DEFAULTS.stripes, "-",
          "A dark stripe along each tube that winds as it twists."),
    Field("color", Numbers(UNIT_INTERVAL, length=3), _RENDER_DEFAULTS.color, "-", "Tube colour, RGB."),
    Field("color_by", Choice(FIELDS), _RENDER_DEFAULTS.color_by, "-",
          'Colour the tubes by a result field, with a colour bar: `"strain"` (axial e), `"twist"` '
          '(rho1 - k1, rad/m) or `"moment"` (bending moment magnitude, N m).'),
    Field("color_range", Numbers(FINITE, length=2, increasing=True), None, "",
          "Field values [low, high] at the ends of the colour bar (default: the range over the rendered frames)."),
    Field("samples", Integer(1, 64), _RENDER_DEFAULTS.samples, "", "Tube rings per element."),
    Field("sides", Integer(3, 256), _RENDER_DEFAULTS.sides, "", "Segments around a round section."),
    Field("anti_aliasing", Boolean(), _RENDER_DEFAULTS.anti_aliasing, "-",
          "Smooth edges: render at twice the size and average (about 3x the time)."),
), doc="How the preview of `preview = true` (and the default of `ropekit preview`) is rendered (see docs/preview.md).")

LOG = Table((
    Field("tubes", Boolean(), None, "-",
          "Log each rod's tube as a triangle list in /rods (default: when the run is baked, `usd = true`)."),
), doc="How the run log `DIR/run.mcap` of `mcap = true` is written (see docs/preview.md).")

SCENE_TABLE = Table((
    Field("name", String(name=True), None, "",
          "Scene name (default: the file name without `.toml`); used in the default output folder."),
    Field("gravity", Vector(), (0.0, 0.0, 0.0), "m/s^2", "Gravity acceleration, global components."),
), doc="The scene as a whole.")

OUTPUT = Table((
    Field("dir", String(), None, "",
          "Output folder (default `out/<scene name>`), relative to the working directory."),
    Field("probes", ArrayOf(PROBE), [], "", "Points reported in summary.json."),
    Field("usd", Boolean(), False, "-", "Bake the run to a USD stage in the output folder (see `[output.bake]`)."),
    Field("skin", Boolean(), _BAKE_DEFAULTS.skin, "-", "In the stage: the tube as a skinned mesh (UsdSkel)."),
    Field("mesh", Boolean(), _BAKE_DEFAULTS.mesh, "-",
          "In the stage: the tube as a plain mesh with time-sampled points, for tools without UsdSkel."),
    Field("bake", BAKE, {}, "", "`[output.bake]`: how the stage is written."),
    Field("mcap", Boolean(), True, "-", "Write the run log `run.mcap` (MCAP, for Foxglove) into the output folder."),
    Field("log", LOG, {}, "", "`[output.log]`: what the run log holds."),
    Field("preview", Boolean(), False, "-",
          "Render a preview (PNG frames and a movie) into `preview/` in the output folder (see `[output.render]`)."),
    Field("render", RENDER, {}, "", "`[output.render]`: how the preview is rendered."),
), doc="Where results go.")

_FRICTION = Field("friction", NON_NEGATIVE, None, "-",
                  "Coulomb coefficient with the rods (default: `[contact] friction`; dynamics only).")

_MESH_FILE = (
    Field("file", String(), unit="", doc="OBJ, STL or PLY file (relative to the scene file)."),
    Field("scale", POSITIVE, 1.0, "-", "Uniform scale, applied first."),
    Field("rotation", Quaternion(), [1.0, 0.0, 0.0, 0.0], "-", "Rotation [w, x, y, z], applied second."),
    Field("translation", Vector(), [0.0, 0.0, 0.0], "m", "Translation, applied last."),
)
"""A triangle mesh read from a file and placed: a mesh collider's and a groom root's keys."""

_COLLIDER_MOTION = Field(
    "motion", MOTION, None, "",
    "Rigid motion over time (dynamics), about the collider's reference point (a plane's `point`, a sphere's "
    "or box's `center`, a capsule's midpoint, a mesh's vertex mean): `keyframes` with `positions` of that point "
    "and/or `rotations` about it, or a `spin` about an axis through it. It pushes the rods through the "
    "barrier and never through them, and drags them by friction.")

COLLIDER = Tagged("kind", {
    "plane": Table((
        Field("point", Vector(), [0.0, 0.0, 0.0], "m", "A point of the plane."),
        Field("normal", Vector(nonzero=True), [0.0, 0.0, 1.0], "-", "Outward normal: the solid lies behind it."),
        _FRICTION, _COLLIDER_MOTION,
    ), doc="A solid half space (a floor)."),
    "sphere": Table((
        Field("center", Vector(), unit="m", doc="Centre."),
        Field("radius", POSITIVE, unit="m", doc="Radius."),
        _FRICTION, _COLLIDER_MOTION,
    ), doc="A solid ball."),
    "capsule": Table((
        Field("a", Vector(), unit="m", doc="One end of the axis."),
        Field("b", Vector(), unit="m", doc="The other end."),
        Field("radius", POSITIVE, unit="m", doc="Radius about the axis."),
        _FRICTION, _COLLIDER_MOTION,
    ), doc="All points within `radius` of the segment from `a` to `b`."),
    "box": Table((
        Field("center", Vector(), unit="m", doc="Centre."),
        Field("size", Vector(), unit="m", doc="Edge lengths [x, y, z] before the rotation."),
        Field("rotation", Quaternion(), [1.0, 0.0, 0.0, 0.0], "-", "Rotation [w, x, y, z]."),
        _FRICTION, _COLLIDER_MOTION,
    ), doc="A solid box."),
    "mesh": Table((*_MESH_FILE, _FRICTION, _COLLIDER_MOTION), doc="A triangle surface read with trimesh."),
}, doc="Rigid obstacles, picked by `kind`; static, or moving rigidly with a `motion` (dynamics).")

CONTACT = Table((
    Field("friction", NON_NEGATIVE, 0.0, "-", "Default Coulomb coefficient of every pair (dynamics only)."),
    Field("thickness", POSITIVE, None, "m", "Contact radius of every rod (default: each rod's, the largest wins)."),
    Field("dhat", POSITIVE, None, "m", "Gap at which the barrier starts to push (default: 1% of the thickness)."),
    Field("stiffness", POSITIVE, None, "-", "Barrier stiffness (default: from the rods' weight, see docs/contact.md)."),
    Field("segments", Integer(1, 64), 4, "", "Straight sub-segments per element in the contact geometry."),
    Field("slip_speed", POSITIVE, 1e-3, "m/s",
          "Friction's smoothing: below this slip speed it is a stiff drag, so sticking contacts creep at most this "
          "fast; smaller is stiffer and slower to solve."),
), doc="How contact is resolved. With `[contact]` present, different rods also contact each other.")

GROOM_CURVES = Table((
    Field("file", String(), unit="", doc="A USD file, relative to the scene file's folder."),
    Field("prim", String(), unit="", doc="Path of a BasisCurves prim with one curve per strand, root first."),
    Field("time", FINITE, None, "", "Time code to read (default: the earliest time sample, or the default value)."),
), doc="Strands from a BasisCurves prim (any basis; widths per vertex, per curve or constant).")

GROOM_GENERATE = Table((
    Field("count", Integer(1, 100_000), unit="", doc="Number of strands, rooted uniformly by area."),
    Field("length", POSITIVE, unit="m", doc="Mean strand length."),
    Field("length_spread", Number(0.0, 0.99), 0.0, "-", "Lengths spread uniformly over length (1 +- spread)."),
    Field("curl_radius", NON_NEGATIVE, 0.0, "m", "Radius of each strand's helical curl about the normal."),
    Field("curl_turns", NON_NEGATIVE, 0.0, "-", "Turns of the curl along a strand (0: straight)."),
    Field("seed", Integer(0), 0, "", "Seed of the roots, lengths and curl phases."),
), doc="Strands grown along the root surface's normal.")

GROOM_ROOT = Tagged("kind", {
    "sphere": Table((
        Field("center", Vector(), unit="m", doc="Centre."),
        Field("radius", POSITIVE, unit="m", doc="Radius."),
    ), doc="A sphere (a head), as an icosphere of 1280 triangles."),
    "mesh": Table(_MESH_FILE, doc="A triangle surface read with trimesh."),
    "usd": Table((
        Field("file", String(), unit="", doc="A USD file, relative to the scene file's folder."),
        Field("prim", String(), unit="", doc="Path of a Mesh prim in it; time-sampled points make it a point cache."),
    ), doc="A USD mesh, animated by its points' time samples (a point cache, linear between samples; the "
           "roots follow their triangles) or still; the stage's metersPerUnit, upAxis and the prim's "
           "transform are applied."),
}, doc="The surface the strands are rooted on, picked by `kind`.")

GROOM_RENDER = Table((
    Field("count", Integer(1, 10_000_000), unit="", doc="Number of render strands."),
    Field("seed", Integer(0), 1, "", "Seed of their roots."),
), doc="Render strands, each following a barycentric blend of its three nearest simulated strands.")

GROOM = Table((
    Field("curves", GROOM_CURVES, None, "", "Strands read from USD (give `curves` or `generate`)."),
    Field("generate", GROOM_GENERATE, None, "", "Strands grown on the root surface."),
    Field("root", GROOM_ROOT, unit="", doc="The root surface; each strand is clamped at its root to it."),
    Field("motion", MOTION, None, "",
          "Rigid motion of the root surface (dynamics): a spin about an axis through the surface's centroid, "
          "or keyframes whose positions move the centroid and whose rotations turn the surface about it."),
    Field("elements", Integer(1, 1000), 8, "", "Elements per strand."),
    Field("material", String(name=True), None, "",
          "A name from `[materials]` (default: keratin, E = 3 GPa, nu = 0.35, 1300 kg/m^3)."),
    Field("width", POSITIVE, 80e-6, "m", "Strand diameter where the curves carry no widths, and of generated strands."),
    Field("stretch_scale", Number(0.0, 1.0, closed=True), 0.01, "-",
          "Factor on the strands' axial stiffness EA alone (relieves membrane locking; see docs/grooms.md)."),
    Field("render", GROOM_RENDER, None, "", "Render strands interpolated from the simulated ones (levels of detail)."),
), doc="A groom: many strands rooted on a surface, baked as one BasisCurves prim.",
    rules=(exactly_one("curves", "generate"),))

SCENE = Table((
    Field("scene", SCENE_TABLE, {}, "", "`[scene]`: name and gravity."),
    Field("materials", NamedTables(MATERIAL, minimum=0), {}, "", "`[materials.NAME]`: materials by name."),
    Field("rods", NamedTables(ROD, minimum=0), {}, "", "`[rods.NAME]`: rods by name (a scene needs rods or grooms)."),
    Field("grooms", NamedTables(GROOM, minimum=0), {}, "", "`[grooms.NAME]`: grooms of hair strands by name."),
    Field("constraints", ArrayOf(CONSTRAINT), [], "", "`[[constraints]]`: how the rods are held."),
    Field("loads", ArrayOf(LOAD), [], "", "`[[loads]]`: forces and moments."),
    Field("damping", DAMPING, None, "", "`[damping]`: Rayleigh damping for dynamics (default: none)."),
    Field("colliders", ArrayOf(COLLIDER), [], "", "`[[colliders]]`: obstacles the rods touch but never pass."),
    Field("contact", CONTACT, None, "", "`[contact]`: contact settings (default: contact with colliders and "
          "self-contacting rods only)."),
    Field("analysis", ANALYSIS, {}, "", "`[analysis]`: what to compute (default: static)."),
    Field("output", OUTPUT, {}, "", "`[output]`: where results go."),
), doc="A scene needs `[rods]` (with their `[materials]`) or `[grooms]`.")


# ----------------------------------------------------------------------------- documentation


def all_keys(kind=None, out: set[str] | None = None) -> set[str]:
    """Every key name, tag and tagged variant the schema knows (default: the whole scene)."""
    kind = SCENE if kind is None else kind
    out = set() if out is None else out
    if isinstance(kind, Table):
        for f in kind.fields:
            out.add(f.name)
            all_keys(f.type, out)
    elif isinstance(kind, Tagged):
        out.add(kind.tag)
        out.update(kind.variants)
        for table in kind.variants.values():
            all_keys(table, out)
    elif isinstance(kind, (NamedTables, ArrayOf)):
        all_keys(kind.item, out)
    return out


def _default_text(f: Field) -> str:
    if f.required:
        return "required"
    if f.default == []:
        return "`[]`"
    if f.default is None or isinstance(f.type, (Table, Tagged, ArrayOf)):
        return "-"
    value = f.default
    if isinstance(value, bool):
        return f"`{'true' if value else 'false'}`"
    if isinstance(value, tuple):
        return "`[" + ", ".join(f"{x:g}" for x in value) + "]`"
    if isinstance(value, float):
        return f"`{value:g}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    return f"`{value}`"


def _type_text(kind) -> str:
    if isinstance(kind, Tagged):
        return "table"
    return kind.text


def _table_md(title: str, table: Table, tag: tuple[str, str, str] | None = None) -> list[str]:
    lines = [title, ""]
    if table.doc:
        lines += [table.doc, ""]
    lines += ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
    if tag is not None:
        key, value, default = tag
        lines.append(f"| `{key}` | string | | {default} | `\"{value}\"` |")
    for f in table.fields:
        lines.append(f"| `{f.name}` | {_type_text(f.type)} | {f.unit} | {_default_text(f)} | {f.doc} |")
    for rule in table.rules:
        lines += ["", rule.doc]
    return lines + [""]


def _tagged_md(title: str, tagged: Tagged, level: str) -> list[str]:
    lines = [title, "", tagged.doc, ""]
    if tagged.default is not None:
        lines += [f"`{tagged.tag}` defaults to `\"{tagged.default}\"`.", ""]
    for name, table in tagged.variants.items():
        default = f'`"{name}"`' if name == tagged.default else "required"
        lines += _table_md(f"{level} `{tagged.tag} = \"{name}\"`", table, tag=(tagged.tag, name, default))
    return lines


def reference_markdown() -> str:
    """The key reference of docs/scene-format.md, generated from the schema."""
    lines: list[str] = []
    lines += _table_md("### The tables of a scene file", SCENE)
    lines += _table_md("### `[scene]`", SCENE_TABLE)
    lines += _table_md("### `[materials.NAME]`", MATERIAL)
    lines += _table_md("### `[rods.NAME]`", ROD)
    lines += _tagged_md("#### `section`", SECTION, "#####")
    lines += _tagged_md("#### `centerline`", CENTERLINE, "#####")
    lines += _tagged_md("### `[[constraints]]`", CONSTRAINT, "####")
    lines += _table_md("#### `values` (of a fix)", _FIX_VALUES)
    lines += _tagged_md("#### `motion` (of a pin or clamp)", MOTION, "#####")
    lines += _table_md("#### `rotate` (of a clamp)", ROTATE)
    lines += _tagged_md("### `[[loads]]`", LOAD, "####")
    lines += _table_md("### `[damping]`", DAMPING)
    lines += _tagged_md("### `[[colliders]]`", COLLIDER, "####")
    lines += _table_md("### `[contact]`", CONTACT)
    lines += _table_md("### `[grooms.NAME]`", GROOM)
    lines += _table_md("#### `curves` (of a groom)", GROOM_CURVES)
    lines += _table_md("#### `generate` (of a groom)", GROOM_GENERATE)
    lines += _tagged_md("#### `root` (of a groom)", GROOM_ROOT, "#####")
    lines += _table_md("#### `render` (of a groom)", GROOM_RENDER)
    lines += _tagged_md("### `[analysis]`", ANALYSIS, "####")
    lines += _table_md("### `[output]`", OUTPUT)
    lines += _table_md("#### `probes` (items of)", PROBE)
    lines += _table_md("#### `[output.bake]`", BAKE)
    lines += _table_md("#### `[output.log]`", LOG)
    lines += _table_md("#### `[output.render]`", RENDER)
    return "\n".join(lines).rstrip() + "\n"


BEGIN_MARK = "<!-- BEGIN KEY REFERENCE (generated from ropekit/scene/schema.py by write_reference) -->"
END_MARK = "<!-- END KEY REFERENCE -->"


def update_reference(text: str) -> str:
    """`text` with the block between the markers replaced by `reference_markdown()`."""
    if BEGIN_MARK not in text or END_MARK not in text:
        raise ValueError("no key reference markers in the text")
    head, _, rest = text.partition(BEGIN_MARK)
    _, _, tail = rest.partition(END_MARK)
    return f"{head}{BEGIN_MARK}\n\n{reference_markdown()}\n{END_MARK}{tail}"


def write_reference(path: str = "docs/scene-format.md") -> None:
    """Regenerate the key reference of a Markdown file in place."""
    with open(path, encoding="utf-8") as fh:
        text = fh.read()
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(update_reference(text))

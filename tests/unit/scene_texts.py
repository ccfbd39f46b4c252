"""The small scenes that the CLI, run-log and preview tests run, as TOML text."""

from __future__ import annotations


def swing_toml(output: str, diameter: float = 0.01, duration: float = 0.1, fps: int = 50,
               analysis: str = "") -> str:
    """A rubber rope (0.5 m, 4 elements) pinned at one end, swinging for `duration` s at `fps`;
    `analysis` adds lines to `[analysis]`, `output` is the `[output]` table's body."""
    extra = f"{analysis}\n" if analysis else ""
    return f"""\
[scene]
name = "swing"
gravity = [0, 0, -9.81]

[materials.rubber]
youngs_modulus = 20e6
poisson_ratio = 0.45
density = 1200

[rods.rope]
material = "rubber"
elements = 4
section = {{ shape = "circle", diameter = {diameter} }}
centerline = {{ kind = "line", start = [0, 0, 0], end = [0.5, 0, 0], up = [0, 1, 0] }}

[[constraints]]
kind = "pin"
rod = "rope"
at = "start"

[analysis]
kind = "dynamic"
duration = {duration}
{extra}fps = {fps}

[output]
{output}
"""


def cantilever_toml(name: str, output: str = "") -> str:
    """A steel cantilever (1 m, 4 elements) with a 10 N tip load, solved in two load steps;
    `output` is the `[output]` table's body (none when empty)."""
    tail = f"\n[output]\n{output}\n" if output else ""
    return f"""\
[scene]
name = "{name}"

[materials.steel]
youngs_modulus = 200e9
poisson_ratio = 0.3
density = 7850

[rods.beam]
material = "steel"
elements = 4
section = {{ shape = "circle", diameter = 0.01 }}
centerline = {{ kind = "line", start = [0, 0, 0], end = [1, 0, 0] }}

[[constraints]]
kind = "clamp"
rod = "beam"
at = "start"

[[loads]]
kind = "point_force"
rod = "beam"
at = "end"
force = [0, 0, -10]

[analysis]
load_steps = 2
{tail}"""

"""The demo scene behind `ropekit demo`: a rope swung by an animated, twisting handle, draped over
a sphere and coiled on the ground (ropekit/data/demo.toml, shipped with the package; a copy is
assets/scenes/demo.toml), and a quick variant of it for the test suite."""

from __future__ import annotations

import copy
import tomllib
from importlib import resources

from .scene import Scene, scene_from_dict

DEMO_OUTPUT = "out/demo"
"""Where `ropekit demo` writes, relative to the working directory."""

QUICK = {
    "analysis": {"duration": 0.5, "fps": 10},
    "output.bake": {"samples": 2, "sides": 8},
    "output.render": {"width": 160, "height": 120, "anti_aliasing": False},
}
"""What `ropekit demo --quick` changes: the first half second (the handle setting the rope
swinging), few frames, a coarse tube and small images; seconds instead of a minute."""


def demo_source():
    """The packaged demo scene file (a Traversable; a real file in a normal or editable install)."""
    return resources.files("ropekit") / "data" / "demo.toml"


def demo_scene(quick: bool = False, preview: bool = True) -> Scene:
    """The checked demo Scene; `quick`: the QUICK variant; `preview=False`: without the preview."""
    source = demo_source()
    doc = tomllib.loads(source.read_text(encoding="utf-8"))
    if quick:
        doc = copy.deepcopy(doc)
        for key, values in QUICK.items():
            table = doc
            for part in key.split("."):
                table = table.setdefault(part, {})
            table.update(values)
    if not preview:
        doc["output"]["preview"] = False
    return scene_from_dict(doc, source=str(source))

"""Key paths into scene documents: `rods.rope.elements`, `constraints[0].at`, `energy.kinetic[-1]`.

The syntax is the one error messages print (ropekit.scene.schema.format_path): table keys joined
by dots, array indices in brackets, keys that are not bare TOML keys in double quotes.
"""

from __future__ import annotations

import json
import re
from typing import Any

from ..scene.schema import KeyPath, format_path, suggest

_TOKEN = re.compile(r'\s*(?:(?P<bare>[A-Za-z0-9_-]+)|(?P<quoted>"(?:[^"\\]|\\.)*")|\[(?P<index>-?\d+)\])\s*')


def parse_key(text: str) -> KeyPath:
    """`text` as a key path (str keys, int indices); ValueError with the reason when it is not one."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError("a key path must be a non-empty string such as rods.rope.elements")
    path: list[str | int] = []
    pos, expect_key = 0, True
    while pos < len(text):
        if not expect_key and text[pos] == ".":
            pos, expect_key = pos + 1, True
            continue
        match = _TOKEN.match(text, pos)
        if match is None or (match["index"] is None and not expect_key) or (match["index"] is not None and not path):
            raise ValueError(f"{text!r} is not a key path (e.g. rods.rope.elements or constraints[0].at)")
        if match["index"] is not None:
            path.append(int(match["index"]))
        else:
            path.append(match["bare"] if match["bare"] is not None else json.loads(match["quoted"]))
            expect_key = False
        pos = match.end()
    if expect_key:
        raise ValueError(f"{text!r} ends in a dot")
    return tuple(path)


def locate(doc: Any, path: KeyPath, *, create: bool = False) -> Any:
    """The value at `path` in `doc`. With `create`, the last key of a table may be missing (it is
    about to be set); every step before it must exist. KeyError with a readable reason otherwise."""
    node = doc
    for depth, part in enumerate(path):
        last = depth == len(path) - 1
        where = format_path(path[:depth]) or "the document"
        if isinstance(part, int):
            if not isinstance(node, list):
                raise KeyError(f"{where} is not an array, so it has no [{part}]")
            if not -len(node) <= part < len(node):
                raise KeyError(f"{where} has {len(node)} entries, so it has no [{part}]")
            node = node[part]
        else:
            if not isinstance(node, dict):
                raise KeyError(f"{where} is not a table, so it has no key {part!r}")
            if part not in node:
                if create and last:
                    return None
                raise KeyError(f"{where} has no key {part!r}{suggest(part, node)}")
            node = node[part]
    return node


def assign(doc: dict, path: KeyPath, value: Any) -> None:
    """Set the value at `path` in `doc` (in place); the parent must exist (see locate)."""
    parent = locate(doc, path[:-1])
    key = path[-1]
    if isinstance(key, int):
        if not isinstance(parent, list):
            raise KeyError(f"{format_path(path[:-1])} is not an array")
        locate(doc, path)  # range check
    elif not isinstance(parent, dict):
        raise KeyError(f"{format_path(path[:-1]) or 'the document'} is not a table")
    parent[key] = value

"""A package's public names, imported from their modules on first use (PEP 562).

The command line starts without numba and scipy (half a second of imports) until a command needs
them, and `ropekit batch` starts its workers' fork server before the main process loads the
solvers, so that the two load side by side.
"""

from __future__ import annotations

from importlib import import_module
from typing import Callable


def exports(package: str, modules: dict[str, list[str]]) -> tuple[Callable[[str], object], Callable[[], list[str]],
                                                                   list[str]]:
    """`__getattr__`, `__dir__` and `__all__` for `package`, whose public names are listed under
    the submodule (relative, e.g. ".solvers.static") that defines them. An imported name is
    cached in the package's namespace, so later lookups are plain attribute reads."""
    namespace = import_module(package).__dict__
    names = {name: module for module, listed in modules.items() for name in listed}

    def __getattr__(name: str) -> object:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(import_module(module, package), name)
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted(set(namespace) | set(names))

    return __getattr__, __dir__, sorted(names)

"""Package namespaces whose names are imported from their modules at first use (PEP 562).

A package that re-exports heavy modules (torch, the simulator) through its ``__init__`` makes every
import of it heavy, down to a command that only has to say a setting is wrong. With
``__getattr__, __dir__ = lazy_attributes(__name__, {"Name": "module", ...})`` the names stay where
users find them and cost nothing until used; :func:`lazy_callable` does the same for a registered
``"package.module:name"`` factory.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable


def lazy_attributes(package: str, homes: dict[str, str]) -> tuple[Callable[[str], object], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for ``package``: ``homes`` maps each public name to its submodule."""

    def __getattr__(name: str) -> object:
        if name in homes:
            return getattr(importlib.import_module(f"{package}.{homes[name]}"), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__() -> list[str]:
        return sorted(homes)

    return __getattr__, __dir__


def lazy_callable(ref: Callable | str) -> Callable:
    """``ref`` itself, or for a ``"package.module:name"`` string a function that imports ``name`` at its first
    call and calls it: a task package registers its tasks without importing torch or the simulator, so
    listing tasks and a typo on the command line are answered before the heavy imports."""
    if callable(ref):
        return ref
    module, sep, attr = str(ref).partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"{ref!r}: expected a callable or 'package.module:name'")

    def resolved(*args, **kwargs):
        return getattr(importlib.import_module(module), attr)(*args, **kwargs)

    resolved.__qualname__ = resolved.__name__ = attr
    resolved.__module__ = module
    return resolved

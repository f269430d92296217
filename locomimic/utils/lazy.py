"""Package namespaces whose names are imported from their modules at first use (PEP 562).

A package that re-exports heavy modules (torch, the simulator) through its ``__init__`` makes every
import of it heavy, down to a command that only has to say a setting is wrong. With
``__getattr__, __dir__ = lazy_attributes(__name__, {"Name": "module", ...})`` the names stay where
users find them and cost nothing until used.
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

"""A stage package's public face: the names other stages may import from it, loaded on
first use (``from gmpctl.prior import load_prior`` imports ``gmpctl.prior.stage`` then,
not when the package is imported), so a light command never pays for a heavy stage.

A stage's ``__init__.py`` declares ``__all__`` and ``__getattr__ = face(__name__, {...})``
mapping each public name to the module that defines it; ``tests/test_architecture.py``
checks that other stages import that stage through its face only.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def face(package: str, names: Mapping[str, str]) -> Callable[[str], Any]:
    """The module ``__getattr__`` of ``package``: ``names`` maps each public name to the
    submodule (relative, e.g. ``"stage"``) that defines it."""

    def __getattr__(name: str) -> Any:
        if name not in names:
            raise AttributeError(f"module {package!r} has no public name {name!r}")
        return getattr(importlib.import_module(f"{package}.{names[name]}"), name)

    return __getattr__

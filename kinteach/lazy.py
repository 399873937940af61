"""A package's names imported from their modules on first use (a module ``__getattr__``, PEP
562): importing the package, or one of its modules, does not import the others and what they
need (docs/DEVELOPING.md, start-up). Each package lists its names under ``TYPE_CHECKING`` too,
for the type checker."""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # typing's own constant, without importing typing at start-up

if TYPE_CHECKING:
    from collections.abc import Callable, Mapping


def lazy_getattr(package: str, module_of: Mapping[str, str]) -> Callable[[str], object]:
    """The ``__getattr__`` of ``package``: ``module_of`` maps each lazy name to the module
    (absolute name) that defines it; any other name raises AttributeError, as Python's own."""

    def module_getattr(name: str) -> object:
        module = module_of.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(module), name)

    return module_getattr

"""aifgraph: active-inference agents that learn the structure of their world, on a growable factor-graph engine.

The subpackages are :mod:`aifgraph.factorgraph` (the engine), :mod:`aifgraph.models` (POMDP, the navigation
agent, CSCG), :mod:`aifgraph.planners`, :mod:`aifgraph.envs` and :mod:`aifgraph.experiments`; in the repository
they are the top-level folders of the same names, mapped into this package by ``pyproject.toml``. They and
:class:`Agent` (:class:`aifgraph.models.pomdp.Agent`) are imported on first access, so ``import aifgraph`` is
cheap.
"""

import importlib
import os

__all__ = ["Agent", "envs", "experiments", "factorgraph", "models", "planners"]

_SUBPACKAGES = ("envs", "experiments", "factorgraph", "models", "planners")

# Run from a source checkout that is not installed (or with the checkout's root ahead of the installed package
# on sys.path), this file is the checkout's ``aifgraph/__init__.py`` and the subpackages are its siblings.
_root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if not os.path.isdir(os.path.join(os.path.dirname(os.path.abspath(__file__)), "models")) and all(
        os.path.isfile(os.path.join(_root, name, "__init__.py")) for name in _SUBPACKAGES):
    __path__.append(_root)  # noqa: F821 (a package's __path__)
del _root


def __getattr__(name):
    if name in _SUBPACKAGES:
        return importlib.import_module(f"{__name__}.{name}")
    if name == "Agent":
        from aifgraph.models.pomdp import Agent

        return Agent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))

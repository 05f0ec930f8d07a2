"""MkDocs hook: the library's folders laid out as the installed ``aifgraph`` package, for mkdocstrings.

In the repository the subpackages are top-level folders (``factorgraph/``, ``models/``, ...) that
``pyproject.toml`` maps into ``aifgraph`` (``[tool.setuptools.package-dir]``); griffe, which reads the
sources without importing them, finds a package only where its folders nest. Before the build this hook
makes ``build/docs-namespace/aifgraph/``: ``aifgraph/__init__.py`` and one symbolic link per mapped
subpackage, so that ``::: aifgraph.factorgraph`` resolves to the sources themselves (``mkdocs.yml`` gives
mkdocstrings that folder as its ``paths``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

try:
    import tomllib
except ImportError:  # Python 3.10 (the docs extra installs tomli there)
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
TREE = ROOT / "build" / "docs-namespace"
PACKAGE = "aifgraph"


def package_dirs() -> dict[str, Path]:
    """``{subpackage name: folder}`` of the top-level subpackages ``pyproject.toml`` maps into the package."""
    with open(ROOT / "pyproject.toml", "rb") as file:
        mapping = tomllib.load(file)["tool"]["setuptools"]["package-dir"]
    prefix = PACKAGE + "."
    return {name[len(prefix):]: ROOT / folder for name, folder in mapping.items()
            if name.startswith(prefix) and "." not in name[len(prefix):]}


def build_tree() -> Path:
    """(Re)make :data:`TREE` and return it."""
    shutil.rmtree(TREE, ignore_errors=True)
    package = TREE / PACKAGE
    package.mkdir(parents=True)
    (package / "__init__.py").symlink_to(ROOT / PACKAGE / "__init__.py")
    for name, folder in package_dirs().items():
        (package / name).symlink_to(folder, target_is_directory=True)
    return TREE


def on_startup(command, dirty) -> None:  # noqa: ARG001 (MkDocs's hook signature)
    build_tree()

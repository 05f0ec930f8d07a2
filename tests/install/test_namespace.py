"""One namespace: everything is imported as ``aifgraph.<package>``, and the install lists every subpackage."""

import pathlib
import re
import subprocess
import sys

import pytest

import aifgraph

ROOT = pathlib.Path(__file__).resolve().parents[2]
PACKAGES = ("envs", "experiments", "factorgraph", "models", "planners")
OLD_IMPORT = re.compile(rf"^\s*(from|import)\s+({'|'.join(PACKAGES)})\b", re.M)


def test_the_subpackages_and_agent_are_attributes_of_aifgraph():
    from aifgraph.models.pomdp import Agent

    assert aifgraph.Agent is Agent
    for name in PACKAGES:
        assert getattr(aifgraph, name).__name__ == f"aifgraph.{name}"
    with pytest.raises(AttributeError):
        aifgraph.no_such_thing


def test_importing_aifgraph_alone_imports_no_subpackage():
    code = "import sys, aifgraph; print(sorted(m for m in sys.modules if m.startswith('aifgraph.')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    assert out.stdout.strip() == "[]"


def test_no_file_imports_the_old_top_level_names():
    offenders = [f"{path.relative_to(ROOT)}:{text[:match.start()].count(chr(10)) + 1}"
                 for folder in (*PACKAGES, "aifgraph", "tests", "benchmarks", "examples")
                 for path in sorted((ROOT / folder).rglob("*.py"))
                 for text in [path.read_text()] for match in OLD_IMPORT.finditer(text)]
    assert offenders == []


def test_pyproject_lists_every_subpackage():
    tomllib = pytest.importorskip("tomllib")
    setuptools = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    found = {"aifgraph"} | {
        "aifgraph." + ".".join(init.parent.relative_to(ROOT).parts)
        for name in PACKAGES for init in (ROOT / name).rglob("__init__.py")}
    assert set(setuptools["packages"]) == found
    assert setuptools["package-dir"] == {"aifgraph": "aifgraph", **{f"aifgraph.{name}": name for name in PACKAGES}}

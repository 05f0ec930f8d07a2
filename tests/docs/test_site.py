"""The documentation site: its navigation, and (slow) that ``mkdocs build --strict`` passes with an API page
per subpackage that griffe resolved (``.ci/run`` builds it too)."""

from __future__ import annotations

import importlib.util
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"


def nav_pages() -> list[str]:
    """The pages ``mkdocs.yml``'s ``nav`` names (paths relative to ``docs/``)."""
    text = (ROOT / "mkdocs.yml").read_text()
    nav = text.split("\nnav:\n", 1)[1]
    return re.findall(r":\s+(\S+\.md)\s*$", nav, flags=re.M)


def test_every_page_of_the_nav_exists_and_every_written_page_is_in_it():
    listed = nav_pages()
    assert len(listed) == len(set(listed))
    assert [page for page in listed if not (DOCS / page).is_file()] == []
    written = {str(p.relative_to(DOCS)) for p in DOCS.rglob("*.md") if "results" not in p.relative_to(DOCS).parts}
    assert written - set(listed) == set()


def test_the_api_reference_has_a_page_per_subpackage():
    import aifgraph

    listed = " ".join((DOCS / page).read_text() for page in nav_pages() if page.startswith("api/"))
    for name in aifgraph._SUBPACKAGES:
        assert f"::: aifgraph.{name}" in listed


@pytest.mark.slow
@pytest.mark.skipif(importlib.util.find_spec("mkdocs") is None, reason="the docs extra is not installed")
def test_the_site_builds_with_warnings_as_errors(tmp_path):
    site = tmp_path / "site"
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(site)], cwd=ROOT,
                          capture_output=True, text=True, env={**os.environ, "NO_MKDOCS_2_WARNING": "1"})
    assert done.returncode == 0, done.stderr[-3000:]
    factorgraph = (site / "api" / "factorgraph" / "index.html").read_text()
    assert 'id="aifgraph.factorgraph.FactorGraph"' in factorgraph  # griffe found the package's members
    assert 'id="aifgraph.models.pomdp.Agent"' in (site / "api" / "pomdp" / "index.html").read_text()

"""A run's fingerprint covers the package's source code, so that in a development checkout (where the version
does not change with the code) a resume reruns the runs made by other code."""

import importlib.util
import os
from pathlib import Path

from aifgraph.experiments import agents
from aifgraph.factorgraph import sparse
from aifgraph.models.navigation import agent as navigation_agent
from aifgraph.experiments.sweep import RunSpec


def tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def test_the_source_hash_changes_with_the_code_and_only_with_it(tmp_path):
    folder = tree(tmp_path / "pkg", {"a.py": "x = 1\n", "sub/b.py": "y = 2\n", "notes.txt": "n"})
    before = agents.hash_sources({"pkg": folder})
    (folder / "notes.txt").write_text("other notes")  # not source
    os.utime(folder / "a.py", (0, 0))  # touched, same content
    assert agents.hash_sources({"pkg": folder}) == before
    (folder / "sub/b.py").write_text("y = 3\n")
    edited = agents.hash_sources({"pkg": folder})
    assert edited != before
    (folder / "sub/c.py").write_text("")
    assert agents.hash_sources({"pkg": folder}) not in (before, edited)


def test_a_file_moved_to_another_place_is_other_code(tmp_path):
    one = agents.hash_sources({"pkg": tree(tmp_path / "one", {"a.py": "x = 1\n"})})
    two = agents.hash_sources({"pkg": tree(tmp_path / "two", {"b.py": "x = 1\n"})})
    assert one != two


def test_the_source_hash_covers_this_packages_modules():
    folders = [Path(f) for name in agents.SOURCE_PACKAGES
               for f in importlib.util.find_spec(name).submodule_search_locations]
    for module in (agents, navigation_agent, sparse):
        assert any(Path(module.__file__).resolve().is_relative_to(f.resolve()) for f in folders), module
    assert not any((f / "tests").is_dir() for f in folders)  # the repository root is not hashed


def test_a_runs_fingerprint_changes_when_the_source_does(monkeypatch):
    spec = RunSpec("grid_3x3", "ours", 0, 400, (("inference", "fixed-point"),))
    assert agents.fingerprint(spec) == agents.fingerprint(spec)
    before = agents.fingerprint(spec)
    monkeypatch.setattr(agents, "source_hash", lambda: "0123456789abcdef")
    assert agents.fingerprint(spec) != before

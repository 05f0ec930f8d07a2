"""Every Python snippet of the README and of the documentation site's pages runs as printed, and the README's
snippets do what their prose says.

A snippet is a fenced ``python`` block; it runs in a fresh namespace, from the repository's root (the
README's paths are relative to it), with its output captured. A block that raises fails its test. The
README's sections also have their claims checked below, on the names their snippet leaves behind
(:data:`CLAIMS`); every README section with a snippet must have an entry there. The quick start's ``bash``
blocks are run by ``.ci/run`` and ``tests/experiments/test_cli.py``, not here.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
GENERATED = DOCS / "results"
"""Pages written by the sweeps, not by hand: not searched for snippets."""
FENCE = re.compile(r"^```python\n(.*?)^```", flags=re.S | re.M)


def snippets(path: Path) -> list[tuple[str, str]]:
    """``[(the heading above it, code)]`` for every ``python`` block of the Markdown file ``path``."""
    text = path.read_text()
    found = []
    for match in FENCE.finditer(text):
        headings = re.findall(r"^#+ (.+)$", text[:match.start()], flags=re.M)
        found.append((headings[-1] if headings else "", match.group(1)))
    return found


def pages() -> list[Path]:
    return [README] + sorted(p for p in DOCS.rglob("*.md") if GENERATED not in p.parents)


def run(code: str, source: Path) -> dict:
    """Execute ``code`` as a script from the repository's root; return its namespace."""
    if "pymdp" in code:
        pytest.importorskip("pymdp")
    namespace: dict = {"__name__": "__snippet__"}
    here = os.getcwd()
    os.chdir(ROOT)
    try:
        with contextlib.redirect_stdout(io.StringIO()):
            exec(compile(code, str(source), "exec"), namespace)
    finally:
        os.chdir(here)
    return namespace


def _composing(ns: dict) -> None:
    from aifgraph.models.pomdp import Agent

    assert ns["cell"] == 2  # the preferred right cell
    fresh = Agent(ns["model"], policy_len=2)  # the ported agent (pymdp JAX's keywords) scores as an Agent
    fresh.step([0])
    np.testing.assert_array_equal(ns["ported"].q_pi, fresh.q_pi)


def _planners(ns: dict) -> None:
    actions = ns["actions"]
    assert actions["policy set"] == actions["tree search"] == actions["max-product"] == 2  # towards cell 4
    assert ns["walked"] == [2, 2, 2, 2]  # "right, right, right, right"


def _pymdp(ns: dict) -> None:
    steps = ns["steps"]
    assert len(steps) == 5
    for ours, theirs, gap in steps:
        assert ours == theirs
        assert gap < 1e-12
    assert len({tuple(ours) for ours, _, _ in steps}) > 1  # not a comparison of one repeated action


def _engine(ns: dict) -> None:
    s1 = ns["s1"]
    np.testing.assert_allclose(ns["exact"].marginal(s1), ns["loopy"].marginal(s1), atol=1e-10)  # a tree
    assert np.isclose(ns["grown"].log_z, ns["exact"].log_z) and s1.num_states == 4
    alarm = ns["alarm"]
    # the prose quotes these two numbers
    assert round(alarm.infer("exact").log_z, 4) == -2.6418
    assert round(alarm.infer("bp").log_z, 4) == -2.7038


def _cscg(ns: dict) -> None:
    model, walk = ns["model"], ns["walk"]
    assert model.bits_per_step(walk.x, walk.a) < 0.05 < 1.9 < ns["history"][0]  # from ~2 bits (4 colours)
    assert sum(ns["places"]) >= 40  # "the clones become places": most clones stand for one cell of 48
    path = ns["path"]
    assert model.observation_of(path.states[-1:])[0] == 3 and path.states[0] == ns["clones"][-1]


def _navigation(ns: dict) -> None:
    trace, world = ns["trace"], ns["world"]
    assert trace.success and trace.steps_structure <= 1.2 * ns["oracle"](world, (0, 0)).value
    assert ns["model"].num_states == ns["agent"].model.num_states
    assert ns["goal"].summary["success"]


def _minigrid(ns: dict) -> None:
    ours, frontier = ns["ours"].summary, ns["frontier"].summary
    assert ours["coverage"] == 1.0 and ours["map_correct"] and ours["places"] == ours["rooms"] == 6
    assert ours["steps_coverage"] < frontier["steps_coverage"]  # on this seed, as the section's run shows


CLAIMS = {
    "Composing a POMDP": _composing,
    "Swapping planners": _planners,
    "Cross-checking against pymdp": _pymdp,
    "The engine alone": _engine,
    "The CSCG": _cscg,
    "The navigation agent": _navigation,
    "Real MiniGrid worlds, cell by cell": _minigrid,
}
"""README section -> the check of what its snippet claims."""

BLOCKS = [(page, heading, code) for page in pages() for heading, code in snippets(page)]


def test_the_readme_has_a_snippet_for_each_use():
    headings = [heading for heading, _ in snippets(README)]
    assert sorted(headings) == sorted(CLAIMS), "each README section with a python block needs a CLAIMS entry"


@pytest.mark.parametrize("page, heading, code", BLOCKS,
                         ids=[f"{p.relative_to(ROOT)}:{h}" for p, h, _ in BLOCKS])
def test_the_snippet_runs(page, heading, code):
    namespace = run(code, page)
    if page == README:
        CLAIMS[heading](namespace)


def test_a_broken_snippet_fails():
    # The runner reports what a snippet raises (the test above cannot pass on a snippet that breaks).
    with pytest.raises(ZeroDivisionError):
        run("x = 1 / 0\n", README)
    assert run("x = 2\n", README)["x"] == 2


def test_the_planners_tutorial_plans_two_factors_with_max_product():
    # The page once said the max-product planner refuses two factors; it plans over their joint states.
    page = DOCS / "tutorials" / "planners.md"
    code = dict(snippets(page))["A model of several factors, as it is"]
    ns = run(code, page)
    sizes = ns["view"].factor_sizes
    assert ns["path"].states.tolist() == [np.ravel_multi_index(s, sizes) for s in ((0, 0), (1, 1), (2, 1))]

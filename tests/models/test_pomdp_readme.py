"""The README's "Composing a POMDP" snippet runs as printed, and does what its comments say."""

import contextlib
import io
import pathlib
import re

import numpy as np

from aifgraph.models.pomdp import Agent

README = pathlib.Path(__file__).resolve().parents[2] / "README.md"


def snippet(section: str) -> str:
    text = README.read_text()
    body = text.split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```python\n(.*?)```", body, flags=re.S)
    assert len(blocks) == 1, f"expected one python block under '## {section}', found {len(blocks)}"
    return blocks[0]


def test_the_composing_a_pomdp_snippet_reaches_the_preferred_cell():
    namespace: dict = {}
    with contextlib.redirect_stdout(io.StringIO()):
        exec(compile(snippet("Composing a POMDP"), str(README), "exec"), namespace)
    assert namespace["cell"] == 2  # the preferred right cell
    # the ported agent (pymdp JAX's keywords) scores as an Agent of the same POMDP
    fresh = Agent(namespace["model"], policy_len=2)
    fresh.step([0])
    np.testing.assert_array_equal(namespace["ported"].q_pi, fresh.q_pi)

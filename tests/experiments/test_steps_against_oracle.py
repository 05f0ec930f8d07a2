"""The README's headline: ``IMPROVED`` learns each paper world's structure within 1.2x of the oracle (the
fewest moves that visit every room from the same start), on the mean over the seeded starts of ``aifgraph
reproduce``; ``PAPER`` does not, on the 4x4 worlds (so the bound separates the two agents)."""

import numpy as np
import pytest

from aifgraph.experiments.agents import load_world, run
from aifgraph.experiments.summary import PAPER_WORLDS

SEEDS = range(10)


def mean_ratio(agent: str, world: str) -> float:
    steps, oracle = [], []
    for seed in SEEDS:
        outcome = run(load_world(world), agent, seed=seed)
        assert outcome.summary["success"], f"{agent} failed on {world}, seed {seed}"
        steps.append(outcome.summary["steps_structure"])
        oracle.append(outcome.summary["oracle"])
    return float(np.mean(steps) / np.mean(oracle))


@pytest.mark.parametrize("world", PAPER_WORLDS)
def test_improved_learns_the_structure_within_1_2_times_the_oracle(world):
    assert mean_ratio("ours", world) <= 1.2


def test_the_bound_is_not_met_by_the_papers_agent_on_the_4x4_world():
    assert mean_ratio("ours_paper", "grid_4x4") > 1.2

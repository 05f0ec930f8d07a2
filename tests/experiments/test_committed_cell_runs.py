"""The committed MiniGrid sweep (docs/results/minigrid/runs.jsonl) still comes out of today's code, step for
step: one seed of every world for the agents with a map of cells and places and for the frontier."""

import json
from pathlib import Path

import pytest

from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_episode import run_cell_episode

RUNS = Path(__file__).resolve().parents[2] / "docs" / "results" / "minigrid" / "runs.jsonl"
_RECORDS = [json.loads(line) for line in RUNS.read_text().splitlines() if line.strip()]
REPLAYED = [r for r in _RECORDS if r["seed"] == 0 and r["agent"] in ("hierarchical", "motion_places", "frontier")]


def test_every_world_is_replayed():
    assert len({r["env"] for r in REPLAYED}) == 9 and len(REPLAYED) == 27


@pytest.mark.parametrize("record", REPLAYED, ids=lambda r: r["key"])
def test_a_committed_run_comes_out_the_same(record):
    episode = run_cell_episode(make_task(record["env"]), record["agent"], record["seed"])
    steps, values = episode.coverage_curve()
    summary = episode.summary
    assert (steps, summary["steps_coverage"], summary["steps_run"]) == (
        record["coverage_steps"], record["steps_coverage"], record["steps_run"])
    assert values == pytest.approx(record["coverage_values"])
    assert (summary["map_correct"], summary["rooms_mapped_twice"], summary["pose_conflicts"]) == (
        record["map_correct"], record["rooms_mapped_twice"], record["pose_conflicts"])

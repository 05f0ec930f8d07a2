"""The sweep's table: mean and std over successful runs, failures, the oracle over distinct starts."""

import csv

import pytest

from aifgraph.experiments.agents import AgentOptions, label
from aifgraph.experiments.summary import (CLEAN_NOTE, PUBLISHED_COUNTERPART, PUBLISHED_STRUCTURE, markdown_table,
                                          oracle_by_world, published_markdown, summarise, write_csv)


def record(agent, seed, structure, discovery, oracle=8, world="w"):
    return {"world": world, "label": agent, "agent": agent, "seed": seed, "success": structure is not None,
            "steps_structure": structure, "steps_discovery": discovery, "oracle": oracle}


RUNS = [
    record("a", 0, 10, 8), record("a", 1, 20, 9), record("a", 2, None, 12),  # one failure
    record("b", 0, 30, None, oracle=8), record("b", 1, 50, 40, oracle=9),
]


def cell(agent):
    return next(c for c in summarise(RUNS, label="label") if c.agent == agent)


def test_the_structure_mean_and_std_are_over_the_successful_runs():
    a = cell("a")
    assert (a.runs, a.failures) == (3, 1)
    assert a.structure_mean == 15.0 and a.structure_std == 5.0  # population std of 10, 20


def test_the_discovery_mean_is_over_the_runs_that_visited_every_room():
    assert cell("a").discovery_mean == pytest.approx((8 + 9 + 12) / 3)
    assert cell("b").discovery_mean == 40.0 and cell("b").discovery_std == 0.0


def test_an_agent_with_only_failures_has_no_mean():
    only = summarise([record("c", 0, None, None)], label="label")[0]
    assert only.failures == 1 and only.structure_mean is None and only.discovery_mean is None


def test_the_oracle_is_over_distinct_starts_not_over_runs():
    oracle = oracle_by_world(RUNS)["w"]
    assert oracle.starts == 3  # seeds 0, 1, 2; seed 0 and 1 seen by both agents count once
    assert oracle.mean == pytest.approx((8 + 9 + 8) / 3)


def test_the_markdown_table_notes_failures_and_has_the_oracle_row():
    text = markdown_table(summarise(RUNS, label="label"), oracle_by_world(RUNS))
    assert "| a | 15.0 ± 5.0 (1/3 failed) |" in text
    assert text.count("| oracle (same starts) |") == 2  # one per table


def test_the_csv_has_one_row_per_cell_and_an_oracle_row_per_world(tmp_path):
    path = tmp_path / "summary.csv"
    write_csv(summarise(RUNS, label="label"), path, oracle_by_world(RUNS))
    rows = list(csv.DictReader(path.open()))
    assert [r["agent"] for r in rows] == ["a", "b", "oracle"]
    assert float(rows[2]["structure_mean"]) == pytest.approx(25 / 3)


def scored(agent, seed, structure, clean):
    """A record of a run that scored its map: ``clean`` is its ``success_clean``."""
    return {**record(agent, seed, structure, structure), "clean_map": clean, "success_clean": clean}


NOISY = [scored("n", 0, 20, True), scored("n", 1, 30, False), scored("n", 2, None, False), record("c", 0, 40, 30)]
"""Three runs of ``n`` that scored their maps: one learnt with a clean map, one learnt with a map that is not
clean (rooms mapped twice), one failed; one run of ``c`` that did not score its map (a CSCG baseline)."""


def test_the_clean_count_is_of_the_runs_that_learned_the_structure_with_a_clean_map():
    cells = {c.agent: c for c in summarise(NOISY, label="label")}
    assert (cells["n"].runs, cells["n"].failures, cells["n"].clean_successes) == (3, 1, 1)
    assert cells["n"].structure_mean == 25.0  # the paper's criterion: both runs that learned it
    assert cells["c"].clean_successes is None


def test_the_markdown_table_shows_the_clean_count_beside_the_papers_success_and_says_what_it_is():
    text = markdown_table(summarise(NOISY, label="label"), oracle_by_world(NOISY))
    assert "| n | 25.0 ± 5.0 (1/3 failed; 1/3 clean) |" in text
    assert "| c | 40.0 ± 0.0 |" in text
    assert text.count(CLEAN_NOTE) == 1


def test_runs_without_the_clean_criterion_leave_the_table_as_the_papers():
    text = markdown_table(summarise(RUNS, label="label"), oracle_by_world(RUNS))
    assert "clean" not in text


def test_the_csv_has_the_clean_count(tmp_path):
    path = tmp_path / "summary.csv"
    write_csv(summarise(NOISY, label="label"), path, oracle_by_world(NOISY))
    rows = {r["agent"]: r for r in csv.DictReader(path.open())}
    assert rows["n"]["clean_successes"] == "1" and rows["c"]["clean_successes"] == ""


def test_every_published_row_names_a_row_our_sweep_produces():
    ours = {label(agent, AgentOptions(inference=mode)) for agent in ("ours", "ours_paper")
            for mode in ("fixed-point", "mmp")}
    ours |= {"cscg", "cscg_random", "cscg_pose_ob", "cscg_pose_ob_random"}
    assert set(PUBLISHED_COUNTERPART.values()) <= ours
    assert set(PUBLISHED_STRUCTURE) <= set(PUBLISHED_COUNTERPART)


def test_the_published_tables_hold_the_papers_numbers():
    text = published_markdown()
    assert "| ours, fixed-point (ours_paper (fixed-point)) | 16.8 | 20.7 | 35.5 | 45.9 | 13.2 | 14.6 | 19.8 |" in text

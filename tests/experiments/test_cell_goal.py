"""Goal mode at cell level: the shortest path by hand, goals reached on what was learnt, the command line."""

import json

import pytest

from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_goal import parse_goal, run_cell_goal, shortest_moves
from aifgraph.experiments.cli import main
from aifgraph.experiments.hierarchical import HierarchicalAgent


def test_the_shortest_path_by_hand(grid_of):
    grid = grid_of(["#####",
                    "#...#",
                    "#...#",
                    "#..g#",
                    "#####"])
    # from (1, 1) facing east: forward, forward, right, forward, forward onto the goal
    assert shortest_moves(grid, (1, 1, 0), parse_goal("goal")) == 5
    # facing west: two turns more
    assert shortest_moves(grid, (1, 1, 2), parse_goal("goal")) == 6
    door = grid_of(["#######",
                    "#..c.g#",
                    "#######"])
    # forward, toggle + forward into the doorway, forward, forward onto the goal
    assert shortest_moves(door, (1, 1, 0), parse_goal("goal")) == 5
    walled = grid_of(["#####", "#.#g#", "#####"])
    assert shortest_moves(walled, (1, 1, 0), parse_goal("goal")) is None


@pytest.mark.parametrize("spec,goal,seed,by_map", [("MiniGrid-MultiRoom-N6-v0", "goal", 1, False),
                                                   ("MiniGrid-FourRooms-v0", "goal", 3, False),
                                                   ("grid_3x3@5", "khaki", 0, False),
                                                   ("grid_donut@5", "purple", 5, True),
                                                   ("grid_donut@5", "khaki", 13, False),
                                                   ("grid_donut@5", "purple", 7, True)])
def test_a_goal_is_reached_on_what_was_learnt_by_about_the_shortest_path(spec, goal, seed, by_map):
    """By the motion level, or (where exploration ended in a place the cognitive map took in) by the
    cognitive map in goal mode."""
    summary = run_cell_goal(make_task(spec), goal, seed)
    assert summary["reached"] and summary["map_correct"]
    assert summary["ratio"] <= 1.1
    assert summary["by_cognitive_map"] == by_map


def test_the_papers_policies_go_the_long_way_round_the_donut_where_viterbi_does_not():
    """grid_donut, seed 7, goal purple: exploration ends in a place the cognitive map took in; its goal route
    with the paper's policies (six places ahead) is 1.59x the shortest path, with the Viterbi planner the
    shortest."""
    ratios = {}
    for planner in ("viterbi", "policies"):
        summary = run_cell_goal(make_task("grid_donut@5"), "purple", 7,
                                build=lambda obs, seed, p=planner: HierarchicalAgent(obs, seed, goal_planner=p))
        assert summary["reached"] and summary["by_cognitive_map"]
        ratios[planner] = summary["ratio"]
    assert ratios["viterbi"] == 1.0 and ratios["policies"] > 1.5
    with pytest.raises(ValueError, match="goal_planner"):
        HierarchicalAgent(make_task("grid_3x3@3").env.reset(seed=0)[0], 0, goal_planner="tree")


def test_goals_are_parsed_and_bad_ones_refused():
    assert parse_goal("goal").kind == "object" and parse_goal("khaki").kind == "colour"
    assert parse_goal(3) == parse_goal("3")
    with pytest.raises(ValueError, match="unknown goal"):
        parse_goal("unicorn")
    with pytest.raises(ValueError, match="no key within reach"):
        run_cell_goal(make_task("MiniGrid-FourRooms-v0"), "key", 0)


def run_cli(*argv) -> int:
    try:
        return main([str(a) for a in argv])
    except SystemExit as exit_:
        return exit_.code


def test_the_goal_command_at_cell_level(capsys, tmp_path):
    assert run_cli("goal", "--env", "MiniGrid-FourRooms-v0", "--goal", "goal", "--seed", "3", "--out", tmp_path) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["reached"] and summary["steps"] == summary["shortest"] * summary["ratio"]
    assert "reached the goal by its motion level" in capsys.readouterr().out
    assert run_cli("goal", "--env", "MiniGrid-FourRooms-v0", "--goal", "goal", "--colour-noise", "0.1",
                   "--out", tmp_path / "x") == 2
    assert "--colour-noise" in capsys.readouterr().err
    assert run_cli("goal", "--env", "MiniGrid-MultiRoom-N6-v0", "--goal", "goal", "--seed", "3", "--slip", "0.15",
                   "--out", tmp_path / "slip") == 0  # a world whose moves fail, the agent's pose a belief
    summary = json.loads((tmp_path / "slip" / "summary.json").read_text())
    assert summary["slip"] == 0.15 and summary["map_correct"] and summary["reached"]
    capsys.readouterr()
    assert run_cli("goal", "--world", "grid_3x3", "--room-size", "5", "--goal", "unicorn", "--out", tmp_path / "y") == 2
    assert "unknown goal" in capsys.readouterr().err
    assert run_cli("goal", "--world", "grid_3x3", "--room-size", "4", "--goal", "khaki", "--out", tmp_path / "z") == 2
    assert "--room-size must be odd" in capsys.readouterr().err

"""Cell-level episodes, sweeps and their command line: seeded runs identical, actions a function of the
observations alone, the files the commands write, and bad input."""

import json

import numpy as np
import pytest

from aifgraph.envs.minigrid_cells import make_task
from aifgraph.experiments.cell_episode import CELL_AGENTS, make_agent, run_cell_episode
from aifgraph.experiments.cli import main
from aifgraph.experiments.sweep import RUNS_FILE, read_runs

SUMMARY_FIELDS = {"env": str, "agent": str, "seed": int, "coverage": float, "steps_run": int, "max_steps": int,
                  "reachable_cells": int, "rooms": int, "finished": bool, "terminated": bool,
                  "cpu_ms_per_step_median": float, "cpu_seconds": float}


def run_cli(*argv) -> int:
    try:
        return main([str(a) for a in argv])
    except SystemExit as exit_:
        return exit_.code


@pytest.mark.parametrize("agent", list(CELL_AGENTS))
def test_a_seeded_run_is_reproduced_exactly(agent):
    first = run_cell_episode(make_task("MiniGrid-FourRooms-v0"), agent, 4, max_steps=300)
    again = run_cell_episode(make_task("MiniGrid-FourRooms-v0"), agent, 4, max_steps=300)
    assert first.actions == again.actions and first.poses == again.poses
    timing = {"cpu_ms_per_step_median", "cpu_seconds"}
    assert {k: v for k, v in first.summary.items() if k not in timing} == \
        {k: v for k, v in again.summary.items() if k not in timing}


@pytest.mark.parametrize("agent", list(CELL_AGENTS))
def test_the_actions_are_a_function_of_the_observations_and_the_seed(agent):
    """Replayed the observations of a run (and nothing else), a fresh agent of the same seed takes the same
    actions: it used nothing but what it saw."""
    task = make_task("MiniGrid-MultiRoom-N6-v0")
    obs, _ = task.env.reset(seed=2)
    live = make_agent(agent, obs, 2)
    observations, actions = [obs], []
    for _ in range(200):
        action = live.act()
        if action is None:
            break
        obs, *_ = task.env.step(action)
        live.observe(action, obs)
        observations.append(obs)
        actions.append(action)
    replay = make_agent(agent, observations[0], 2)
    for action, obs in zip(actions, observations[1:]):
        assert replay.act() == action
        replay.observe(action, obs)


def test_the_summary_coverage_and_curve_agree_with_the_trace():
    episode = run_cell_episode(make_task("grid_3x3@3"), "frontier", 1)
    summary = episode.summary
    assert summary["coverage"] == 1.0 and summary["steps_coverage"] == summary["steps_run"]
    assert len(episode.steps) == summary["steps_run"] + 1
    assert episode.steps[-1]["coverage"] == 1.0 and episode.steps[-1]["action"] is None
    steps, values = episode.coverage_curve()
    assert steps[0] == 0 and values[-1] == 1.0 and steps[-1] == summary["steps_coverage"]
    assert all(np.diff(values) > 0)
    assert summary["max_steps"] == 20 * summary["reachable_cells"]


def test_a_run_stops_at_its_step_limit():
    summary = run_cell_episode(make_task("grid_3x3@3"), "random", 0, max_steps=7).summary
    assert summary["steps_run"] == 7 and summary["steps_coverage"] is None and summary["coverage"] < 1


@pytest.mark.parametrize("kwargs,message", [({"agent": "ours"}, "unknown cell-level agent"),
                                            ({"seed": -1}, "seed"), ({"max_steps": 0}, "max_steps")])
def test_bad_run_arguments_are_refused(kwargs, message):
    arguments = {"agent": "frontier", "seed": 0, **kwargs}
    with pytest.raises(ValueError, match=message):
        run_cell_episode(make_task("grid_3x3@3"), arguments.pop("agent"), **arguments)


def test_explore_at_cell_level_writes_its_summary_trace_and_figures(capsys, tmp_path):
    out = tmp_path / "run"
    assert run_cli("explore", "--env", "MiniGrid-MultiRoom-N2-S4-v0", "--agent", "frontier", "--seed", "3",
                   "--out", out, "--no-progress") == 0
    summary = json.loads((out / "summary.json").read_text())
    for field, kind in SUMMARY_FIELDS.items():
        assert isinstance(summary[field], kind), field
    assert summary["env"] == "MiniGrid-MultiRoom-N2-S4-v0" and summary["coverage"] == 1.0
    assert len((out / "trace.jsonl").read_text().splitlines()) == summary["steps_run"] + 1
    assert (out / "path.png").stat().st_size > 0 and (out / "coverage.png").stat().st_size > 0
    assert "every reachable cell seen: step" in capsys.readouterr().out


def test_explore_builds_a_project_world_tile_by_tile(capsys, tmp_path):
    layout = tmp_path / "corridor.txt"
    layout.write_text("0 1 0\n")
    assert run_cli("explore", "--layout", layout, "--room-size", "3", "--agent", "novelty", "--out",
                   tmp_path / "a", "--no-figures", "--no-progress") == 0
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["env"] == "corridor@3" and summary["rooms"] == 3 and summary["reachable_cells"] == 3 * 9 + 2
    assert not (tmp_path / "a" / "path.png").exists()
    marked = tmp_path / "marked.txt"  # a byte-order mark, as some editors write, is read as at room level
    marked.write_bytes(b"\xef\xbb\xbf0 1 0\n")
    assert run_cli("explore", "--layout", marked, "--room-size", "3", "--agent", "frontier", "--out",
                   tmp_path / "b", "--no-figures", "--no-progress") == 0
    assert json.loads((tmp_path / "b" / "summary.json").read_text())["rooms"] == 3
    broken = tmp_path / "broken.txt"
    broken.write_text("0 x 0\n")
    assert run_cli("explore", "--layout", broken, "--room-size", "3", "--agent", "frontier", "--out",
                   tmp_path / "c", "--no-progress") == 2
    assert "--layout" in capsys.readouterr().err


def test_slip_at_cell_level_fails_moves_and_the_agent_weighs_them(tmp_path):
    assert run_cli("explore", "--env", "MiniGrid-MultiRoom-N6-v0", "--agent", "hierarchical", "--seed", "3",
                   "--slip", "0.15", "--out", tmp_path, "--no-figures", "--no-progress") == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["slip"] == summary["agent_slip"] == 0.15
    assert summary["coverage"] == 1.0 and summary["map_correct"] and summary["pose_conflicts"] == 0
    trace = [json.loads(line) for line in (tmp_path / "trace.jsonl").read_text().splitlines()]
    failed = sum(a["action"] == "forward" and a["pose"] == b["pose"] for a, b in zip(trace, trace[1:]))
    assert failed > 0  # some forwards into free cells failed, and the agent still mapped the world


@pytest.mark.parametrize("argv,message", [
    (["--env", "MiniGrid-FourRooms-v0"], "room-level agent"),
    (["--env", "MiniGrid-FourRooms-v0", "--agent", "frontier", "--colour-noise", "0.1"], "--colour-noise"),
    (["--env", "MiniGrid-FourRooms-v0", "--agent", "frontier", "--world", "grid_3x3"], "no --world"),
    (["--world", "grid_3x3", "--room-size", "4", "--agent", "frontier"], "odd"),
    (["--env", "minigrid", "--room-size", "5", "--world", "grid_3x3", "--agent", "frontier"], "room-level env"),
    (["--agent", "frontier"], "give --world or --layout"),
    (["--env", "MiniGrid-NoSuch-v0", "--agent", "frontier"], "unknown env"),
])
def test_bad_cell_level_arguments_are_usage_errors(capsys, tmp_path, argv, message):
    assert run_cli("explore", *argv, "--out", tmp_path / "x", "--no-progress") == 2
    assert message in capsys.readouterr().err


def test_the_sweep_runs_resumes_and_reports(capsys, tmp_path):
    out = tmp_path / "sweep"
    argv = ["sweep", "--envs", "grid_3x3@3,MiniGrid-MultiRoom-N2-S4-v0", "--agents", "frontier,random",
            "--runs", "2", "--jobs", "1", "--out", out, "--no-progress"]
    assert run_cli(*argv) == 0
    records = read_runs(out / RUNS_FILE)
    assert len(records) == 8
    assert {(r["env"], r["agent"], r["seed"]) for r in records} == {
        (e, a, s) for e in ("grid_3x3@3", "MiniGrid-MultiRoom-N2-S4-v0") for a in ("frontier", "random")
        for s in (0, 1)}
    table = (out / "summary.md").read_text()
    assert "| grid_3x3@3 | frontier | 2 | 2/2 |" in table and (out / "coverage.png").exists()
    assert all(r["load_average"] >= 0 for r in records) and "Load average (1 minute) when the runs ended" in table
    assert "| – | – |" in table  # no map of places to score for the baselines
    assert run_cli(*argv) == 2 and "--resume" in capsys.readouterr().err
    assert run_cli(*argv, "--resume") == 0
    assert len(read_runs(out / RUNS_FILE)) == 8
    assert run_cli("sweep", "--envs", "grid_3x3@4", "--out", tmp_path / "bad") == 2


def test_explore_at_cell_level_animates_a_frame_per_step_and_draws_its_places(capsys, tmp_path):
    from PIL import Image

    out = tmp_path / "anim"
    assert run_cli("explore", "--world", "grid_3x3", "--room-size", "3", "--agent", "hierarchical", "--seed", "1",
                   "--out", out, "--animate", "--fps", "8", "--no-progress") == 0
    summary = json.loads((out / "summary.json").read_text())
    with Image.open(out / "episode.gif") as gif:
        assert gif.n_frames == summary["steps_run"] + 1
    assert (out / "path.png").stat().st_size > 0
    assert run_cli("explore", "--world", "grid_3x3", "--room-size", "3", "--agent", "frontier", "--fps", "3",
                   "--out", tmp_path / "b", "--no-progress") == 2
    assert "--fps is the frame rate of --animate" in capsys.readouterr().err


def test_the_episode_figure_draws_a_node_per_place_and_a_line_per_exit():
    from matplotlib.figure import Figure

    from aifgraph.experiments.cell_scoring import places_in_world
    from aifgraph.experiments.figures.cells import draw_episode

    task = make_task("grid_3x3@3")
    episode = run_cell_episode(task, "hierarchical", 2)
    agent = episode.agent
    places = places_in_world(agent.place_map, agent.cell_map, task.truth)
    ax = Figure().add_subplot()
    draw_episode(ax, task.render(agent=False), episode.seen, episode.poses, places, agent.place_map.exits())
    nodes = [c for c in ax.collections if c.get_label() == "place"][0]
    assert len(nodes.get_offsets()) == task.truth.n_rooms == len(agent.place_map.places)
    assert len(ax.lines) == len(agent.place_map.exits()) == len(task.truth.room_edges)

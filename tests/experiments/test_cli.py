"""The ``aifgraph`` command line on tiny worlds: commands, the files they write, and bad input."""

import csv
import errno
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from aifgraph.envs import WORLD_NAMES
from aifgraph.experiments import agents, files
from aifgraph.experiments.cli import main
from aifgraph.experiments.sweep import RUNS_FILE, read_runs

SUMMARY_FIELDS = {"world": str, "agent": str, "seed": int, "start": list, "success": bool, "clean_map": bool,
                  "success_clean": bool, "oracle": int, "oracle_exact": bool, "n_states": int, "steps_run": int,
                  "cpu_seconds": float}


def run_cli(*argv) -> int:
    """The exit code of ``aifgraph argv`` run in this process (its output is in ``capsys``)."""
    try:
        return main([str(a) for a in argv])
    except SystemExit as exit_:  # argparse's own errors and --help
        return exit_.code


@pytest.fixture
def corridor(tmp_path):
    """A 1x3 world: three rooms in a row, two of the same colour."""
    path = tmp_path / "corridor.txt"
    path.write_text("0 1 0\n")
    return path


@pytest.fixture
def square(tmp_path):
    """A 2x2 world of four colours."""
    path = tmp_path / "square.txt"
    path.write_text("0 1\n2 3\n")
    return path


def explore(capsys, layout, out, *extra):
    code = run_cli("explore", "--layout", layout, "--out", out, "--no-progress", *extra)
    return code, capsys.readouterr()


def test_worlds_lists_every_named_world(capsys):
    assert run_cli("worlds") == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines()[1:]] == list(WORLD_NAMES)


def test_explore_writes_a_summary_with_the_documented_fields(capsys, square, tmp_path):
    code, _ = explore(capsys, square, tmp_path / "out", "--no-figures", "--seed", "1")
    assert code == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    for name, kind in SUMMARY_FIELDS.items():
        assert isinstance(summary[name], kind), name
    for name in ("steps_structure", "steps_discovery"):
        assert summary[name] is None or isinstance(summary[name], int)
    assert summary["world"] == "square" and summary["agent"] == "ours" and summary["seed"] == 1


def test_noise_options_reach_the_world_and_are_recorded_and_seeded(capsys, square, tmp_path):
    runs = []
    for name in ("a", "b"):
        code, _ = explore(capsys, square, tmp_path / name, "--no-figures", "--slip", "0.2", "--colour-noise", "0.1",
                          "--max-steps", "30")
        assert code == 0
        lines = [json.loads(line) for line in (tmp_path / name / "trace.jsonl").read_text().splitlines()]
        runs.append([{k: v for k, v in line.items() if k != "step_seconds"} for line in lines])
    summary = json.loads((tmp_path / "a" / "summary.json").read_text())
    assert summary["options"] == {"slip": 0.2, "colour_noise": 0.1}
    assert summary["label"] == "ours (fixed-point, slip 0.2, colour noise 0.1)"
    assert runs[0] == runs[1]


@pytest.mark.parametrize("value", ["1", "-0.1", "x"])
def test_a_noise_that_is_not_a_probability_is_a_usage_error(capsys, square, tmp_path, value):
    assert run_cli("explore", "--layout", square, "--slip", value, "--out", tmp_path) == 2
    assert "probability" in capsys.readouterr().err


def test_a_door_change_reaches_the_world_and_is_recorded(capsys, tmp_path):
    """``--close`` shuts a door of the 3x3 world at step 30: the run goes on until the map is right again
    (``steps_relearned``), and the change is in the options and the label."""
    code = run_cli("explore", "--world", "grid_3x3", "--agent", "ours_robust", "--close", "30:1,1:1,2",
                   "--out", tmp_path, "--no-progress", "--no-figures", "--start", "0,0")
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["options"] == {"changes": [[30, "close", [[1, 1], [1, 2]]]]}
    assert summary["label"] == "ours_robust (fixed-point, close 1,1-1,2 at 30)"
    assert summary["steps_relearned"] is not None and summary["steps_run"] >= 30


@pytest.mark.parametrize("change, message", [("30:1,1:2,2", "not adjacent"), ("0:1,1:1,2", "STEP >= 1"),
                                             ("x", "STEP:ROW,COL:ROW,COL")])
def test_an_impossible_door_change_is_a_usage_error(capsys, tmp_path, change, message):
    assert run_cli("explore", "--world", "grid_3x3", "--close", change, "--out", tmp_path) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_explore_prints_the_papers_criterion_and_the_clean_map_apart(capsys, tmp_path):
    """grid_3x3_alias at slip 0.2, colour noise 0.1, seed 1 from (0, 0): ``ours`` learns the structure by the
    paper's criterion with rooms mapped twice (tests/experiments/test_episode.py has the same run)."""
    code = run_cli("explore", "--world", "grid_3x3_alias", "--slip", "0.2", "--colour-noise", "0.1", "--seed", "1",
                   "--start", "0,0", "--out", tmp_path, "--no-progress", "--no-figures")
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    assert "  structure learned (the paper's criterion): step 105" in lines
    assert "  clean map (one state per room, no false edge): no (3 rooms mapped twice, 19 false edges)" in lines
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] is True and summary["clean_map"] is False and summary["success_clean"] is False


@pytest.mark.slow
def test_explore_prints_the_readmes_example_of_a_map_learnt_by_the_papers_criterion_only(capsys, tmp_path):
    """The README's example: ``ours_robust`` on random:10x10:8:0 at slip 0.1, colour noise 0.05 (about 6 s)."""
    code = run_cli("explore", "--world", "random:10x10:8:0", "--agent", "ours_robust", "--slip", "0.1",
                   "--colour-noise", "0.05", "--max-steps", "2000", "--out", tmp_path, "--no-progress", "--no-figures")
    assert code == 0
    lines = capsys.readouterr().out.splitlines()
    assert "  structure learned (the paper's criterion): step 589" in lines
    assert "  clean map (one state per room, no false edge): no (47 rooms mapped twice, 84 false edges)" in lines
    assert json.loads((tmp_path / "summary.json").read_text())["n_states"] == 176


def test_explore_says_a_noiseless_map_is_clean(capsys, square, tmp_path):
    code, out = explore(capsys, square, tmp_path, "--no-figures", "--start", "0,0")
    assert code == 0
    assert "  clean map (one state per room, no false edge): yes" in out.out.splitlines()


def test_explore_of_our_agent_learns_the_square_no_faster_than_the_oracle(capsys, square, tmp_path):
    explore(capsys, square, tmp_path, "--no-figures", "--start", "0,0")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] and summary["start"] == [0, 0]
    assert summary["steps_structure"] >= summary["steps_discovery"] >= summary["oracle"] == 3
    assert summary["n_states"] == 4


def test_the_trace_has_one_line_per_step(capsys, corridor, tmp_path):
    explore(capsys, corridor, tmp_path, "--no-figures")
    summary = json.loads((tmp_path / "summary.json").read_text())
    rows = [json.loads(line) for line in (tmp_path / "trace.jsonl").read_text().splitlines()]
    assert [row["t"] for row in rows] == list(range(summary["steps_run"] + 1))
    assert rows[0]["pose"] == summary["start"]


def test_explore_runs_a_cscg_baseline(capsys, corridor, tmp_path):
    code, _ = explore(capsys, corridor, tmp_path, "--no-figures", "--agent", "cscg_pose_ob", "--max-steps", "30")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert code == 0 and summary["agent"] == "cscg_pose_ob" and summary["steps_run"] <= 30
    assert summary["description"].startswith("CSCG on pose symbols")


def test_explore_of_a_cscg_baseline_on_minigrid_draws_its_transitions(capsys, square, tmp_path):
    code, _ = explore(capsys, square, tmp_path, "--agent", "cscg", "--env", "minigrid", "--max-steps", "12")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert code == 0 and summary["label"] == "cscg (minigrid)"
    assert (tmp_path / "path.png").exists() and (tmp_path / "transitions.png").exists()


def test_explore_with_the_viterbi_planner_learns_the_square(capsys, square, tmp_path):
    explore(capsys, square, tmp_path, "--no-figures", "--planner", "viterbi", "--start", "0,0")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["success"] and summary["label"] == "ours (fixed-point, viterbi planner)"


def test_goal_with_the_viterbi_planner_reaches_the_goal(capsys, square, tmp_path):
    code = run_cli("goal", "--layout", square, "--goal", "3", "--planner", "viterbi", "--start", "0,0",
                   "--out", tmp_path, "--no-progress", "--no-figures")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert code == 0 and summary["success"] and summary["steps_run"] <= 4


def test_explore_on_minigrid_with_mmp_names_its_options(capsys, square, tmp_path):
    explore(capsys, square, tmp_path, "--no-figures", "--env", "minigrid", "--inference", "mmp")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["label"] == "ours (mmp, minigrid)"
    assert summary["config"]["inference"] == "mmp"


def test_explore_draws_the_four_episode_figures(capsys, square, tmp_path):
    explore(capsys, square, tmp_path)
    for name in ("path.png", "map.png", "transitions.png", "efe.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name


def test_a_saved_map_guides_a_goal_run(capsys, square, tmp_path):
    explore(capsys, square, tmp_path / "explore", "--no-figures", "--save-map", tmp_path / "map.npz")
    code = run_cli("goal", "--layout", square, "--goal", "3", "--map", tmp_path / "map.npz", "--start", "0,0",
                      "--out", tmp_path / "goal", "--no-progress", "--no-figures")
    summary = json.loads((tmp_path / "goal" / "summary.json").read_text())
    assert code == 0 and summary["from_map"] and summary["goal"] == 3
    assert summary["success"] and summary["shortest"] == 2


@pytest.mark.parametrize("agent", list(agents.OURS_CONFIGS))
def test_goal_runs_the_agent_named_by_agent(capsys, square, tmp_path, agent):
    code = run_cli("goal", "--layout", square, "--goal", "3", "--agent", agent, "--start", "0,0", "--max-steps", "30",
                   "--out", tmp_path, "--no-progress", "--no-figures")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert code == 0 and summary["agent"] == agent and summary["label"].startswith(f"{agent} (fixed-point")
    assert f", {agent}, goal" in capsys.readouterr().out
    assert summary["success"] and summary["steps_lost"] == 0  # from scratch the agent knows its pose


def test_goal_refuses_an_agent_that_cannot_use_the_map(capsys, square, tmp_path):
    """ours_robust tracks the pose over a window and needs one state per pose: a map of the paper's agent,
    whose poses are learnt, is refused before any episode runs."""
    explore(capsys, square, tmp_path / "explore", "--no-figures", "--agent", "ours_paper", "--save-map",
            tmp_path / "map.npz")
    code = run_cli("goal", "--layout", square, "--goal", "3", "--agent", "ours_robust", "--map", tmp_path / "map.npz",
                   "--out", tmp_path / "goal", "--no-progress", "--no-figures")
    err = capsys.readouterr().err
    assert code == 2 and "--agent ours_robust --map" in err and "cannot use a map made with" in err
    assert "certain_pose=False" in err and not (tmp_path / "goal" / "summary.json").exists()


def test_goal_runs_the_papers_agent_unless_told_otherwise(capsys, square, tmp_path):
    run_cli("goal", "--layout", square, "--goal", "3", "--start", "0,0", "--max-steps", "30", "--out", tmp_path,
            "--no-progress", "--no-figures")
    assert json.loads((tmp_path / "summary.json").read_text())["agent"] == "ours_paper"


def test_goal_from_a_map_of_an_aliased_world_settles_with_ours_not_with_the_papers_agent(capsys, tmp_path):
    """The issue's case: grid_3x3_alias from a map, seed 1 starts in (1, 1), a red room with two red
    neighbours. The paper's agent re-localises and then walks between red rooms; ours stays at once."""
    assert run_cli("explore", "--world", "grid_3x3_alias", "--seed", "0", "--save-map", tmp_path / "map.npz",
                   "--out", tmp_path / "explore", "--no-progress", "--no-figures") == 0
    summaries = {}
    for agent in ("ours_paper", "ours"):
        assert run_cli("goal", "--world", "grid_3x3_alias", "--goal", "red", "--map", tmp_path / "map.npz",
                       "--seed", "1", "--agent", agent, "--max-steps", "40", "--out", tmp_path / agent,
                       "--no-progress", "--no-figures") == 0
        summaries[agent] = json.loads((tmp_path / agent / "summary.json").read_text())
    assert summaries["ours"]["start"] == [1, 1] and summaries["ours"]["shortest"] == 0
    assert summaries["ours"]["success"] and summaries["ours"]["steps_run"] == 0
    assert not summaries["ours_paper"]["success"] and summaries["ours_paper"]["steps_run"] == 40
    assert "did not settle" in capsys.readouterr().out


def test_reproduce_writes_runs_tables_and_charts_and_resumes(capsys, corridor, tmp_path):
    out = tmp_path / "sweep"
    args = ("reproduce", "--worlds", corridor, "--agents", "ours,cscg_pose_ob_random", "--inference", "fixed-point",
            "--max-steps", "40", "--jobs", "1", "--out", out, "--no-progress")
    assert run_cli(*args, "--runs", "1") == 0
    assert {r["label"] for r in read_runs(out / RUNS_FILE)} == {"ours (fixed-point)", "cscg_pose_ob_random"}
    assert run_cli(*args, "--runs", "2", "--resume", "--no-figures") == 0
    keys = [r["key"] for r in read_runs(out / RUNS_FILE)]
    assert len(keys) == len(set(keys)) == 4
    for name in ("summary.csv", "summary.md", "structure_learned.png", "rooms_discovered.png"):
        assert (out / name).stat().st_size > 0, name
    text = (out / "summary.md").read_text()
    assert "| oracle (same starts) |" in text
    # ours scores its maps: the clean count beside the paper's criterion; the CSCG's row has none
    assert "| ours (fixed-point) | " in text and "(2/2 clean)" in text and text.count(" clean)") == 1


def test_reproduce_refuses_to_mix_with_an_existing_sweep(capsys, corridor, tmp_path):
    args = ("reproduce", "--worlds", corridor, "--agents", "ours", "--runs", "1", "--jobs", "1", "--out", tmp_path,
            "--no-progress", "--no-figures")
    run_cli(*args)
    capsys.readouterr()
    assert run_cli(*args) == 2
    assert "--resume" in capsys.readouterr().err


@pytest.mark.parametrize("argv, limit", [
    (["explore", "--world", "grid_3x3"], "400 in grid_3x3"),
    (["explore", "--world", "grid_4x4", "--max-steps", "50"], "50 in grid_4x4"),
    (["goal", "--world", "grid_4x4", "--goal", "0"], "200 in grid_4x4"),
    (["reproduce", "--worlds", "grid_4x4,grid_3x3"], "400 in grid_3x3")])  # 501 is within grid_4x4's 600
def test_a_door_change_beyond_the_step_limit_is_a_usage_error(capsys, tmp_path, no_episode, argv, limit):
    """The door would never change: refused, naming the change, its step and the limit."""
    err = failed_in_one_line(capsys, run_cli(*argv, "--close", "30:1,1:1,2", "--close", "501:0,0:0,1",
                                             "--out", tmp_path))
    assert "--close 501:0,0:0,1: step 501 is beyond the step limit of " + limit in err


def test_the_help_of_reproduce_says_which_agents_quick_runs(capsys):
    assert run_cli("reproduce", "--help") == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "--quick runs every agent of --agents (by default all: ours, ours_paper, ours_robust" in text
    assert "minutes" not in text


def test_the_door_change_options_say_one_change_per_step(capsys, tmp_path):
    assert run_cli("explore", "--help") == 0
    assert "one change (--close or --open) per step" in " ".join(capsys.readouterr().out.split())
    err = failed_in_one_line(capsys, run_cli("explore", "--world", "grid_3x3", "--close", "30:1,1:1,2",
                                             "--open", "30:0,0:0,1", "--out", tmp_path))
    assert "two events at step 30" in err


@pytest.mark.parametrize("argv, message", [
    (["explore", "--world", "nowhere"], "unknown world 'nowhere'"),
    (["explore", "--world", "random:20x20:500:0"], "COLOURS must be in 1..400"),
    (["explore", "--world", "random:20x20:16"], "random:ROWSxCOLS:COLOURS:SEED, e.g. random:200x200:16:0"),
    (["explore", "--world", "random:0x20:1:0"], "ROWS and COLS must be >= 1"),
    (["explore", "--world", "random:2x2:1:-1"], "SEED must be >= 0"),
    (["reproduce", "--worlds", "grid_3x3,random:3x3"], "random:ROWSxCOLS:COLOURS:SEED"),
    (["explore"], "give --world or --layout"),
    (["explore", "--world", "grid_3x3", "--start", "7,7"], "not a room"),
    (["explore", "--world", "grid_3x3", "--start", "one"], "ROW,COL"),
    (["explore", "--world", "grid_3x3", "--agent", "cscg", "--inference", "mmp"], "takes only env"),
    (["explore", "--world", "grid_3x3", "--max-steps", "0"], "int >= 1"),
    (["explore", "--layout", "no-such-file.txt"], "cannot read"),
    (["reproduce", "--agents", "ours,nobody"], "unknown agent nobody"),
    (["reproduce", "--runs", "-3"], "int >= 1"),
    (["reproduce", "--scheduler", "tcp://localhost:8786"], "--executor dask"),
    (["goal", "--world", "grid_3x3", "--goal", "ultraviolet"], "colour index"),
    (["goal", "--world", "grid_3x3_alias", "--goal", "15"], "no room of colour 15"),
    (["goal", "--world", "grid_3x3", "--goal", "0", "--agent", "cscg"], "argument --agent: invalid choice: 'cscg'"),
    (["goal", "--world", "grid_3x3", "--goal", "0", "--agent", "ours", "--room-size", "5"], "--agent: room-level"),
])
def test_bad_input_gives_a_one_line_error_and_exit_code_2(capsys, argv, message):
    code = run_cli(*argv)
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "error" in err and message in err, err


def test_a_bad_layout_file_names_its_line(capsys, tmp_path):
    bad = tmp_path / "bad.txt"
    bad.write_text("0 1\n2\n")
    assert run_cli("explore", "--layout", bad) == 2
    assert "line 2" in capsys.readouterr().err


def test_python_dash_m_experiments_is_the_same_command_line():
    result = subprocess.run([sys.executable, "-m", "aifgraph.experiments", "explore", "--help"], capture_output=True,
                            text=True, check=True)
    assert "--no-door-sense" in result.stdout and "ours_paper" in result.stdout


# --- expected failures: exit code 2, one line naming the file, found before any episode runs ------------------


class Killed(Exception):
    """Stands for the process being killed while it writes."""


def failed_in_one_line(capsys, code) -> str:
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "error" in err, err
    return err


@pytest.fixture
def no_episode(monkeypatch):
    """Any episode run fails the test: the failure must be found before."""
    def refuse(*args, **kwargs):
        raise AssertionError("an episode ran before the bad input was found")

    monkeypatch.setattr(agents, "run", refuse)
    monkeypatch.setattr(agents, "run_goal", refuse)


def can_create_in(folder: Path) -> bool:
    try:
        (folder / "probe").touch()
    except OSError:
        return False
    (folder / "probe").unlink()
    return True


@pytest.fixture
def read_only(tmp_path):
    """A directory that cannot be written: a read-only one, or, for root (who writes there anyway), /sys."""
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    found = next((d for d in (folder, Path("/sys")) if d.is_dir() and not can_create_in(d)), None)
    if found is None:
        pytest.skip("no directory here refuses new files")
    yield found
    folder.chmod(0o755)


@pytest.mark.parametrize("colour", ["256", "300", str(2**63), str(2**70)])
def test_a_colour_a_minigrid_observation_cannot_carry_is_a_usage_error(capsys, tmp_path, no_episode, colour):
    layout = tmp_path / "big.txt"
    layout.write_text(f"0 {colour}\n")
    err = failed_in_one_line(capsys, run_cli("explore", "--layout", layout, "--out", tmp_path / "out"))
    assert f"{layout}: line 1, column 3: colour {colour} is out of range: colours are 0 .. 255" in err


def test_a_layout_file_that_is_not_utf8_is_a_usage_error(capsys, tmp_path, no_episode):
    layout = tmp_path / "latin1.txt"
    layout.write_bytes("0 1 ; café\n".encode("latin-1"))
    for argv in (["explore", "--layout", layout], ["reproduce", "--worlds", layout, "--jobs", "1"]):
        err = failed_in_one_line(capsys, run_cli(*argv, "--out", tmp_path / "out"))
        assert f"{layout} is not UTF-8 text" in err


def test_a_layout_file_starting_with_a_byte_order_mark_is_read_without_it(capsys, square, tmp_path):
    marked = tmp_path / "marked.txt"
    marked.write_bytes(b"\xef\xbb\xbf" + square.read_bytes())
    world = agents.read_layout(marked)
    assert np.array_equal(world.colours, agents.read_layout(square).colours) and world.walls == set()
    code, output = explore(capsys, marked, tmp_path / "out", "--no-figures", "--max-steps", "3")
    assert code == 0, output.err


def test_an_out_that_is_a_file_is_found_before_the_episode(capsys, square, tmp_path, no_episode):
    (tmp_path / "taken").write_text("a file")
    for command in (["explore", "--layout", square], ["goal", "--layout", square, "--goal", "3"],
                    ["reproduce", "--worlds", square, "--jobs", "1"]):
        err = failed_in_one_line(capsys, run_cli(*command, "--out", tmp_path / "taken"))
        assert f"--out {tmp_path / 'taken'}" in err and "not a directory" in err


def test_a_read_only_out_is_found_before_the_episode(capsys, square, read_only, no_episode):
    for out in (read_only, read_only / "new"):
        err = failed_in_one_line(capsys, run_cli("explore", "--layout", square, "--out", out))
        assert f"--out {out}" in err


def test_a_save_map_that_cannot_be_written_is_found_before_the_episode(capsys, square, tmp_path, read_only,
                                                                       no_episode):
    err = failed_in_one_line(capsys, run_cli("explore", "--layout", square, "--out", tmp_path / "out",
                                             "--save-map", read_only / "map.npz"))
    assert f"--save-map {read_only / 'map.npz'}: cannot write in {read_only}" in err
    err = failed_in_one_line(capsys, run_cli("explore", "--layout", square, "--out", tmp_path / "out",
                                             "--save-map", tmp_path))
    assert f"--save-map {tmp_path} is a directory" in err


def test_an_npy_file_renamed_npz_is_not_a_map(capsys, square, tmp_path, no_episode):
    renamed = tmp_path / "map.npz"
    with renamed.open("wb") as f:
        np.save(f, np.arange(3))
    err = failed_in_one_line(capsys, run_cli("goal", "--layout", square, "--goal", "3", "--map", renamed,
                                             "--out", tmp_path / "out"))
    assert f"--map {renamed} is not a map file" in err


@pytest.mark.parametrize("option, value, message", [
    ("--agents", "ours,ours", "agent ours given twice"),
    ("--inference", "mmp,mmp", "inference mode mmp given twice"),
    ("--worlds", "grid_3x3,grid_donut,grid_3x3", "world grid_3x3 given twice"),
])
def test_a_name_given_twice_to_a_sweep_is_a_usage_error(capsys, tmp_path, no_episode, option, value, message):
    err = failed_in_one_line(capsys, run_cli("reproduce", option, value, "--jobs", "1", "--out", tmp_path))
    assert message in err


def test_running_out_of_memory_is_one_line_not_a_traceback(capsys, square, tmp_path, monkeypatch):
    def too_large(*args, **kwargs):
        raise MemoryError("Unable to allocate 59.6 GiB for an array with shape (40000, 40000, 5)")

    monkeypatch.setattr("aifgraph.experiments.episode.structure_learned", too_large)
    err = failed_in_one_line(capsys, run_cli("explore", "--layout", square, "--out", tmp_path, "--no-progress"))
    assert "not enough memory (Unable to allocate 59.6 GiB" in err and "smaller world" in err


def test_a_file_that_cannot_be_written_is_one_line_naming_it(capsys, square, tmp_path, monkeypatch):
    def disk_full(path, text):
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(files, "write_text", disk_full)
    err = failed_in_one_line(capsys, run_cli("explore", "--layout", square, "--out", tmp_path, "--no-progress",
                                             "--no-figures"))
    assert f"{tmp_path / 'trace.jsonl'}: No space left on device" in err


def disk_full(*args, **kwargs):
    """A write to an open file on a full disk: the error names no file."""
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def test_a_full_disk_while_a_file_is_replaced_is_one_line_naming_the_file(capsys, square, tmp_path, monkeypatch):
    monkeypatch.setattr(files.os, "fsync", disk_full)
    err = failed_in_one_line(capsys, run_cli("explore", "--layout", square, "--out", tmp_path, "--no-progress",
                                             "--no-figures"))
    assert f"{tmp_path / 'trace.jsonl'}: No space left on device" in err


def test_a_full_disk_while_a_map_is_saved_is_one_line_naming_the_map(capsys, square, tmp_path, monkeypatch):
    from aifgraph.models.navigation import persistence

    monkeypatch.setattr(persistence.np, "savez_compressed", disk_full)
    err = failed_in_one_line(capsys, run_cli("explore", "--layout", square, "--out", tmp_path / "out",
                                             "--no-progress", "--no-figures", "--save-map", tmp_path / "map.npz"))
    assert f"{tmp_path / 'map.npz'}: No space left on device" in err


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc/self/fd to tell which file is synced")
def test_a_full_disk_while_a_sweep_records_a_run_is_one_line_naming_the_runs_file(capsys, corridor, tmp_path,
                                                                                  monkeypatch):
    runs_file, sync = tmp_path / RUNS_FILE, os.fsync

    def full_for_the_runs_file(fd):  # the records are appended to it; its rewrites go through a temporary
        if os.readlink(f"/proc/self/fd/{fd}") == str(runs_file):
            disk_full()
        sync(fd)

    monkeypatch.setattr(os, "fsync", full_for_the_runs_file)
    code, err = sweep(capsys, tmp_path, "--worlds", corridor, "--runs", "1")
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert f"{runs_file}: No space left on device" in err


def test_an_os_error_about_no_file_is_one_line_without_advice_on_paths(capsys, square, tmp_path, monkeypatch):
    def connection_lost(*args, **kwargs):
        raise ConnectionResetError(errno.ECONNRESET, os.strerror(errno.ECONNRESET))

    monkeypatch.setattr(agents, "run", connection_lost)
    err = failed_in_one_line(capsys, run_cli("explore", "--layout", square, "--out", tmp_path, "--no-progress"))
    assert err.strip().endswith(f"error: {os.strerror(errno.ECONNRESET)}")


def test_a_scheduler_address_that_is_not_one_is_a_usage_error_naming_it(capsys, tmp_path, no_episode):
    err = failed_in_one_line(capsys, run_cli("reproduce", "--executor", "dask", "--scheduler", "not-an-address",
                                             "--out", tmp_path, "--no-progress"))
    assert "--scheduler: 'not-an-address' is not the address of a Dask scheduler" in err


def test_a_scheduler_that_does_not_answer_is_one_line_naming_it(capsys, corridor, tmp_path, monkeypatch):
    from aifgraph.experiments import sweep as sweep_module

    monkeypatch.setattr(sweep_module, "SCHEDULER_TIMEOUT_SECONDS", 1)
    started = time.monotonic()
    code, err = sweep(capsys, tmp_path, "--worlds", corridor, "--runs", "1", "--executor", "dask",
                      "--scheduler", "tcp://127.0.0.1:9")  # the discard port: nothing listens there
    assert time.monotonic() - started < 20  # the timeout, not dask's 30 s default, and no retries after it
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "the Dask scheduler at tcp://127.0.0.1:9 could not be reached" in err and "free space" not in err


def test_a_sweep_on_a_running_scheduler_gives_the_records_of_a_serial_sweep(capsys, corridor, tmp_path):
    from dask.distributed import LocalCluster

    assert sweep(capsys, tmp_path / "serial", "--worlds", corridor, "--runs", "2")[0] == 0
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        code, err = sweep(capsys, tmp_path / "dask", "--worlds", corridor, "--runs", "2", "--executor", "dask",
                          "--scheduler", cluster.scheduler_address)
    assert code == 0, err
    serial, on_dask = (sorted(({k: v for k, v in r.items() if k != "cpu_seconds"}
                               for r in read_runs(tmp_path / d / RUNS_FILE)), key=lambda r: r["key"])
                       for d in ("serial", "dask"))
    assert on_dask == serial


def test_a_second_sweep_of_one_out_is_refused_naming_the_first(capsys, corridor, tmp_path, no_episode, hold):
    first = hold(tmp_path)
    err = failed_in_one_line(capsys, run_cli("reproduce", "--worlds", corridor, "--agents", "ours", "--runs", "1",
                                             "--jobs", "1", "--out", tmp_path, "--resume", "--no-progress"))
    assert f"{tmp_path} is in use by process {first.pid}" in err
    assert not (tmp_path / RUNS_FILE).exists()


# --- results on disk: never mismatched, never destroyed, nothing reused that differs --------------------------


def test_a_kill_while_explore_writes_never_leaves_the_old_summary_beside_the_new_trace(capsys, square, tmp_path,
                                                                                   monkeypatch):
    explore(capsys, square, tmp_path, "--no-figures", "--seed", "0")

    def killed(*args, **kwargs):
        raise Killed

    monkeypatch.setattr("aifgraph.experiments.figures.episode_figures", killed)
    with pytest.raises(Killed):
        explore(capsys, square, tmp_path, "--seed", "3", "--max-steps", "2")
    assert not (tmp_path / "summary.json").exists()  # no summary: the directory holds no finished episode


def test_explore_removes_the_figures_of_an_older_episode_it_does_not_draw(capsys, square, tmp_path):
    out = tmp_path / "out"
    explore(capsys, square, out)
    assert (out / "map.png").exists()
    explore(capsys, square, out, "--no-figures")
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == ["summary.json", "trace.jsonl"]


def test_a_kill_while_a_map_is_saved_leaves_the_old_map_whole(capsys, square, tmp_path, monkeypatch):
    from aifgraph.models.navigation import persistence

    map_file = tmp_path / "map.npz"
    explore(capsys, square, tmp_path / "a", "--no-figures", "--save-map", map_file)
    old = map_file.read_bytes()

    def killed_halfway(file, **arrays):
        file.write(b"PK half a map")
        raise Killed

    monkeypatch.setattr(persistence.np, "savez_compressed", killed_halfway)
    with pytest.raises(Killed):
        explore(capsys, square, tmp_path / "b", "--no-figures", "--save-map", map_file)
    assert map_file.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a", "b", "map.npz", "square.txt"]  # no temporary left


def test_saving_a_map_removes_the_temporaries_of_killed_writers_beside_it(capsys, square, tmp_path):
    maps = tmp_path / "maps"
    maps.mkdir()
    finished = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                              text=True, check=True)
    killed = maps / f".map.npz.{int(finished.stdout)}.0123abcd.tmp"  # its writer is gone
    writing = maps / f".map.npz.{os.getpid()}.4567cdef.tmp"  # its writer (this process) is alive
    killed.write_bytes(b"PK half a map")
    writing.write_bytes(b"PK half a map")
    code, _ = explore(capsys, square, tmp_path / "out", "--no-figures", "--save-map", maps / "map.npz")
    assert code == 0
    assert sorted(p.name for p in maps.iterdir()) == sorted(["map.npz", writing.name])


def sweep(capsys, out, *extra) -> tuple[int, str]:
    code = run_cli("reproduce", "--agents", "ours", "--inference", "fixed-point", "--jobs", "1", "--out", out,
                   "--no-progress", "--no-figures", *extra)
    return code, capsys.readouterr().err


def test_resuming_with_another_step_limit_runs_again(capsys, corridor, tmp_path):
    assert sweep(capsys, tmp_path, "--worlds", corridor, "--runs", "2", "--max-steps", "1")[0] == 0
    code, err = sweep(capsys, tmp_path, "--worlds", corridor, "--runs", "2", "--max-steps", "40", "--resume")
    assert code == 0 and "lines 1, 2 are recorded with another configuration" in err, err
    runs = read_runs(tmp_path / RUNS_FILE)
    assert [r["max_steps"] for r in runs] == [40, 40] and all(r["success"] for r in runs)
    assert "2 runs." in (tmp_path / "summary.md").read_text()


def test_resuming_after_the_layout_file_changed_runs_again(capsys, tmp_path):
    layout = tmp_path / "world.txt"
    layout.write_text("0 1 0\n")
    sweep(capsys, tmp_path / "out", "--worlds", layout, "--runs", "1")
    layout.write_text("0 1 0 ; a comment changes nothing\n")
    code, err = sweep(capsys, tmp_path / "out", "--worlds", layout, "--runs", "1", "--resume")
    assert code == 0 and "warning" not in err
    layout.write_text("0 1 0 2\n")
    code, err = sweep(capsys, tmp_path / "out", "--worlds", layout, "--runs", "1", "--resume")
    assert code == 0 and "line 1 is recorded with another configuration" in err
    [run] = read_runs(tmp_path / "out" / RUNS_FILE)
    assert run["n_states"] == 4


def test_a_resume_counts_a_duplicated_line_once_and_reruns_a_garbage_one(capsys, corridor, tmp_path):
    sweep(capsys, tmp_path, "--worlds", corridor, "--runs", "3")
    path = tmp_path / RUNS_FILE
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], "garbage", lines[2], lines[0]]) + "\n")
    code, err = sweep(capsys, tmp_path, "--worlds", corridor, "--runs", "3", "--resume")
    assert code == 0
    assert "line 2 is not a run record" in err and "line 4 is a repeat of an earlier record (first: line 1)" in err
    assert sorted(r["seed"] for r in read_runs(path)) == [0, 1, 2]
    assert "3 runs." in (tmp_path / "summary.md").read_text()


def test_two_layout_files_of_one_name_in_two_folders_are_two_worlds(capsys, tmp_path):
    for folder, text in (("a", "0 1\n"), ("b", "0 1 2\n")):
        (tmp_path / folder).mkdir()
        (tmp_path / folder / "world.txt").write_text(text)
    worlds = f"{tmp_path / 'a' / 'world.txt'},{tmp_path / 'b' / 'world.txt'}"
    assert sweep(capsys, tmp_path / "out", "--worlds", worlds, "--runs", "1")[0] == 0
    with open(tmp_path / "out" / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert {r["world"] for r in rows if r["agent"] == "ours (fixed-point)"} == set(worlds.split(","))


def test_explore_runs_a_random_world_named_by_its_spec(capsys, tmp_path):
    assert run_cli("explore", "--world", "random:4x5:3:7", "--out", tmp_path, "--no-progress", "--no-figures",
                   "--max-steps", "3") == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["world"] == "random:4x5:3:7" and summary["steps_run"] == 3
    assert summary["oracle"] >= 19  # 20 rooms


def test_a_world_too_large_to_draw_runs_without_figures_and_says_so(capsys, tmp_path):
    from aifgraph.experiments.figures import FIGURE_ROOM_LIMIT

    side = int(FIGURE_ROOM_LIMIT ** 0.5) + 1
    assert run_cli("explore", "--world", f"random:{side}x{side}:16:0", "--out", tmp_path, "--no-progress",
                   "--max-steps", "2") == 0
    out = capsys.readouterr().out
    assert f"no figures for a world of {side * side} rooms (they are drawn up to {FIGURE_ROOM_LIMIT}" in out
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.startswith(".")) == ["summary.json",
                                                                                       "trace.jsonl"]

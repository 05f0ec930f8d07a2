"""The ``aifgraph`` command line on tiny worlds: commands, the files they write, and bad input."""

import json
import subprocess
import sys

import pytest

from envs import WORLD_NAMES
from experiments.cli import main
from experiments.sweep import RUNS_FILE, read_runs

SUMMARY_FIELDS = {"world": str, "agent": str, "seed": int, "start": list, "success": bool, "oracle": int,
                  "oracle_exact": bool, "n_states": int, "steps_run": int, "cpu_seconds": float}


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
    assert "| oracle (same starts) |" in (out / "summary.md").read_text()


def test_reproduce_refuses_to_mix_with_an_existing_sweep(capsys, corridor, tmp_path):
    args = ("reproduce", "--worlds", corridor, "--agents", "ours", "--runs", "1", "--jobs", "1", "--out", tmp_path,
            "--no-progress", "--no-figures")
    run_cli(*args)
    capsys.readouterr()
    assert run_cli(*args) == 2
    assert "--resume" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["explore", "--world", "nowhere"], "invalid choice"),
    (["explore"], "one of the arguments --world --layout is required"),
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
    result = subprocess.run([sys.executable, "-m", "experiments", "explore", "--help"], capture_output=True,
                            text=True, check=True)
    assert "--no-door-sense" in result.stdout and "ours_paper" in result.stdout

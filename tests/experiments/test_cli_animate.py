"""``aifgraph explore --animate``: an animation of the episode, one frame per step, and its bad input."""

import json

import numpy as np
import pytest
from matplotlib.animation import FFMpegWriter
from PIL import Image, ImageChops

from aifgraph.envs import World
from aifgraph.experiments import agents
from aifgraph.experiments.cli import main
from aifgraph.experiments.figures.animation import episode_animation


def run_cli(*argv) -> int:
    try:
        return main([str(a) for a in argv])
    except SystemExit as exit_:  # argparse's own errors
        return exit_.code


@pytest.fixture
def square(tmp_path):
    """A 2x2 world of four colours."""
    path = tmp_path / "square.txt"
    path.write_text("0 1\n2 3\n")
    return path


def explore(capsys, layout, out, *extra):
    code = run_cli("explore", "--layout", layout, "--out", out, "--no-progress", "--seed", "1", *extra)
    return code, capsys.readouterr()


def frames(path) -> list[Image.Image]:
    with Image.open(path) as gif:
        assert gif.format == "GIF"
        out = []
        for i in range(gif.n_frames):
            gif.seek(i)
            out.append(gif.convert("RGB"))
        return out


def test_animate_writes_a_gif_with_one_frame_per_step(capsys, square, tmp_path):
    out = tmp_path / "out"
    code, printed = explore(capsys, square, out, "--animate", "--no-figures")
    assert code == 0, printed.err
    steps = (out / "trace.jsonl").read_text().splitlines()
    summary = json.loads((out / "summary.json").read_text())
    assert len(steps) == summary["steps_run"] + 1 > 2
    gif = frames(out / "episode.gif")
    assert len(gif) == len(steps)
    # every frame shows a new step (Pillow would merge two identical frames into one)
    assert all(ImageChops.difference(a, b).getbbox() is not None for a, b in zip(gif, gif[1:]))
    assert str(out / "episode.gif") in printed.out
    assert not (out / "path.png").exists()  # --no-figures still holds for the figures


def test_animate_to_a_file_at_a_frame_rate(capsys, square, tmp_path):
    target = tmp_path / "movies" / "square.gif"
    target.parent.mkdir()
    code, printed = explore(capsys, square, tmp_path / "out", "--animate", target, "--fps", "5")
    assert code == 0, printed.err
    with Image.open(target) as gif:
        assert gif.info["duration"] == 200  # ms per frame at 5 frames per second
    assert (tmp_path / "out" / "path.png").exists()


def test_a_run_without_animate_removes_the_old_animation(capsys, square, tmp_path):
    assert explore(capsys, square, tmp_path, "--animate", "--no-figures")[0] == 0
    assert (tmp_path / "episode.gif").exists()
    assert explore(capsys, square, tmp_path, "--no-figures")[0] == 0
    assert not (tmp_path / "episode.gif").exists()


@pytest.mark.parametrize("extra, says", [
    (["--animate", "episode.png"], "--animate: an animation is a .gif or .mp4 file"),
    (["--animate", "--agent", "cscg"], "--animate: agent 'cscg' has no map"),
    (["--fps", "3"], "--fps is the frame rate of --animate"),
    (["--animate", "--fps", "0"], "--fps: expected an int >= 1"),
    (["--animate", "--fps", "fast"], "--fps: expected an int >= 1"),
])
def test_bad_animation_options_are_one_line_errors(capsys, square, tmp_path, extra, says):
    code, printed = explore(capsys, square, tmp_path / "out", *extra)
    assert code == 2
    assert says in printed.err and len(printed.err.strip().splitlines()) == 1
    assert not (tmp_path / "out" / "summary.json").exists()  # nothing ran


def test_an_mp4_without_ffmpeg_is_refused_before_the_episode(capsys, square, tmp_path, monkeypatch):
    monkeypatch.setattr(FFMpegWriter, "isAvailable", classmethod(lambda cls: False))
    code, printed = explore(capsys, square, tmp_path / "out", "--animate", tmp_path / "episode.mp4")
    assert code == 2
    assert "needs ffmpeg on PATH" in printed.err and len(printed.err.strip().splitlines()) == 1
    assert not (tmp_path / "out" / "summary.json").exists()


def test_an_animation_into_a_directory_is_refused(capsys, square, tmp_path):
    (tmp_path / "taken.gif").mkdir()
    code, printed = explore(capsys, square, tmp_path / "out", "--animate", tmp_path / "taken.gif")
    assert code == 2 and "is a directory" in printed.err


@pytest.mark.skipif(not FFMpegWriter.isAvailable(), reason="ffmpeg is not on PATH")
def test_animate_writes_an_mp4_with_ffmpeg(capsys, square, tmp_path):
    target = tmp_path / "episode.mp4"
    code, printed = explore(capsys, square, tmp_path / "out", "--animate", target, "--no-figures")
    assert code == 0, printed.err
    assert target.read_bytes()[4:8] == b"ftyp"  # an MP4 (ISO base media) file


def test_the_animation_needs_a_map_per_step(tmp_path):
    world = World(np.array([[0, 1]]))
    outcome = agents.run(world, "ours", seed=0, record_plans=True, record_maps=True)
    assert len(outcome.maps) == len(outcome.poses)
    with pytest.raises(ValueError, match="one map per step"):
        episode_animation(world, outcome.start, outcome.poses, outcome.maps[:-1], outcome.plans, tmp_path / "a.gif")
    with pytest.raises(ValueError, match="fps must be an int >= 1"):
        episode_animation(world, outcome.start, outcome.poses, outcome.maps, outcome.plans, tmp_path / "a.gif", fps=0)
    # a map snapshot is the agent's map: the last one has the final model's states and transitions
    final = outcome.maps[-1]
    model = outcome.agent.model
    assert final.poses.shape == (model.num_states, 2)
    # its edges are the dense tensor's largest move probability per pair of distinct states, from 0.05 on
    strength = model.transition_tensor()[:, :, :4].max(axis=2)
    np.fill_diagonal(strength, 0.0)
    expected = {(n, p): strength[n, p] for n, p in zip(*np.nonzero(strength >= agents.MAP_EDGE_PROBABILITY))}
    assert expected  # the map has moves to draw
    edges = {(int(n), int(p)): q for n, p, q in final.edges}
    assert edges.keys() == expected.keys()
    np.testing.assert_allclose([edges[k] for k in expected], list(expected.values()), atol=1e-12)

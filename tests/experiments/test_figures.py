"""The figures: what they are drawn from, where rooms are on the picture, and that each is written."""

import numpy as np
import pytest
from matplotlib.collections import LineCollection

from aifgraph.envs import colour_rgb, parse_layout, true_transitions
from aifgraph.experiments.agents import run
from aifgraph.experiments.figures import BAR_CHARTS, efe, episode_figures, path, sweep_figures
from aifgraph.experiments.figures.bars import bar_chart
from aifgraph.experiments.figures.canvas import world_picture
from aifgraph.experiments.figures.efe import chosen_steps, efe_figure
from aifgraph.experiments.figures.path import path_figure
from aifgraph.experiments.figures.transitions import reordered_transitions
from aifgraph.experiments.summary import oracle_by_world, summarise

PNG = b"\x89PNG\r\n\x1a\n"
WORLD = parse_layout("0 1 2\n3 # 4\n", name="hook")


@pytest.fixture(scope="module")
def learnt():
    """Our agent run on a five-room world until it learnt the structure."""
    outcome = run(WORLD, "ours", seed=0, start=(0, 0), record_plans=True)
    assert outcome.summary["success"]
    return outcome


def test_a_room_centre_on_the_picture_shows_that_rooms_colour():
    picture = world_picture(WORLD, (0, 0))
    for cell in WORLD.rooms[1:]:  # not the start room: the agent is drawn there
        x, y = picture.room_xy([cell])[0].astype(int)
        assert tuple(picture.image[y, x]) == colour_rgb(WORLD.colour(cell)), cell


@pytest.fixture
def drawn(monkeypatch):
    """``drawn(module)``: the figures ``module`` saves are kept in a list (and written as usual)."""
    def keep(module) -> list:
        figures, write = [], module.save

        def save(figure, path):
            figures.append(figure)
            return write(figure, path)

        monkeypatch.setattr(module, "save", save)
        return figures

    return keep


def test_the_path_figure_draws_the_agent_where_the_path_ends(drawn, tmp_path):
    figures = drawn(path)
    path_figure(WORLD, [(0, 0), (0, 1), (0, 2), (1, 2)], tmp_path / "path.png")
    shown = figures[0].axes[0].images[0].get_array()
    assert np.array_equal(shown, world_picture(WORLD, (1, 2)).image)
    assert not np.array_equal(shown, world_picture(WORLD, (0, 0)).image)


def test_every_policy_of_the_efe_figure_is_drawn_in_horizontal_and_vertical_segments(learnt, drawn, tmp_path):
    figures = drawn(efe)
    efe_figure(WORLD, learnt.start, learnt.plans, [p.step for p in learnt.plans], tmp_path / "efe.png")
    policies = [line for ax in figures[0].axes for collection in ax.collections
                if isinstance(collection, LineCollection) for line in collection.get_segments()]
    assert len(policies) == len(learnt.plans) * learnt.plans[0].policies.shape[0]
    for line in policies:
        dx, dy = np.diff(line, axis=0).T
        assert ((dx == 0) | (dy == 0)).all(), line


def test_learnt_transitions_in_room_order_match_the_true_ones(learnt):
    B = reordered_transitions(learnt.agent, WORLD, learnt.start)
    B_true, _ = true_transitions(WORLD)
    assert (B[B_true == 1] >= 0.6).all()  # the structure-learned threshold


def test_rooms_without_a_state_are_blank_in_the_reordered_transitions():
    early = run(WORLD, "ours", seed=0, start=(0, 0), max_steps=0)
    B = reordered_transitions(early.agent, WORLD, early.start)
    unseen = WORLD.index((1, 2))  # two moves away: no state yet after the first step
    assert np.isnan(B[unseen]).all() and np.isnan(B[:, unseen]).all()
    assert not np.isnan(B[WORLD.index((0, 0)), WORLD.index((0, 0))]).any()


def test_the_chosen_steps_spread_from_the_start_to_the_end_of_exploration(learnt):
    steps = chosen_steps(learnt.plans, until=4, count=3)
    assert steps == [0, 2, 4]


def test_the_efe_figure_refuses_steps_without_a_snapshot(learnt, tmp_path):
    with pytest.raises(ValueError, match="no plan snapshot"):
        efe_figure(WORLD, learnt.start, learnt.plans, [999], tmp_path / "efe.png")


def test_every_episode_figure_is_written_as_a_png(learnt, tmp_path):
    paths = episode_figures(WORLD, learnt, tmp_path)
    assert [p.name for p in paths] == ["path.png", "map.png", "transitions.png", "efe.png"]
    assert all(p.read_bytes()[:8] == PNG for p in paths)


def test_a_cscg_episode_has_only_its_path_drawn(tmp_path):
    outcome = run(WORLD, "cscg_pose_ob_random", seed=0, max_steps=10)
    assert [p.name for p in episode_figures(WORLD, outcome, tmp_path)] == ["path.png"]


def test_the_sweep_bar_charts_are_written(tmp_path):
    runs = [{"world": w, "label": a, "seed": s, "success": s < 2, "steps_structure": 10 + s if s < 2 else None,
             "steps_discovery": 5 + s, "oracle": 4} for w in ("grid_3x3", "grid_donut")
            for a in ("ours (fixed-point)", "cscg") for s in range(3)]
    paths = sweep_figures(summarise(runs, label="label"), oracle_by_world(runs), tmp_path)
    assert sorted(p.name for p in paths) == sorted(BAR_CHARTS.values())
    assert all(p.read_bytes()[:8] == PNG for p in paths)


def test_a_bar_chart_of_an_unknown_measure_is_refused(tmp_path):
    with pytest.raises(ValueError, match="measure"):
        bar_chart([], {}, "speed", tmp_path / "x.png")

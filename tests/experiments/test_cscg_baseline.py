"""The CSCG baseline agents: configuration, reproducibility, what an episode records."""

import numpy as np
import pytest

from aifgraph.envs.named_worlds import named_world
from aifgraph.models.cscg import CSCG
from aifgraph.experiments.cscg_baseline import BaselineConfig, CSCGBaseline, run_episode


@pytest.mark.parametrize("observation", ["colour", "pose"])
@pytest.mark.parametrize("policy", ["random", "navigate"])
def test_a_seeded_episode_is_reproducible(observation, policy):
    config = BaselineConfig(observation=observation, policy=policy)
    world = named_world("grid_3x3_alias")
    first, second = (run_episode(world, config, seed=4, step_limit=40) for _ in range(2))
    np.testing.assert_array_equal(first.rooms, second.rooms)
    np.testing.assert_array_equal(first.actions, second.actions)
    np.testing.assert_array_equal(first.transition_score, second.transition_score)


def test_an_episode_records_every_step_and_retrains_every_five():
    episode = run_episode(named_world("grid_3x3"), BaselineConfig(), seed=1, step_limit=23)
    assert episode.rooms.shape == episode.colours.shape == episode.symbols.shape == (24,)
    assert episode.actions.shape == (23,)
    assert np.isnan(episode.transition_score[:5]).all()
    assert not np.isnan(episode.transition_score[5:]).any()
    assert set(np.flatnonzero(np.diff(episode.transition_score[5:]) != 0) + 6) <= {10, 15, 20}


def test_pose_observations_give_each_cell_its_own_symbol():
    episode = run_episode(named_world("grid_3x3_alias"), BaselineConfig(observation="pose"), seed=2, step_limit=60)
    pairs = set(zip(episode.rooms.tolist(), episode.symbols.tolist()))
    assert len(pairs) == len(set(episode.rooms.tolist())) == len(set(episode.symbols.tolist()))


def test_an_episode_starts_where_asked():
    episode = run_episode(named_world("grid_t_maze"), BaselineConfig(), seed=0, step_limit=3, start=(3, 2))
    assert episode.rooms[0] == named_world("grid_t_maze").index((3, 2))


def test_colour_observations_are_the_room_colours():
    world = named_world("grid_3x3_alias")
    episode = run_episode(world, BaselineConfig(), seed=3, step_limit=30)
    np.testing.assert_array_equal(episode.symbols, [world.colour(world.rooms[r]) for r in episode.rooms])


def test_the_scoring_tensor_adds_stay_as_the_identity():
    m = CSCG(np.array([2, 1]), 4, pseudocount=0.1, rng=np.random.default_rng(0))
    B = CSCGBaseline.scoring_tensor(m)
    assert B.shape == (3, 3, 5)
    np.testing.assert_array_equal(B[:, :, 4], np.eye(3))
    np.testing.assert_allclose(B[:, :, :4], m.transition_tensor())


def test_a_learned_structure_stops_the_episode_at_a_retraining_step():
    episode = run_episode(named_world("grid_3x3"), BaselineConfig(observation="pose"), seed=0, step_limit=400)
    assert episode.learned_step is not None and episode.learned_step % 5 == 0
    assert episode.rooms.size == episode.learned_step + 1 and episode.learned[-1]
    assert episode.rooms_discovered_step <= episode.learned_step


@pytest.mark.parametrize(
    "kwargs, message",
    [(dict(observation="pixels"), "observation"), (dict(policy="greedy"), "policy"), (dict(retrain_every=0), "retrain_every")],
)
def test_bad_configuration_raises(kwargs, message):
    with pytest.raises(ValueError, match=message):
        BaselineConfig(**kwargs)

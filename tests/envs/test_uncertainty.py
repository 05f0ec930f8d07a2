"""Worlds with uncertainty (`envs.uncertainty`): each option does what it says, at the rate it says, seeded;
and with none of them the environment is the plain one, draw for draw."""

import numpy as np
import pytest

from aifgraph.envs import MiniGridRooms, RoomsEnv, Uncertainty, named_world
from aifgraph.envs.world import LEFT, MOVES, RIGHT, STAY, UP

WORLD = named_world("grid_3x3")
STEPS = 4000
ACTIONS = np.random.default_rng(99).integers(0, 5, STEPS)


def roll(uncertainty=None, seed=0, start=(1, 1), actions=ACTIONS):
    """Observations and infos of a fixed action sequence, with the env's generator state at the end."""
    env = RoomsEnv(WORLD, uncertainty=uncertainty)
    observation, info = env.reset(seed=seed, options={"start": start})
    steps = [(observation, info)]
    for action in actions:
        observation, _, _, _, info = env.step(int(action))
        steps.append((observation, info))
    return steps, env


def same(a, b):
    return all(oa["colour"] == ob["colour"] and np.array_equal(oa["doors"], ob["doors"]) and ia == ib
               for (oa, ia), (ob, ib) in zip(a, b))


def test_without_noise_the_env_is_the_plain_one_and_draws_nothing():
    plain, plain_env = roll(None)
    noiseless, env = roll(Uncertainty())
    assert same(plain, noiseless)
    assert env.np_random.bit_generator.state == plain_env.np_random.bit_generator.state
    assert not any(info["slipped"] or info["kidnapped"] for _, info in noiseless)


def test_seeded_noisy_runs_are_identical_and_other_seeds_differ():
    noise = Uncertainty(slip=0.1, colour_noise=0.05, door_noise=0.05, kidnap_rate=0.01)
    first, _ = roll(noise, seed=3)
    assert same(first, roll(noise, seed=3)[0])
    assert not same(first, roll(noise, seed=4)[0])


def test_a_move_slips_at_the_rate_given_into_stay_or_another_open_door():
    steps, _ = roll(Uncertainty(slip=0.2))
    moves = [(steps[t][1]["pose"], int(ACTIONS[t]), steps[t + 1][1]) for t in range(STEPS) if ACTIONS[t] != STAY]
    slipped = [m for m in moves if m[2]["slipped"]]
    rate = len(slipped) / len(moves)
    assert abs(rate - 0.2) < 0.02  # 4 sd of a binomial over ~3200 moves
    for before, action, info in slipped:
        intended = WORLD.move(before, action)
        reachable = {before} | {WORLD.move(before, m) for m in MOVES if m != action and WORLD.open_moves(before)[m]}
        assert info["pose"] in reachable
        assert info["moved"] == (info["pose"] != before)
        if WORLD.open_moves(before)[action]:
            assert info["pose"] != intended  # a slip never lands where the move was going


def test_stay_never_slips():
    steps, _ = roll(Uncertainty(slip=0.5), actions=np.full(500, STAY))
    assert not any(info["slipped"] or info["moved"] for _, info in steps)


def test_the_colour_seen_is_another_colour_of_the_world_at_the_rate_given():
    steps, _ = roll(Uncertainty(colour_noise=0.1))
    wrong = [(o, i) for o, i in steps if o["colour"] != WORLD.colour(i["pose"])]
    assert abs(len(wrong) / len(steps) - 0.1) < 0.02
    colours = set(WORLD.colours[WORLD.colours >= 0].tolist())
    assert all(o["colour"] in colours for o, _ in wrong)


def test_each_door_is_misread_at_the_rate_given():
    steps, _ = roll(Uncertainty(door_noise=0.1))
    flips = np.array([o["doors"].astype(bool) != WORLD.open_moves(i["pose"]) for o, i in steps])
    assert abs(flips.mean() - 0.1) < 0.01
    assert all(abs(flips[:, m].mean() - 0.1) < 0.02 for m in range(len(MOVES)))


def test_random_kidnappings_carry_the_agent_to_another_room_at_the_rate_given():
    steps, _ = roll(Uncertainty(kidnap_rate=0.05), actions=np.full(STEPS, STAY))
    kidnapped = [t for t in range(1, len(steps)) if steps[t][1]["kidnapped"]]
    assert abs(len(kidnapped) / STEPS - 0.05) < 0.015
    assert all(steps[t][1]["pose"] != steps[t - 1][1]["pose"] for t in kidnapped)


def test_a_door_closes_and_opens_on_schedule():
    wall = ((1, 1), (1, 2))
    changes = [{"step": 2, "close": wall}, {"step": 4, "open": wall}]
    actions = [STAY, RIGHT, LEFT, RIGHT, LEFT, RIGHT]
    steps, env = roll(Uncertainty(changes=changes), start=(1, 1), actions=actions)
    # step 1: the door is open (seen from (1, 1)); step 2 moves first, then the door shuts behind
    assert steps[1][0]["doors"][RIGHT] == 1
    assert steps[2][1]["pose"] == (1, 2) and steps[2][0]["doors"][LEFT] == 0
    assert steps[3][1]["pose"] == (1, 2) and not steps[3][1]["moved"]  # LEFT is now a wall
    assert steps[4][0]["doors"][LEFT] == 1  # open again from step 4
    assert steps[5][1]["pose"] == (1, 1) and steps[6][1]["pose"] == (1, 2)
    env.reset(seed=0, options={"start": (1, 1)})
    assert env.world is env.initial_world  # a reset restores the world


@pytest.mark.parametrize("changes, match", [
    ([{"step": 1, "close": ((0, 0), (1, 1))}], "not adjacent"),
    ([{"step": 1, "open": ((0, 0), (0, 1))}], "no wall"),
    ([{"step": 1, "close": ((0, 0), (0, 1))}, {"step": 2, "close": ((0, 0), (1, 0))}], "not all connected"),
    ([{"step": 0, "close": ((0, 0), (0, 1))}], "step"),
    ([{"when": 1, "close": ((0, 0), (0, 1))}], "'step' and 'close' or 'open'"),
])
def test_impossible_changes_are_refused_when_the_env_is_made(changes, match):
    with pytest.raises(ValueError, match=match):
        RoomsEnv(WORLD, uncertainty=Uncertainty(changes=changes))


@pytest.mark.parametrize("name", ["slip", "colour_noise", "door_noise", "kidnap_rate"])
@pytest.mark.parametrize("value", [-0.1, 1.0, float("nan"), True])
def test_a_probability_outside_zero_one_is_refused(name, value):
    with pytest.raises(ValueError, match=name):
        Uncertainty(**{name: value})


def test_minigrid_rooms_takes_the_noise():
    env = MiniGridRooms(WORLD, uncertainty=Uncertainty(slip=0.5))
    env.reset(seed=0, options={"start": (1, 1)})
    slipped = [env.step(UP)[4]["slipped"] for _ in range(40)]
    assert any(slipped) and not all(slipped)


def test_minigrid_doors_close_and_open_on_schedule_as_in_rooms_env():
    """The same schedule and actions give the same observations in the MiniGrid world (its door tiles
    rebuilt) as in RoomsEnv, and a reset restores the first world."""
    wall = ((1, 1), (1, 2))
    changes = [{"step": 2, "close": wall}, {"step": 4, "open": wall}]
    actions = [STAY, RIGHT, LEFT, RIGHT, LEFT, RIGHT, LEFT]
    expected, _ = roll(Uncertainty(changes=changes), start=(1, 1), actions=actions)
    env = MiniGridRooms(WORLD, uncertainty=Uncertainty(changes=changes))
    for _ in range(2):  # twice: the reset must bring the door back
        observation, info = env.reset(seed=0, options={"start": (1, 1)})
        steps = [(observation, info)]
        for action in actions:
            observation, _, _, _, info = env.step(action)
            steps.append((observation, info))
        assert same(expected, steps)
    assert steps[3][1]["pose"] == (1, 2) and not steps[3][1]["moved"]

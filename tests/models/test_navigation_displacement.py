"""The improved agent carried while it explores (``displacement_filter``): noticed within a few steps, set
back to before the displacement, and its map with one state per room at the end.

The hard case of a kidnapping: carried into a room it has visited while its dead-reckoned room is a new one
(the usual case while it explores, since the frontier rule keeps it entering new rooms), the agent sees
nothing that contradicts dead reckoning at that step. Without the filter it learns the rooms it walks
through a second time at the wrong poses.
"""

import functools
from dataclasses import replace

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv
from aifgraph.envs.generate import random_world
from aifgraph.experiments.episode import cell_to_state
from aifgraph.experiments.scoring import map_errors, structure_learned
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED, NavigationConfig

SIZE = 14


@functools.lru_cache(maxsize=None)
def trial_setup(seed):
    """World, start, kidnapping step and a destination visited by then (drawn from the seed)."""
    world = random_world(SIZE, SIZE, 16, seed=seed)
    rng = np.random.default_rng(1000 + seed)
    start = world.rooms[int(rng.integers(world.n_rooms))]
    t_k = int(rng.integers(world.n_rooms // 4, 3 * world.n_rooms // 4))
    env = RoomsEnv(world)
    observation, info = env.reset(options={"start": start})
    scout = NavigationAgent(IMPROVED, seed=seed)
    visited = {start}
    for _ in range(t_k):
        observation, _, _, _, info = env.step(scout.step({**observation, "moved": info["moved"]}))
        visited.add(tuple(info["pose"]))
    visited.discard(tuple(info["pose"]))
    destination = sorted(visited)[int(rng.integers(len(visited)))]
    return world, start, t_k, destination


def run(config, seed, steps=None):
    """The kidnapping trial until the structure is learned (checked every 20 steps) or ``steps``."""
    world, start, t_k, destination = trial_setup(seed)
    env = RoomsEnv(world, kidnap={"step": t_k, "to": destination})
    observation, info = env.reset(options={"start": start})
    agent = NavigationAgent(config, seed=seed)
    record = {"statuses": [], "poses": [], "cells": [world.index(start)], "observations": [],
              "true": [tuple(start)]}
    for t in range(steps or 3 * world.n_rooms):
        record["observations"].append({**observation, "moved": info["moved"]})
        action = agent.step(record["observations"][-1])
        record["statuses"].append(agent.status)
        record["poses"].append(agent.pose)
        if steps is None and t > t_k and t % 20 == 0 and structure_learned(
                agent.model, cell_to_state(agent, world, start), world.successors):
            break
        observation, _, _, _, info = env.step(action)
        record["cells"].append(world.index(info["pose"]))
        record["true"].append(tuple(info["pose"]))
    return world, start, t_k, agent, record


@pytest.mark.parametrize("seed, within", [(0, 30), (1, None), (2, 30)])
def test_carried_into_a_visited_room_while_exploring_is_noticed_and_the_map_survives(seed, within):
    """Seeds 0 and 2: the agent walks on through rooms it knows and notices within 30 steps. Seed 1: carried
    to the edge of the explored part, it walks out of it at once, into rooms neither frame knows, and
    notices only when it comes back among known ones (after more than 30 steps); the map survives all the
    same, since the undo goes back to the onset (`benchmarks/kidnapping_scale.py` measures both on 50x50)."""
    world, start, t_k, agent, record = run(IMPROVED, seed)
    statuses = record["statuses"]
    assert all(status == "tracking" for status in statuses[:t_k])
    noticed = next(t for t in range(t_k, len(statuses)) if statuses[t] != "tracking")
    assert within is None or noticed - t_k <= within
    assert len(agent.displacements) == 1 and agent.displacements[0][1] <= t_k  # undone from the onset on
    true = record["true"][noticed]
    assert record["poses"][noticed] == (true[0] - start[0], true[1] - start[1])
    assert structure_learned(agent.model, cell_to_state(agent, world, start), world.successors)
    assert agent.model.num_states == world.n_rooms
    cells = record["cells"][:len(agent.believed_states)]
    errors = map_errors(agent.model, cells, agent.believed_states, world.successors)
    assert errors["rooms_mapped_twice"] == 0 and errors["false_edges"] == 0


def test_without_the_filter_the_same_kidnapping_maps_rooms_twice():
    world, start, t_k, agent, record = run(replace(IMPROVED, displacement_filter=False), 0, steps=500)
    assert all(status == "tracking" for status in record["statuses"][t_k:t_k + 30])
    assert agent.model.num_states > world.n_rooms


def test_undoing_a_displacement_sets_the_map_back_to_what_it_was_before_the_onset():
    """The map right after the undo equals, array for array, the map of an agent given the same first
    observations only, up to the onset (checkpoint, then the steps replayed)."""
    undone = {}

    class Watched(NavigationAgent):
        def _undo_displacement(self, index, step, offset):
            done = super()._undo_displacement(index, step, offset)
            if done:
                undone["arrays"] = self.model.to_arrays()
            return done

    seed = 1
    world, start, t_k, destination = trial_setup(seed)
    env = RoomsEnv(world, kidnap={"step": t_k, "to": destination})
    observation, info = env.reset(options={"start": start})
    agent, observations = Watched(IMPROVED, seed=seed), []
    while "arrays" not in undone:
        observations.append({**observation, "moved": info["moved"]})
        observation, _, _, _, info = env.step(agent.step(observations[-1]))
    onset = agent.displacements[0][1]
    assert onset < len(observations) - 1
    fresh = NavigationAgent(IMPROVED, seed=seed)
    for given in observations[:onset]:
        fresh.step(given)
    expected = fresh.model.to_arrays()
    assert set(expected) == set(undone["arrays"])
    for name, array in expected.items():
        np.testing.assert_array_equal(undone["arrays"][name], array, err_msg=name)


def test_exploring_without_a_displacement_never_finds_one():
    world = random_world(SIZE, SIZE, 16, seed=7)
    env = RoomsEnv(world)
    observation, info = env.reset(seed=7)
    agent = NavigationAgent(IMPROVED, seed=7)
    for _ in range(world.n_rooms + 100):
        observation, _, _, _, info = env.step(agent.step({**observation, "moved": info["moved"]}))
        assert agent.status == "tracking"
    assert agent.displacements == [] and agent.model.num_states == world.n_rooms


@pytest.mark.parametrize("changes", [dict(kidnap_detection=False), dict(certain_pose=False),
                                     dict(pose_tracking=True)])
def test_the_filter_needs_one_state_per_pose_and_no_slips(changes):
    with pytest.raises(ValueError, match="displacement_filter"):
        replace(IMPROVED, **changes)
    with pytest.raises(ValueError, match="displacement_filter_weight"):
        NavigationConfig(displacement_filter_weight=0.0)


@pytest.mark.parametrize("filtered", [True, False])
def test_on_a_saved_map_a_kidnapping_into_its_rooms_is_noticed(filtered):
    """A second session on the map of a first (``model=``, at the pose it ended at): the filter knows the
    map's visited rooms from the start, so being carried into one of them while exploring new rooms is
    noticed within 30 steps; without the filter it is not."""
    config = IMPROVED if filtered else replace(IMPROVED, displacement_filter=False)
    world = random_world(SIZE, SIZE, 16, seed=4)
    start = world.rooms[0]
    env = RoomsEnv(world)
    observation, info = env.reset(options={"start": start})
    first = NavigationAgent(config, seed=4)
    visited = {start}
    for _ in range(120):
        observation, _, _, _, info = env.step(first.step({**observation, "moved": info["moved"]}))
        visited.add(tuple(info["pose"]))
    first.step({**observation, "moved": info["moved"]})
    here = tuple(info["pose"])
    inside = [room for room in sorted(visited) if all((room[0] + dr, room[1] + dc) in visited
                                                        for dr in range(-2, 3) for dc in range(-2, 3))]
    destination = max(inside, key=lambda room: abs(room[0] - here[0]) + abs(room[1] - here[1]))
    carried = 10
    env = RoomsEnv(world, kidnap={"step": carried, "to": destination})
    observation, info = env.reset(options={"start": here})
    second = NavigationAgent(config, seed=5, model=first.model, pose=(here[0] - start[0], here[1] - start[1]))
    statuses = []
    for _ in range(carried + 30):
        action = second.step({**observation, "moved": info["moved"]})
        statuses.append(second.status)
        true = (info["pose"][0] - start[0], info["pose"][1] - start[1])
        if statuses[-1] != "tracking":
            break
        observation, _, _, _, info = env.step(action)
    assert all(status == "tracking" for status in statuses[:carried])
    if filtered:
        assert statuses[-1] != "tracking" and second.pose == true
    else:
        assert statuses[-1] == "tracking" and second.pose != true


@pytest.mark.parametrize("name", ["grid_3x3", "grid_3x3_alias", "grid_4x4", "grid_4x4_alias", "grid_t_maze",
                                  "grid_t_maze_alias", "grid_donut"])
def test_on_the_papers_worlds_the_filter_changes_no_step(name):
    """Without a displacement the filter never acts: ``IMPROVED`` with and without it take the same actions and
    have the same status at every step, past the point where the structure is learned."""
    from aifgraph.envs import named_world
    from aifgraph.experiments.episode import run_episode

    world = named_world(name)
    for seed in (0, 1):
        runs = [run_episode(RoomsEnv(world), NavigationAgent(config, seed=seed), max_steps=60,
                            start=world.rooms[seed], stop_when_learned=False)
                for config in (IMPROVED, replace(IMPROVED, displacement_filter=False))]
        assert runs[0].actions == runs[1].actions and runs[0].status == runs[1].status
        assert set(runs[0].status) == {"tracking"}

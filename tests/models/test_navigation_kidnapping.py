"""Confidence and kidnapping: a displaced agent notices, stops learning, re-localises on the true room, and its
map survives.

Kidnappings are the environments' own (``RoomsEnv(kidnap=...)``). Each scenario is placed once the map is
mostly built: from a run without kidnapping (the same seed gives the same run up to the kidnapping), the
first step at which the agent is back in a room it has visited, with at least two thirds of the rooms
discovered and not all; it is carried to the visited room farthest from there. Such a step exists only for
an agent that goes back over its tracks while exploring, so the scenarios use the agent that plans unlearnt
moves as self-loops (``unlearnt_moves="self-loop"``) by its policies alone (``seek_frontier=False``: the frontier
rule never goes back before every room is visited), which does; kidnapping itself does not depend on it.
``tests/models/test_navigation_scale.py`` kidnaps the default ``IMPROVED``.
"""

from dataclasses import dataclass, replace

import numpy as np
import pytest

from aifgraph.envs import RoomsEnv, named_world
from aifgraph.experiments.episode import cell_to_state, run_episode
from aifgraph.models.navigation.agent import LOST, RELOCALISED, TRACKING, NavigationAgent
from aifgraph.models.navigation.config import EXPLORER as EXPLORER_DEFAULT
from aifgraph.models.navigation.config import IMPROVED as IMPROVED_BASE

IMPROVED = replace(IMPROVED_BASE, unlearnt_moves="self-loop", seek_frontier=False)
EXPLORER = replace(EXPLORER_DEFAULT, unlearnt_moves="self-loop", seek_frontier=False)

WORLDS = ("grid_3x3", "grid_3x3_alias", "grid_4x4", "grid_4x4_alias", "grid_t_maze", "grid_t_maze_alias",
          "grid_donut")


def manhattan(a, b):
    return abs(a[0] - b[0]) + abs(a[1] - b[1])


def kidnapping_once_mostly_built(world, config, seed, start):
    """``(step, room)`` of the scenario described in the module docstring."""
    trace = run_episode(RoomsEnv(world), NavigationAgent(config, seed=seed), max_steps=600, start=start)
    cells = trace.poses
    for t in range(1, trace.steps_discovery):
        seen = set(cells[:t])
        if cells[t] in seen and 3 * len(seen) >= 2 * world.n_rooms:
            return t, max(sorted(seen), key=lambda room: manhattan(room, cells[t]))
    raise AssertionError("the run never comes back to a visited room once two thirds are discovered")


@dataclass
class Step:
    cell: tuple
    status: str
    margin: float
    pose: tuple | None
    state: int
    arrays: dict


def run_kidnapped(world, config, seed, start, kidnap, steps):
    env = RoomsEnv(world, kidnap=kidnap)
    agent = NavigationAgent(config, seed=seed)
    observation, info = env.reset(options={"start": start})
    record = []
    for _ in range(steps):
        action = agent.step({**observation, "moved": info["moved"]})
        record.append(Step(info["pose"], agent.status, agent.margin, agent.pose, int(np.argmax(agent.belief)),
                           agent.model.to_arrays()))
        observation, _, _, _, info = env.step(action)
    return agent, record


SCENARIOS = [("grid_3x3", 0, (0, 0)), ("grid_3x3", 1, (1, 1)), ("grid_3x3", 2, (2, 1)), ("grid_4x4", 0, (0, 0)),
             ("grid_4x4", 1, (2, 1))]


@pytest.fixture(scope="module", params=SCENARIOS, ids=[f"{w}-seed{s}" for w, s, _ in SCENARIOS])
def kidnapped(request):
    name, seed, start = request.param
    world = named_world(name)
    step, room = kidnapping_once_mostly_built(world, IMPROVED, seed, start)
    agent, record = run_kidnapped(world, IMPROVED, seed, start, {"step": step, "to": room}, step + 12)
    return world, start, step, agent, record


def test_the_kidnapping_is_noticed_at_once(kidnapped):
    _, _, step, _, record = kidnapped
    assert all(r.status == TRACKING for r in record[:step])
    assert record[step].status in (LOST, RELOCALISED)


def test_nothing_is_learnt_or_grown_until_relocalised(kidnapped):
    """While lost the map stays as it was before the kidnapping. On re-localising, the displacement filter
    may set it back to what it was before the first step by which the displacement may have happened (the
    kidnapping step, or earlier where the evidence cannot tell: everything since may have been learnt in the
    wrong frame); it does not when the room it re-localised in was first seen after that step."""
    _, _, step, agent, record = kidnapped
    back = next(t for t in range(step, len(record)) if record[t].status == RELOCALISED)
    undone = [onset for found, onset, _ in agent.displacements if found == back]
    assert len(undone) <= 1 and all(onset <= step for onset in undone)
    for t, reference in [*((t, step - 1) for t in range(step, back)), (back, (undone or [step])[0] - 1)]:
        for name, value in record[t].arrays.items():
            assert np.array_equal(value, record[reference].arrays[name]), (t, name)


def test_relocalisation_lands_on_the_true_room_and_tracking_stays_true(kidnapped):
    world, start, step, agent, record = kidnapped
    states = cell_to_state(agent, world, start)
    back = next(t for t in range(step, len(record)) if record[t].status == RELOCALISED)
    for r in record[back:]:
        assert r.status != LOST
        assert r.pose == (r.cell[0] - start[0], r.cell[1] - start[1])
        assert r.state == states[world.index(r.cell)]


@pytest.mark.parametrize("name, seed, start", SCENARIOS, ids=[f"{w}-seed{s}" for w, s, _ in SCENARIOS])
def test_after_a_kidnapping_the_map_is_intact_and_exploration_finishes(name, seed, start):
    world = named_world(name)
    step, room = kidnapping_once_mostly_built(world, IMPROVED, seed, start)
    agent = NavigationAgent(IMPROVED, seed=seed)
    trace = run_episode(RoomsEnv(world, kidnap={"step": step, "to": room}), agent, max_steps=600, start=start)
    assert trace.poses[step] == room
    assert trace.steps_structure is not None
    assert agent.model.num_states == world.n_rooms  # no spurious state grown
    states = cell_to_state(agent, world, start)
    assert sorted(states.tolist()) == list(range(world.n_rooms))


@pytest.mark.parametrize("name, seed, start", [SCENARIOS[1], SCENARIOS[2], SCENARIOS[3]],
                         ids=["grid_3x3-seed1", "grid_3x3-seed2", "grid_4x4-seed0"])
def test_without_the_displacement_prior_the_kidnapping_goes_unnoticed_and_corrupts_the_map(name, seed, start):
    """The paper's model (weight 0, and no displacement filter) in three of the scenarios: the belief stays on
    the dead-reckoned state, so the agent learns the room it was carried to at the wrong pose and grows rooms
    that do not exist."""
    world = named_world(name)
    config = replace(IMPROVED, displacement_weight=0.0, displacement_filter=False)
    step, room = kidnapping_once_mostly_built(world, config, seed, start)
    agent, record = run_kidnapped(world, config, seed, start, {"step": step, "to": room}, step + 40)
    assert all(r.status == TRACKING for r in record)
    assert agent.model.num_states > world.n_rooms


def test_a_room_matched_by_two_visited_rooms_keeps_the_agent_lost_until_a_move_tells_them_apart():
    """grid_4x4_alias: (1, 1) and (1, 2) are both colour 1 with four doors. Carried into one of them from a
    visited room away from both, the evidence fits both: the margin falls, and the agent is lost until the
    next rooms differ."""
    world = named_world("grid_4x4_alias")
    seed, start = 1, world.rooms[5]
    cells = run_episode(RoomsEnv(world), NavigationAgent(EXPLORER, seed=seed), max_steps=600, start=start).poses
    step = next(t for t in range(1, len(cells)) if {(1, 1), (1, 2)} <= set(cells[:t]) and cells[t] in cells[:t]
                and min(manhattan(cells[t], c) for c in ((1, 1), (1, 2))) > 1)
    agent, record = run_kidnapped(world, EXPLORER, seed, start, {"step": step, "to": (1, 1)}, step + 8)
    assert record[step].status == LOST and record[step].margin < EXPLORER.confidence_margin
    back = next(t for t in range(step, len(record)) if record[t].status == RELOCALISED)
    states = cell_to_state(agent, world, start)
    assert record[back].state == states[world.index(record[back].cell)]


@pytest.mark.parametrize("name", WORLDS)
def test_exploration_never_loses_confidence_and_runs_as_the_papers_model(name):
    """The displacement prior is small enough to change nothing in a run without kidnapping: every step
    tracks, and the actions are those of the paper's model (weight 0)."""
    world = named_world(name)
    runs = []
    for weight in (EXPLORER.displacement_weight, 0.0):
        agent = NavigationAgent(replace(EXPLORER, displacement_weight=weight), seed=3)
        runs.append(run_episode(RoomsEnv(world), agent, max_steps=600, start=world.rooms[-1]))
    assert set(runs[0].status) == {TRACKING}
    assert runs[0].actions == runs[1].actions

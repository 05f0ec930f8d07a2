"""The scoring, linear in the rooms and the states, against the dense computation it replaced, redone here by
brute force: the true tensor ``B_true[next, cell, action]`` built cell by cell from the layout (its colours and
walls, not ``World.successors``), the model's dense ``B``, and a loop over every entry.

On the named worlds, with random dense models (some holding the structure, some not) and with the real
navigation models of short episodes (``transition_entries``, the sparse export the scoring reads, also
checked entry by entry against the dense ``transition_tensor``)."""

from collections import Counter

import numpy as np
import pytest

from aifgraph.envs import WORLD_NAMES, RoomsEnv, named_world, random_world
from aifgraph.experiments.episode import cell_to_state
from aifgraph.experiments.scoring import (ScoringConfig, map_errors, most_frequent_state, structure_learned,
                                          true_transitions_believed)
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED, PAPER, ROBUST

THRESHOLD = ScoringConfig().threshold
N_ACTIONS = 5
OFFSETS = ((0, -1), (0, 1), (-1, 0), (1, 0), (0, 0))
"""LEFT, RIGHT, UP (row - 1), DOWN, STAY, as envs.world documents them."""


def dense_truth(world) -> np.ndarray:
    """``B_true[next, cell, action]`` from the layout: a move goes to the 4-adjacent cell when it is a room and
    no wall is listed between them; else (and for STAY) it stays."""
    rooms = [(r, c) for r in range(world.shape[0]) for c in range(world.shape[1]) if world.colours[r, c] >= 0]
    index = {cell: i for i, cell in enumerate(rooms)}
    walls = {frozenset(wall) for wall in world.walls}
    B = np.zeros((len(rooms), len(rooms), N_ACTIONS))
    for i, (r, c) in enumerate(rooms):
        for action in range(N_ACTIONS):
            target = (r + OFFSETS[action][0], c + OFFSETS[action][1])
            blocked = target not in index or frozenset(((r, c), target)) in walls
            B[i if blocked else index[target], i, action] = 1.0
    return B


def brute_probabilities(B, mapping, B_true) -> np.ndarray:
    n_cells = B_true.shape[1]
    out = np.zeros((n_cells, N_ACTIONS))
    for cell in range(n_cells):
        for action in range(N_ACTIONS):
            reached = int(np.flatnonzero(B_true[:, cell, action])[0])
            if mapping[cell] >= 0 and mapping[reached] >= 0:
                out[cell, action] = B[mapping[reached], mapping[cell], action]
    return out


def brute_learned(B, mapping, B_true) -> bool:
    if min(mapping) < 0 or len(set(mapping.tolist())) < len(mapping):
        return False
    return bool((brute_probabilities(B, mapping, B_true) >= THRESHOLD).all())


def brute_map_errors(B, cells, states, B_true) -> dict:
    seen = {}
    for cell, state in zip(cells, states):
        seen.setdefault(state, Counter())[cell] += 1
    room = {s: min(c for c in tally if tally[c] == max(tally.values())) for s, tally in seen.items()}
    twice = sum(1 for n in Counter(room.values()).values() if n >= 2)
    false_edges = 0
    for prev in room:
        for nxt in room:
            for action in range(N_ACTIONS):
                if B[nxt, prev, action] >= THRESHOLD and B_true[room[nxt], room[prev], action] != 1.0:
                    false_edges += 1
    return {"rooms_mapped_twice": twice, "false_edges": false_edges, "states_placed": len(room)}


def random_model(world, rng) -> tuple[np.ndarray, np.ndarray]:
    """A dense model over more states than rooms that holds the true structure on a random map of the rooms,
    with some columns spoiled (or the map broken) at random; and that map."""
    n = world.n_rooms
    n_states = n + int(rng.integers(0, 4))
    mapping = rng.permutation(n_states)[:n]
    B = rng.dirichlet(np.full(n_states, 0.3), size=(n_states, N_ACTIONS)).transpose(2, 0, 1)
    spoilt = (int(rng.integers(n)), int(rng.integers(N_ACTIONS))) if rng.random() < 0.5 else None
    for cell in range(n):
        for action in range(N_ACTIONS):
            weight = rng.choice([0.55, 0.2] if (cell, action) == spoilt else [1.0, 0.7, 0.6])
            column = (1 - weight) * B[:, mapping[cell], action]
            column[mapping[world.successors[cell, action]]] += weight
            B[:, mapping[cell], action] = column
    kind = rng.integers(4)
    if kind == 1:
        mapping[rng.integers(n)] = -1
    elif kind == 2 and n > 1:
        mapping[0] = mapping[1]
    return B, mapping


@pytest.mark.parametrize("name", WORLD_NAMES)
def test_random_dense_models_are_scored_as_the_dense_brute_force_scores_them(name):
    world = named_world(name)
    B_true = dense_truth(world)
    rng = np.random.default_rng(sum(map(ord, name)))
    outcomes = set()
    for _ in range(25):
        B, mapping = random_model(world, rng)
        expected = brute_probabilities(B, mapping, B_true) >= THRESHOLD
        np.testing.assert_array_equal(true_transitions_believed(B, mapping, world.successors), expected)
        learned = structure_learned(B, mapping, world.successors)
        assert learned == brute_learned(B, mapping, B_true)
        outcomes.add(learned)
        cells = rng.integers(world.n_rooms, size=40)
        states = rng.integers(B.shape[0], size=40)
        assert map_errors(B, cells, states, world.successors) == brute_map_errors(B, cells, states, B_true)
    assert outcomes == {True, False}  # both answers were exercised


@pytest.mark.parametrize("config", [PAPER, IMPROVED, ROBUST], ids=["paper", "improved", "robust"])
@pytest.mark.parametrize("name", ["grid_3x3_alias", "grid_4x4", "grid_t_maze"])
def test_the_navigation_models_of_an_episode_are_scored_as_their_dense_tensors_are(config, name):
    world = named_world(name)
    B_true = dense_truth(world)
    env = RoomsEnv(world)
    agent = NavigationAgent(config, seed=3)
    observation, info = env.reset(seed=3)
    start = tuple(info["pose"])
    cells, outcomes = [], []
    for t in range(35):
        action = agent.step({**observation, "moved": bool(info["moved"])})
        cells.append(world.index(tuple(info["pose"])))
        B = agent.model.transition_tensor()
        for p in (0.05, 0.3, 0.5, THRESHOLD, 1.0):
            nxt, prev, moves, probability = agent.model.transition_entries(p)
            assert sorted(zip(nxt, prev, moves)) == sorted(zip(*np.nonzero(B >= p))), f"step {t}, p {p}"
            np.testing.assert_array_equal(probability, B[nxt, prev, moves])
        mapping = cell_to_state(agent, world, start)
        np.testing.assert_array_equal(true_transitions_believed(agent.model, mapping, world.successors),
                                      brute_probabilities(B, mapping, B_true) >= THRESHOLD)
        outcomes.append(structure_learned(agent.model, mapping, world.successors))
        assert outcomes[-1] == brute_learned(B, mapping, B_true)
        states = list(agent.believed_states)
        assert (map_errors(agent.model, cells, states, world.successors)
                == brute_map_errors(B, cells, states, B_true))
        observation, _, _, _, info = env.step(action)
    assert outcomes[0] is False
    if config is not PAPER:  # the improved agents learn these worlds within 35 steps
        assert outcomes[-1] is True


def test_most_frequent_state_agrees_with_a_count_of_every_pair_on_a_long_random_record():
    rng = np.random.default_rng(0)
    cells, states = rng.integers(50, size=3000), rng.integers(400, size=3000)
    expected = np.full(60, -1)
    for cell in range(50):
        tally = Counter(states[cells == cell].tolist())
        expected[cell] = min(s for s in tally if tally[s] == max(tally.values()))
    np.testing.assert_array_equal(most_frequent_state(cells, states, 60), expected)


def test_the_dense_truth_of_this_test_is_the_worlds_successor_table():
    """The brute-force truth above is derived from the layout; on a random world with walls and void it
    agrees with ``World.successors``, which the scoring reads."""
    world = random_world(9, 11, 4, void_fraction=0.3, extra_walls=10, seed=2)
    B_true = dense_truth(world)
    np.testing.assert_array_equal(B_true.argmax(axis=0), world.successors)

"""An episode is scored in memory linear in the rooms: a 3,600-room world, walked by an agent that knows it,
is scored (discovery, structure, map errors) without any rooms x rooms table (the dense truth and model the
scoring used to build would be 518 MB each here)."""

import tracemalloc
from types import SimpleNamespace

import numpy as np

from aifgraph.envs import DOWN, RIGHT, STAY, UP, RoomsEnv, random_world
from aifgraph.experiments.episode import run_episode

SIDE = 60


class KnownWorldModel:
    """The true transitions of a world, in the navigation model's sparse export: state ``i`` is room ``i``."""

    def __init__(self, world):
        self.world = world
        self.num_states = world.n_rooms

    def transition_entries(self, min_probability):
        prev, action = np.meshgrid(np.arange(self.num_states), np.arange(5), indexing="ij")
        nxt = self.world.successors[prev, action]
        return nxt.ravel(), prev.ravel(), action.ravel(), np.ones(nxt.size)


class SnakeAgent:
    """Walks an open grid row by row (right along row 0, down, left along row 1, ...) from the corner, so that
    it visits every room in ``n - 1`` moves; believes the room it is in (its state is the room index)."""

    def __init__(self, world):
        self.world = world
        self.model = KnownWorldModel(world)
        self.last_plan = SimpleNamespace(first_action_neg_efe=np.zeros(5))
        self.pose = (0, 0)
        self.belief = None

    def step(self, observation):
        row, col = self.pose
        self.belief = np.zeros(self.model.num_states)
        self.belief[self.world.index(self.pose)] = 1.0
        cols = self.world.shape[1]
        if (row % 2 == 0 and col < cols - 1) or (row % 2 == 1 and col > 0):
            action = RIGHT if row % 2 == 0 else 0
        elif row < self.world.shape[0] - 1:
            action = DOWN
        else:
            action = STAY
        self.pose = self.world.move(self.pose, action)
        return action

    def belief_entropy(self):
        return 0.0

    def map_states(self):
        return {(row, col): self.world.index((row, col)) for row, col in self.world.rooms}


def test_a_3600_room_episode_is_scored_without_a_rooms_by_rooms_table():
    world = random_world(SIDE, SIDE, 16, seed=0)
    assert world.n_rooms == SIDE * SIDE and not world.walls
    tracemalloc.start()
    try:
        trace = run_episode(RoomsEnv(world), SnakeAgent(world), max_steps=2 * world.n_rooms, start=(0, 0))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert trace.steps_discovery == trace.steps_structure == world.n_rooms - 1
    assert trace.map_errors == {"rooms_mapped_twice": 0, "false_edges": 0, "states_placed": world.n_rooms}
    # the trace and one belief per step: about 3 MiB; a 3600 x 3600 float64 table alone is 99 MiB
    assert peak < 30 * 2**20, f"{peak / 2**20:.0f} MiB"
    assert UP not in trace.actions  # the walk is the snake it claims to be

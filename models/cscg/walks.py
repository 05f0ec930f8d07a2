"""Random walks in a world of rooms: the training data of the CSCG's classic experiments.

A walk of ``length`` steps chooses one of the four moves (LEFT, RIGHT, UP, DOWN) uniformly at every step,
bumping into walls (a blocked move leaves the agent where it is), and records the colour of each room. The
layout of George et al.'s 6x8 room with four observation values is :data:`ROOM_6X8`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from aifgraph.envs.world import MOVES, World

ROOM_6X8 = np.array(
    [
        [1, 2, 3, 0, 3, 1, 1, 1],
        [1, 1, 3, 2, 3, 2, 3, 1],
        [1, 1, 2, 0, 1, 2, 1, 0],
        [0, 2, 1, 1, 3, 0, 0, 2],
        [3, 3, 1, 0, 1, 0, 3, 0],
        [2, 1, 2, 3, 3, 3, 2, 0],
    ]
)
"""The rectangular room of the CSCG paper's introduction: 48 cells, observation values 0..3."""


class Walk(NamedTuple):
    """A recorded walk.

    Attributes:
        x: ``(length,)`` the colour observed at each step.
        a: ``(length,)`` the move taken after each observation (the last one is drawn but unused).
        rooms: ``(length,)`` the true room index (``World.rooms`` order) at each step.
    """

    x: np.ndarray
    a: np.ndarray
    rooms: np.ndarray


def random_walk(world: World, length: int, rng: np.random.Generator, start=None) -> Walk:
    """A uniformly random walk over the four moves (module docstring); ``start`` defaults to a random room."""
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    if length < 1:
        raise ValueError(f"length must be >= 1, got {length}")
    room = int(rng.integers(world.n_rooms)) if start is None else world.index(start)
    actions = np.asarray(MOVES)[rng.integers(len(MOVES), size=length)]
    rooms = np.empty(length, dtype=np.int64)
    for t in range(length):
        rooms[t] = room
        room = int(world.successors[room, actions[t]])
    colours = np.array([world.colour(cell) for cell in world.rooms])
    return Walk(colours[rooms], actions.astype(np.int64), rooms)

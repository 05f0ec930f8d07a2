"""A :class:`CellMap` as a breadth-first planner sees it (`planners.frontier.SparseGraph`): poses and moves.

States are canvas poses, ``state = (i * H + j) * 4 + heading`` on a ``(W, H)`` canvas. Moves are
:data:`POSE_MOVES`, ``0`` turn left, ``1`` turn right, ``2`` forward (into a passable cell: stood on, seen
standable, or a closed door, which the agent opens first). Targets are given as ``(W, H, 4)`` bools.
"""

from __future__ import annotations

import numpy as np

from aifgraph.envs.egocentric import FORWARD, HEADING_VECTORS, LEFT, RIGHT, TOGGLE, openable

from .cell_map import CellMap

POSE_MOVES = (0, 1, 2)
"""The graph's moves: turn left, turn right, forward."""
MINIGRID_ACTION = (LEFT, RIGHT, FORWARD)
"""MiniGrid's action for each of :data:`POSE_MOVES`."""


def through_doors(cell_map: CellMap, action: int) -> int:
    """MiniGrid's ``action`` as carried out from ``cell_map``'s last view: ``toggle`` in place of ``forward``
    when a closed door is ahead (a forward move into it, in the graph, is opening it and stepping in)."""
    return TOGGLE if action == FORWARD and openable(cell_map.ahead()) else action


class PoseGraph:
    """The poses of a :class:`CellMap` and how the moves join them (module docstring).

    Args:
        cell_map: the map (read once: the graph does not follow later changes).
        targets: ``(W, H, 4)`` bools, the target poses on the canvas.
    """

    num_actions = len(POSE_MOVES)
    moves = POSE_MOVES

    def __init__(self, cell_map: CellMap, targets: np.ndarray) -> None:
        targets = np.asarray(targets, dtype=bool)
        width, height = cell_map.shape
        if targets.shape != (width, height, 4):
            raise ValueError(f"targets must have shape ({width}, {height}, 4), got {targets.shape}")
        self.width, self.height = width, height
        self.num_states = width * height * 4
        self._passable = np.pad(cell_map.passable(), 1, constant_values=False)
        self._targets = targets.reshape(-1)

    def state(self, i: int, j: int, heading: int) -> int:
        """The state of canvas pose ``(i, j, heading)``."""
        return (i * self.height + j) * 4 + heading

    def pose(self, state: int) -> tuple[int, int, int]:
        """``(i, j, heading)`` of ``state``."""
        cell, heading = divmod(int(state), 4)
        return cell // self.height, cell % self.height, heading

    def successors(self, states: np.ndarray) -> np.ndarray:
        cell, heading = np.divmod(np.asarray(states, dtype=np.int64), 4)
        i, j = np.divmod(cell, self.height)
        left = cell * 4 + (heading - 1) % 4
        right = cell * 4 + (heading + 1) % 4
        ni, nj = i + HEADING_VECTORS[heading, 0], j + HEADING_VECTORS[heading, 1]
        forward = np.where(self._passable[ni + 1, nj + 1], (ni * self.height + nj) * 4 + heading, -1)
        return np.stack([left, right, forward], axis=1)

    def is_target(self, states: np.ndarray) -> np.ndarray:
        return self._targets[np.asarray(states, dtype=np.int64)]

    def preference(self, states: np.ndarray) -> np.ndarray:
        return np.zeros(len(states))

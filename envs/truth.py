"""Ground truth of a world beyond ``World.successors`` (the truth the scoring reads, linear in the rooms): the
dense transition tensor, for figures and tests of small worlds, and the graph of rooms."""

from __future__ import annotations

import networkx as nx
import numpy as np

from aifgraph.envs.world import N_ACTIONS, Cell, World

DENSE_ROOM_LIMIT = 4096
"""Largest world (in rooms) :func:`true_transitions` builds: its tensor is ``5 n**2`` floats (671 MB here)."""


def true_transitions(world: World) -> tuple[np.ndarray, list[Cell]]:
    """The true transition tensor and the room order of its axes: ``World.successors`` as a dense one-hot
    tensor (quadratic in the rooms, for figures and tests; the scoring reads ``successors`` itself).

    Returns:
        B: ``(n_rooms, n_rooms, N_ACTIONS)`` float64, ``B[next, cell, action] = P(next | cell, action)``, one-hot
            in ``next`` (each column ``B[:, cell, action]`` sums to 1). Blocked moves and STAY are self-loops.
        cells: ``cells[i]`` is the ``(row, col)`` of room index ``i`` (row-major over rooms, void skipped); the
            inverse is ``World.index``.

    Raises:
        ValueError: the world has more than :data:`DENSE_ROOM_LIMIT` rooms.
    """
    if not isinstance(world, World):
        raise TypeError(f"world must be a World, got {type(world).__name__}")
    n = world.n_rooms
    if n > DENSE_ROOM_LIMIT:
        raise ValueError(f"true_transitions of {n} rooms would take {5 * n * n * 8 / 2**30:.1f} GiB (at most "
                         f"{DENSE_ROOM_LIMIT} rooms): read World.successors, the same truth in {n} x 5 ints")
    B = np.zeros((n, n, N_ACTIONS))
    cell, action = np.meshgrid(np.arange(n), np.arange(N_ACTIONS), indexing="ij")
    B[world.successors, cell, action] = 1.0
    return B, list(world.rooms)


def room_graph(world: World) -> nx.Graph:
    """Undirected graph of the rooms, one edge per door; nodes are ``(row, col)`` cells with attributes
    ``colour`` (int) and ``index`` (room index)."""
    if not isinstance(world, World):
        raise TypeError(f"world must be a World, got {type(world).__name__}")
    graph = nx.Graph()
    for i, cell in enumerate(world.rooms):
        graph.add_node(cell, colour=world.colour(cell), index=i)
    for cell in world.rooms:
        graph.add_edges_from((cell, other) for other in world.neighbours(cell))
    return graph

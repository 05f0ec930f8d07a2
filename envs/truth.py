"""Ground truth of a world: its transition tensor and its graph of rooms."""

from __future__ import annotations

import networkx as nx
import numpy as np

from aifgraph.envs.world import N_ACTIONS, Cell, World


def true_transitions(world: World) -> tuple[np.ndarray, list[Cell]]:
    """The true transition tensor and the room order of its axes.

    Returns:
        B: ``(n_rooms, n_rooms, N_ACTIONS)`` float64, ``B[next, cell, action] = P(next | cell, action)``, one-hot
            in ``next`` (each column ``B[:, cell, action]`` sums to 1). Blocked moves and STAY are self-loops.
        cells: ``cells[i]`` is the ``(row, col)`` of room index ``i`` (row-major over rooms, void skipped); the
            inverse is ``World.index``.
    """
    if not isinstance(world, World):
        raise TypeError(f"world must be a World, got {type(world).__name__}")
    n = world.n_rooms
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

"""Scoring an agent's map of places against the truth of a MiniGrid world (`envs.cell_truth`).

The agent's frame is the true one shifted to its start (headings are MiniGrid's compass in both), so canvas cell
``(i, j)`` of its map is world cell ``(i - origin[0] + start[0], j - origin[1] + start[1])``. Each place stands
for the true room that holds most of its cells (none when it holds no room cell). Then:

- ``rooms_mapped_twice``: true rooms that two places or more stand for;
- ``false_edges``: exits of the agent's map between places that do not stand for two rooms a door joins;
- ``map_correct``: every true room has exactly one place, every place stands for a room, and the exits are
  exactly the true doors between rooms.
"""

from __future__ import annotations

import numpy as np

from aifgraph.envs.cell_truth import CellTruth
from aifgraph.models.cells import CellMap, PlaceMap


def places_in_world(place_map: PlaceMap, cell_map: CellMap, truth: CellTruth) -> np.ndarray:
    """``(W, H)`` ints over the true grid: the agent's place of each world cell (module docstring's frame), -1
    where it has none (for drawing the agent's map over the world)."""
    world = np.full(truth.room.shape, -1, dtype=np.int64)
    i, j = np.nonzero(place_map.cell_place >= 0)
    x, y = i - cell_map.origin[0] + truth.start[0], j - cell_map.origin[1] + truth.start[1]
    inside = (x >= 0) & (x < world.shape[0]) & (y >= 0) & (y < world.shape[1])
    world[x[inside], y[inside]] = place_map.cell_place[i[inside], j[inside]]
    return world


def place_map_errors(place_map: PlaceMap, cell_map: CellMap, truth: CellTruth) -> dict:
    """``{"map_correct", "rooms_mapped_twice", "false_edges", "places", "rooms_without_place"}`` (module
    docstring)."""
    i, j = np.nonzero(place_map.cell_place >= 0)
    x = i - cell_map.origin[0] + truth.start[0]
    y = j - cell_map.origin[1] + truth.start[1]
    width, height = truth.room.shape
    inside = (x >= 0) & (x < width) & (y >= 0) & (y < height)
    rooms = np.full(i.size, -1)
    rooms[inside] = truth.room[x[inside], y[inside]]
    places = place_map.cell_place[i, j]
    stands_for = {}
    for place in np.unique(places):
        held = rooms[(places == place) & (rooms >= 0)]
        stands_for[int(place)] = int(np.bincount(held).argmax()) if held.size else -1
    per_room = np.bincount([r for r in stands_for.values() if r >= 0], minlength=truth.n_rooms)
    mapped_edges = {tuple(sorted((stands_for.get(a, -1), stands_for.get(b, -1)))) for a, b in place_map.exits()}
    false_edges = sum(1 for a, b in place_map.exits()
                      if tuple(sorted((stands_for.get(a, -1), stands_for.get(b, -1)))) not in truth.room_edges)
    correct = (bool((per_room == 1).all()) and all(r >= 0 for r in stands_for.values())
               and false_edges == 0 and mapped_edges == set(truth.room_edges))
    return {"map_correct": correct, "rooms_mapped_twice": int((per_room > 1).sum()), "false_edges": int(false_edges),
            "places": len(stands_for), "rooms_without_place": int((per_room == 0).sum())}

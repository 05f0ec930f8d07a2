"""Cutting a grid of cells into places at its doorways: the geometry the scorer's truth (`envs.cell_truth`) and
an agent's own map (`models.cells.places`) share.

Arrays are ``(W, H)`` bools indexed ``[x, y]``, 4-neighbours throughout.

- A *doorway* is a door cell, or an *opening*: a traversable cell with non-traversable cells on both sides
  along one axis and traversable ones on both sides along the other (a gap one cell wide in a wall).
- *Places* are the 4-connected components of the traversable cells that are not doorways. A group of
  adjacent doorways that touches one place only belongs to that place; one that touches several joins each
  pair of them (an edge of the place graph).
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

FOUR_NEIGHBOURS = ndimage.generate_binary_structure(2, 1)


def openings(traversable: np.ndarray) -> np.ndarray:
    """Traversable cells walled on both sides along one axis and open on both sides along the other."""
    padded = np.pad(traversable, 1, constant_values=False)
    west, east = padded[:-2, 1:-1], padded[2:, 1:-1]
    north, south = padded[1:-1, :-2], padded[1:-1, 2:]
    across_x = ~west & ~east & north & south
    across_y = ~north & ~south & west & east
    return traversable & (across_x | across_y)


def cut_into_places(traversable: np.ndarray, doors: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                          frozenset[tuple[int, int]]]:
    """``(place, joining, edges)`` of the traversable cells, cut at doors (``doors``, bools) and openings.

    Returns:
        place: ``(W, H)`` ints, the place of each cell (``0 .. n - 1``), -1 on cells that are not traversable
            and on the doorways that join places.
        joining: ``(W, H)`` bools, the doorway cells that join two places or more.
        edges: pairs ``(a, b)``, ``a < b``, of places joined by a doorway group.
    """
    traversable = np.asarray(traversable, dtype=bool)
    doorway = traversable & (np.asarray(doors, dtype=bool) | openings(traversable))
    labels, _ = ndimage.label(traversable & ~doorway, structure=FOUR_NEIGHBOURS)
    place = labels - 1
    groups, _ = ndimage.label(doorway, structure=FOUR_NEIGHBOURS)
    padded = np.pad(place, 1, constant_values=-1)
    x, y = np.nonzero(doorway)
    group = groups[x, y]
    touching = np.concatenate([padded[x + 1 + dx, y + 1 + dy] for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))])
    span = max(int(place.max()) + 1, 1)
    keys = np.unique((np.tile(group, 4) * span + touching)[touching >= 0])  # (group, place), in order
    touched: dict[int, list[int]] = {}
    for g, p in zip(*(part.tolist() for part in np.divmod(keys, span))):  # each group's places, ascending
        touched.setdefault(g, []).append(p)
    only = np.full(int(groups.max()) + 1, -1, dtype=place.dtype)  # a group's one place, -1 where it has none
    joins = np.zeros(only.size, dtype=bool)  # or two or more
    edges = set()
    for g, places in touched.items():
        if len(places) == 1:
            only[g] = places[0]
        else:
            joins[g] = True
            edges.update((a, b) for i, a in enumerate(places) for b in places[i + 1:])
    place[x, y] = np.where(only[group] >= 0, only[group], place[x, y])
    joining = np.zeros_like(doorway)
    joining[x, y] = joins[group]
    return place, joining, frozenset(edges)

"""The place level: the agent's map of cells cut into places at doorways, each place known by where it is and
what it looks like, and the exits between them.

At each step the passable cells of the :class:`CellMap` are cut into places at their doors and one-cell gaps
(`envs.grid_regions`; a goal counts as floor, a cell never seen as a wall). A place found now is *recognised* as
the known place whose cells it covers most (its dead-reckoned position: rooms that look alike are told apart by
where they are); a place found now that covers no known place is new, and one that covers two known places (an
opening seen late) keeps the older identity and absorbs the other. A known place split in two keeps its
identity in the larger part.

Each place's appearance is the floor code ``(object type, colour)`` most of its cells show; a known place whose
appearance changes is a *conflict* (the view contradicts the pose: :attr:`PlaceMap.conflicts`). Identities are
ints from 0 in the order places were first found; :meth:`PlaceMap.exits` gives the pairs of places a doorway
joins.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from aifgraph.envs.egocentric import DOOR, GOAL
from aifgraph.envs.grid_regions import FOUR_NEIGHBOURS, cut_into_places
from aifgraph.envs.world import DOWN, LEFT, RIGHT, UP

from .cell_map import CellMap


class PlaceMap:
    """The places of one agent's map, kept over the steps (module docstring).

    Attributes:
        cell_place: ``(W, H)`` ints on the cell map's canvas, each cell's place identity, -1 elsewhere.
        appearance: each place's floor code, ``object type * 256 + colour``.
        merged: how many times a known place was absorbed by another.
        conflicts: known places whose appearance changed.
    """

    def __init__(self) -> None:
        self.cell_place = np.full((0, 0), -1, dtype=np.int64)
        self._edges: frozenset[tuple[int, int]] = frozenset()
        self._origin = (0, 0)
        self._next = 0
        self.merged = 0
        self.conflicts = 0
        self.appearance: dict[int, int] = {}
        self._revision = -1
        self._joining = np.zeros((0, 0), dtype=bool)
        self._doorways: list[tuple[np.ndarray, frozenset[int]]] | None = None

    def update(self, cell_map: CellMap) -> None:
        """Cut ``cell_map`` into places again and carry the identities over (nothing to do when no cell of the
        map changed since the last update)."""
        if cell_map.revision == self._revision and self.cell_place.shape == cell_map.shape:
            return
        self._revision = cell_map.revision
        previous = self._on_canvas(cell_map)
        kind = cell_map.code[..., 0]
        place, self._joining, edges = cut_into_places(cell_map.passable() | (kind == GOAL), kind == DOOR)
        self._doorways = None
        count = int(place.max()) + 1
        identity = np.full(count, -1, dtype=np.int64)
        overlap = np.zeros((count, self._next), dtype=np.int64)
        both = (place >= 0) & (previous >= 0)
        np.add.at(overlap, (place[both], previous[both]), 1)
        for known in np.flatnonzero(overlap.any(axis=0)):  # ascending: where two meet, the older keeps its name
            part = int(np.argmax(overlap[:, known]))  # a known place split in two lives on in its larger part
            if identity[part] < 0:
                identity[part] = known
            else:
                self.merged += 1
        for found in np.flatnonzero(identity < 0):
            identity[found] = self._next
            self._next += 1
        appearance = _appearances(place, cell_map.code, identity)
        self.conflicts += sum(1 for k, code in appearance.items() if self.appearance.get(k, code) != code)
        self.appearance = {**self.appearance, **appearance}
        self.cell_place = np.where(place >= 0, identity[np.maximum(place, 0)], -1)
        self._edges = frozenset(tuple(sorted((int(identity[a]), int(identity[b])))) for a, b in edges)
        self._origin = cell_map.origin

    def _on_canvas(self, cell_map: CellMap) -> np.ndarray:
        """The identities kept from the last update, moved onto ``cell_map``'s canvas (it may have grown)."""
        width, height = cell_map.shape
        moved = np.full((width, height), -1, dtype=np.int64)
        if self.cell_place.size:
            dx, dy = cell_map.origin[0] - self._origin[0], cell_map.origin[1] - self._origin[1]
            old_w, old_h = self.cell_place.shape
            moved[dx:dx + old_w, dy:dy + old_h] = self.cell_place
        return moved

    @property
    def places(self) -> np.ndarray:
        """The identities of the places on the map now, ascending."""
        found = np.unique(self.cell_place)
        return found[found >= 0]

    def exits(self) -> frozenset[tuple[int, int]]:
        """Pairs ``(a, b)``, ``a < b``, of places a doorway joins."""
        return self._edges

    def exits_of(self, place: int) -> dict[int, tuple[np.ndarray, int]]:
        """The exits of ``place`` by compass side: ``{move: (cells, other)}`` with ``move`` one of the room
        level's ``LEFT, RIGHT, UP, DOWN`` (``-x, +x, -y, +y``), ``cells`` ``(k, 2)`` the canvas cells of the
        doorway and ``other`` the place it leads to. The side is where the doorway lies beyond the place's
        bounding box (the nearest side when it lies within); of two doorways on one side, the one met first
        in canvas order."""
        cells = self.cell_place == place
        if not cells.any():
            return {}
        xs, ys = np.nonzero(cells)
        found: dict[int, tuple[np.ndarray, int]] = {}
        for door, around in self._doorway_groups():
            if place not in around or len(around) < 2:
                continue
            other = min(around - {place})
            gx, gy = door.mean(axis=0)
            beyond = {LEFT: xs.min() - gx, RIGHT: gx - xs.max(), UP: ys.min() - gy, DOWN: gy - ys.max()}
            move = max(beyond, key=lambda m: (beyond[m], -m))
            found.setdefault(move, (door, other))
        return found

    def _doorway_groups(self) -> list[tuple[np.ndarray, frozenset[int]]]:
        """Each doorway group of the map (4-connected doorway cells) in canvas order: its cells ``(k, 2)`` and
        the places next to it; computed once per update."""
        if self._doorways is None:
            groups, _ = ndimage.label(self._joining, structure=FOUR_NEIGHBOURS)
            cells = np.argwhere(groups > 0)  # in canvas order
            labels = groups[cells[:, 0], cells[:, 1]]
            order = np.argsort(labels, kind="stable")
            cells, labels = cells[order], labels[order]
            padded = np.pad(self.cell_place, 1, constant_values=-1)
            self._doorways = []
            for door in np.split(cells, np.flatnonzero(np.diff(labels)) + 1) if cells.size else []:
                around = frozenset(int(padded[x + 1 + dx, y + 1 + dy]) for x, y in door
                                   for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))) - {-1}
                self._doorways.append((door, around))
        return self._doorways

    def place_at(self, i: int, j: int) -> int:
        """The place of canvas cell ``(i, j)`` (-1: none, e.g. a doorway between places)."""
        return int(self.cell_place[i, j])


def _appearances(place: np.ndarray, code: np.ndarray, identity: np.ndarray) -> dict[int, int]:
    """``{identity[p]: floor code}`` of each place ``p`` of ``place`` ``(W, H)`` (-1: none) that has a cell
    other than a door: the code ``object type * 256 + colour`` of ``code`` ``(W, H, 3)`` most of those cells
    show (of equally many, the smallest)."""
    cells = (place >= 0) & (code[..., 0] != DOOR)
    floor = code[..., 0].astype(np.int64)[cells] * 256 + code[..., 1][cells]
    span = int(floor.max()) + 1 if floor.size else 1
    pairs, counts = np.unique(place[cells] * span + floor, return_counts=True)
    owners, codes = np.divmod(pairs, span)
    order = np.lexsort((codes, -counts, owners))  # by place, then most cells, then smallest code
    first = order[np.r_[True, np.diff(owners[order]) != 0]] if order.size else order
    return {int(identity[owners[k]]): int(codes[k]) for k in first}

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
        self._box: dict[int, tuple[int, int, int, int]] | None = None

    def update(self, cell_map: CellMap) -> None:
        """Cut ``cell_map`` into places again and carry the identities over (nothing to do when no cell of the
        map changed since the last update)."""
        if cell_map.revision == self._revision and self.cell_place.shape == cell_map.shape:
            return
        self._revision = cell_map.revision
        previous = self._on_canvas(cell_map)
        kind = cell_map.code[..., 0]
        place, self._joining, edges = cut_into_places(cell_map.passable() | (kind == GOAL), kind == DOOR)
        self._doorways = self._box = None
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
        box = self._boxes().get(place)
        if box is None:
            return {}
        low_x, high_x, low_y, high_y = box
        found: dict[int, tuple[np.ndarray, int]] = {}
        for door, around in self._doorway_groups():
            if place not in around or len(around) < 2:
                continue
            other = min(around - {place})
            gx, gy = door.mean(axis=0)
            beyond = {LEFT: low_x - gx, RIGHT: gx - high_x, UP: low_y - gy, DOWN: gy - high_y}
            move = max(beyond, key=lambda m: (beyond[m], -m))
            found.setdefault(move, (door, other))
        return found

    def _boxes(self) -> dict[int, tuple[int, int, int, int]]:
        """Each place's bounding box on the canvas, ``{place: (low x, high x, low y, high y)}``; computed once
        per update."""
        if self._box is None:
            xs, ys = np.nonzero(self.cell_place >= 0)
            owner = self.cell_place[xs, ys]
            size = int(owner.max()) + 1 if owner.size else 0
            low_x, low_y = np.full(size, np.iinfo(np.int64).max), np.full(size, np.iinfo(np.int64).max)
            high_x, high_y = np.full(size, -1), np.full(size, -1)
            np.minimum.at(low_x, owner, xs)
            np.minimum.at(low_y, owner, ys)
            np.maximum.at(high_x, owner, xs)
            np.maximum.at(high_y, owner, ys)
            self._box = {int(p): (int(low_x[p]), int(high_x[p]), int(low_y[p]), int(high_y[p]))
                         for p in np.flatnonzero(high_x >= 0)}
        return self._box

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
            x, y = cells[:, 0] + 1, cells[:, 1] + 1
            next_to = np.stack([padded[x + dx, y + dy] for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1))], axis=1)
            span = int(self.cell_place.max()) + 2
            keys = np.unique(np.repeat(labels, 4) * span + next_to.ravel() + 1)  # (label, place + 1), in order
            label_of, place_of = np.divmod(keys, span)
            around: dict[int, set[int]] = {}
            for label, place in zip(label_of.tolist(), (place_of - 1).tolist()):
                if place >= 0:  # -1: no place there
                    around.setdefault(label, set()).add(place)
            starts = np.r_[0, np.flatnonzero(np.diff(labels)) + 1] if cells.size else []
            self._doorways = [(door, frozenset(around.get(int(labels[start]), ())))
                              for start, door in zip(starts, np.split(cells, starts[1:]) if cells.size else [])]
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

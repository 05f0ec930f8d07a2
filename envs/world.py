"""A world of coloured rooms: which cells are rooms, their colours, and how the five actions move between them.

Conventions used everywhere in `envs`:

- A cell is a ``(row, col)`` pair of ints; row 0 is the top row.
- Actions are ``LEFT=0, RIGHT=1, UP=2, DOWN=3, STAY=4``; UP is ``row - 1``.
- Rooms are indexed ``0 .. n_rooms - 1`` in row-major order over the room cells only (void skipped);
  ``World.rooms[i]`` is the cell of room ``i`` and ``World.index(cell)`` the inverse.
- Two 4-adjacent rooms are joined by a door unless a wall between them is listed in ``World.walls``.
  The border and void cells are walls. A blocked move, and STAY, leave the agent where it is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Iterable

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

LEFT, RIGHT, UP, DOWN, STAY = 0, 1, 2, 3, 4
N_ACTIONS = 5
ACTION_NAMES = ("LEFT", "RIGHT", "UP", "DOWN", "STAY")
MOVES = (LEFT, RIGHT, UP, DOWN)
"""The four moves that can be blocked, in the order of every door mask."""
OFFSETS = {LEFT: (0, -1), RIGHT: (0, 1), UP: (-1, 0), DOWN: (1, 0), STAY: (0, 0)}
"""``(d_row, d_col)`` of each action."""
VOID = -1
"""Colour value of a void cell in ``World.colours``."""

Cell = tuple[int, int]
Wall = tuple[Cell, Cell]


@dataclass(frozen=True, eq=False, repr=False)
class World:
    """A grid of rooms; each room has a floor colour, void cells are solid.

    Args:
        colours: ``(rows, cols)`` integers, the colour of each room (``>= 0``) or ``VOID`` (``-1``).
        walls: pairs of 4-adjacent room cells with no door between them; order within a pair is free.
        name: a label for printing and figures; not part of equality.

    Attributes (derived):
        rooms: the room cells in row-major order; position ``i`` is room index ``i``.
        n_rooms, n_colours: number of rooms; ``1 + the largest colour`` (colour indices are
            ``0 .. n_colours - 1``; a layout need not use every index).
        successors: ``(n_rooms, N_ACTIONS)`` ints, ``successors[i, a]`` = index of the room reached from room
            ``i`` by action ``a`` (``i`` itself when the move is blocked, and for STAY).

    Raises:
        TypeError: ``colours`` is not a 2-D array of integers.
        ValueError: a colour below -1, no room at all, a wall that does not separate two adjacent rooms, or
            rooms that are not all connected through doors.
    """

    colours: np.ndarray
    walls: frozenset[Wall] = frozenset()
    name: str = ""
    rooms: tuple[Cell, ...] = field(init=False)
    successors: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        colours = _as_colour_grid(self.colours)
        walls = frozenset(_normalised_wall(wall) for wall in self.walls)
        for a, b in sorted(walls):
            problem = wall_problem(colours, a, b)
            if problem is not None:
                raise ValueError(f"walls: wall between {a} and {b}: {problem}")
        rooms, successors = _room_table(colours, walls)
        lost = _first_unreachable(successors)
        if lost is not None:
            raise ValueError(f"rooms not all connected: room {rooms[lost]} cannot be reached from room {rooms[0]}")
        object.__setattr__(self, "colours", colours)
        object.__setattr__(self, "walls", walls)
        object.__setattr__(self, "rooms", rooms)
        object.__setattr__(self, "successors", successors)
        object.__setattr__(self, "_index", {cell: i for i, cell in enumerate(rooms)})

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, World):
            return NotImplemented
        return np.array_equal(self.colours, other.colours) and self.walls == other.walls

    def __repr__(self) -> str:
        label = f"{self.name!r}, " if self.name else ""
        rows, cols = self.shape
        return f"World({label}{rows}x{cols}, {self.n_rooms} rooms, {self.n_colours} colours, {len(self.walls)} walls)"

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)`` of the grid, void included."""
        return self.colours.shape

    @property
    def n_rooms(self) -> int:
        return len(self.rooms)

    @property
    def n_colours(self) -> int:
        return int(self.colours.max()) + 1

    def is_room(self, cell: Cell) -> bool:
        """True when ``cell`` is inside the grid and not void."""
        return cell in self._index

    def index(self, cell: Cell) -> int:
        """Room index of ``cell`` (row-major over rooms); ValueError if it is not a room."""
        return self._index[self.check_room(cell, "cell")]

    def colour(self, cell: Cell) -> int:
        """Floor colour of the room at ``cell``."""
        return int(self.colours[self.check_room(cell, "cell")])

    def move(self, cell: Cell, action: int) -> Cell:
        """The room reached from ``cell`` by ``action``; ``cell`` itself when blocked or for STAY."""
        return self.rooms[self.successors[self.index(cell), _checked_action(action)]]

    def open_moves(self, cell: Cell) -> np.ndarray:
        """``(4,)`` bools, whether LEFT, RIGHT, UP, DOWN (in that order) go through a door from ``cell``."""
        i = self.index(cell)
        return self.successors[i, list(MOVES)] != i

    def neighbours(self, cell: Cell) -> list[Cell]:
        """The rooms joined to ``cell`` by a door, in the order LEFT, RIGHT, UP, DOWN."""
        i = self.index(cell)
        return [self.rooms[j] for j in self.successors[i, list(MOVES)] if j != i]

    def check_room(self, cell: object, argument: str) -> Cell:
        """``cell`` as a ``(row, col)`` tuple of ints, or ValueError naming ``argument`` if it is not a room."""
        try:
            row, col = (int(v) for v in cell)  # type: ignore[union-attr]
        except (TypeError, ValueError):
            raise ValueError(f"{argument} must be a (row, col) pair of ints, got {cell!r}") from None
        if (row, col) not in self._index:
            raise ValueError(f"{argument} {(row, col)} is not a room of this {self.shape[0]}x{self.shape[1]} world")
        return row, col


def wall_problem(colours: np.ndarray, a: Cell, b: Cell) -> str | None:
    """Why a wall between cells ``a`` and ``b`` of ``colours`` is invalid, or None when it is valid."""
    rows, cols = colours.shape
    for cell in (a, b):
        if not (0 <= cell[0] < rows and 0 <= cell[1] < cols):
            return f"{cell} is outside the {rows}x{cols} grid"
        if colours[cell] == VOID:
            return f"{cell} is void, not a room"
    if abs(a[0] - b[0]) + abs(a[1] - b[1]) != 1:
        return "the cells are not adjacent"
    return None


def unreachable_room(colours: np.ndarray, walls: Iterable[Wall]) -> Cell | None:
    """The first room (row-major) not connected by doors to the first room, or None when all are connected.

    ``colours`` and ``walls`` must already be valid on their own (see `wall_problem`).
    """
    rooms, successors = _room_table(colours, frozenset(_normalised_wall(w) for w in walls))
    lost = _first_unreachable(successors)
    return None if lost is None else rooms[lost]


def _as_colour_grid(colours: object) -> np.ndarray:
    grid = np.array(colours)
    if grid.ndim != 2 or not np.issubdtype(grid.dtype, np.integer):
        raise TypeError(f"colours must be a 2-D array of integers, got dtype {grid.dtype} and shape {grid.shape}")
    if grid.size and grid.min() < VOID:
        raise ValueError(f"colours must be >= 0 for a room or {VOID} for void, got {grid.min()}")
    if not (grid >= 0).any():
        raise ValueError("colours has no room (every cell is void)")
    grid = grid.astype(np.int64)
    grid.setflags(write=False)
    return grid


def _normalised_wall(wall: object) -> Wall:
    try:
        a, b = wall  # type: ignore[misc]
        a = (int(a[0]), int(a[1]))
        b = (int(b[0]), int(b[1]))
    except (TypeError, ValueError, IndexError):
        raise ValueError(f"walls must hold pairs of (row, col) cells, got {wall!r}") from None
    return (a, b) if a <= b else (b, a)


def _room_table(colours: np.ndarray, walls: frozenset[Wall]) -> tuple[tuple[Cell, ...], np.ndarray]:
    """Room cells in row-major order and the ``(n_rooms, N_ACTIONS)`` successor table."""
    is_room = colours >= 0
    index = np.full(colours.shape, -1, dtype=np.int64)
    index[is_room] = np.arange(int(is_room.sum()))
    padded = np.pad(index, 1, constant_values=-1)
    rows, cols = colours.shape
    own = index[is_room]
    successors = np.repeat(own[:, None], N_ACTIONS, axis=1)
    for action in MOVES:
        d_row, d_col = OFFSETS[action]
        target = padded[1 + d_row : 1 + d_row + rows, 1 + d_col : 1 + d_col + cols][is_room]
        successors[:, action] = np.where(target >= 0, target, own)
    for a, b in walls:
        d_row, d_col = b[0] - a[0], b[1] - a[1]
        toward_b = next(m for m in MOVES if OFFSETS[m] == (d_row, d_col))
        toward_a = next(m for m in MOVES if OFFSETS[m] == (-d_row, -d_col))
        successors[index[a], toward_b] = index[a]
        successors[index[b], toward_a] = index[b]
    successors.setflags(write=False)
    rooms = tuple((int(r), int(c)) for r, c in zip(*np.nonzero(is_room)))
    return rooms, successors


def _first_unreachable(successors: np.ndarray) -> int | None:
    n = successors.shape[0]
    source = np.repeat(np.arange(n), len(MOVES))
    target = successors[:, list(MOVES)].ravel()
    adjacency = coo_matrix((np.ones(source.size), (source, target)), shape=(n, n))
    _, labels = connected_components(adjacency, directed=False)
    lost = np.flatnonzero(labels != labels[0])
    return int(lost[0]) if lost.size else None


def _checked_action(action: object) -> int:
    if isinstance(action, (bool, np.bool_)) or not isinstance(action, (int, np.integer)):
        raise TypeError(f"action must be an int in 0..{N_ACTIONS - 1} {ACTION_NAMES}, got {action!r}")
    if not 0 <= action < N_ACTIONS:
        raise ValueError(f"action must be in 0..{N_ACTIONS - 1} {ACTION_NAMES}, got {action}")
    return int(action)

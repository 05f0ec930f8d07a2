"""The text format of a world, and its parser.

A layout is one line per grid row, cells separated by whitespace; each cell is a non-negative integer (the
room's floor colour, below `envs.palette.MAX_COLOURS`) or ``#`` (void). ``;`` starts a comment; blank lines
are skipped. After a line that reads ``walls``, each line ``r1,c1 r2,c2`` blocks the door between two
adjacent rooms (0-based row, col). Every other pair of adjacent rooms is joined by a door. Example::

    ; four rooms; the top two are not joined directly
    0 1
    2 3
    walls
    0,0 0,1

Errors are `LayoutError` (a ValueError) with 1-based
``line`` and ``column``.
"""

from __future__ import annotations

import re

import numpy as np

from aifgraph.envs.palette import MAX_COLOURS
from aifgraph.envs.world import VOID, Cell, World, unreachable_room, wall_problem

VOID_TOKEN = "#"
COMMENT = ";"
WALLS_HEADER = "walls"
_TOKEN = re.compile(r"\S+")
_COLOUR = re.compile(r"[0-9]+")
_CELL = re.compile(r"([0-9]+),([0-9]+)")


class LayoutError(ValueError):
    """A layout text that cannot be read; ``line`` and ``column`` are 1-based (column None: whole line)."""

    def __init__(self, line: int, column: int | None, message: str) -> None:
        where = f"line {line}" if column is None else f"line {line}, column {column}"
        super().__init__(f"{where}: {message}")
        self.line = line
        self.column = column


def parse_layout(text: str, name: str = "") -> World:
    """Read a layout (format in the module docstring) into a `World` called ``name``.

    Raises:
        TypeError: ``text`` is not a string.
        LayoutError: ragged rows, an unknown token, a colour of ``MAX_COLOURS`` or more, no room, a malformed or invalid wall line, or rooms that
            are not all connected; the message starts with ``line L, column C``.
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be a layout string, got {type(text).__name__}")
    rows: list[list[int]] = []
    positions: dict[Cell, tuple[int, int]] = {}
    walls: dict[tuple[Cell, Cell], tuple[int, int]] = {}
    first_row_line = None
    in_walls = False
    for line_no, raw in enumerate(text.splitlines(), start=1):
        content = raw.split(COMMENT, 1)[0]
        tokens = [(m.group(), m.start() + 1) for m in _TOKEN.finditer(content)]
        if not tokens:
            continue
        if len(tokens) == 1 and tokens[0][0] == WALLS_HEADER:
            if in_walls:
                raise LayoutError(line_no, tokens[0][1], f"a second '{WALLS_HEADER}' line")
            in_walls = True
        elif in_walls:
            wall = _parse_wall(tokens, line_no)
            if wall in walls:
                raise LayoutError(line_no, tokens[0][1], f"the same wall was already given on line {walls[wall][0]}")
            walls[wall] = (line_no, tokens[0][1])
        else:
            row = _parse_row(tokens, line_no, len(rows), positions)
            if rows and len(row) != len(rows[0]):
                width = len(rows[0])
                column = tokens[width][1] if len(row) > width else len(content.rstrip()) + 1
                raise LayoutError(
                    line_no, column, f"ragged rows: this row has {len(row)} cells, the first row has {width}"
                )
            first_row_line = first_row_line or line_no
            rows.append(row)
    if not rows:
        raise LayoutError(1, None, "no grid rows (expected rows of integers and '#')")
    colours = np.array(rows, dtype=np.int64)
    if not (colours >= 0).any():
        raise LayoutError(first_row_line, None, "no room: every cell is void ('#')")
    for (a, b), (line_no, column) in walls.items():
        problem = wall_problem(colours, a, b)
        if problem is not None:
            raise LayoutError(line_no, column, f"wall between {a} and {b}: {problem}")
    lost = unreachable_room(colours, walls)
    if lost is not None:
        line_no, column = positions[lost]
        first = next(cell for cell in positions if colours[cell] >= 0)
        raise LayoutError(
            line_no, column, f"rooms not all connected: room {lost} cannot be reached from room {first}"
        )
    return World(colours, frozenset(walls), name=name)


def format_layout(world: World) -> str:
    """The layout text of ``world``; ``parse_layout(format_layout(w)) == w``."""
    width = max(len(str(world.n_colours - 1)), len(VOID_TOKEN))
    lines = [
        " ".join((VOID_TOKEN if v == VOID else str(v)).rjust(width) for v in row) for row in world.colours.tolist()
    ]
    if world.walls:
        lines.append(WALLS_HEADER)
        lines += [f"{a[0]},{a[1]} {b[0]},{b[1]}" for a, b in sorted(world.walls)]
    return "\n".join(lines) + "\n"


def _parse_row(
    tokens: list[tuple[str, int]], line_no: int, row: int, positions: dict[Cell, tuple[int, int]]
) -> list[int]:
    cells = []
    for col, (token, column) in enumerate(tokens):
        if token == VOID_TOKEN:
            cells.append(VOID)
        elif _COLOUR.fullmatch(token):
            if int(token) >= MAX_COLOURS:
                raise LayoutError(line_no, column,
                                  f"colour {token} is out of range: colours are 0 .. {MAX_COLOURS - 1}")
            cells.append(int(token))
        else:
            raise LayoutError(
                line_no, column, f"unknown token {token!r} (expected a non-negative integer or '{VOID_TOKEN}')"
            )
        positions[(row, col)] = (line_no, column)
    return cells


def _parse_wall(tokens: list[tuple[str, int]], line_no: int) -> tuple[Cell, Cell]:
    if len(tokens) != 2:
        raise LayoutError(
            line_no, tokens[0][1], f"a wall line needs two cells 'r1,c1 r2,c2', got {len(tokens)} tokens"
        )
    cells = []
    for token, column in tokens:
        match = _CELL.fullmatch(token)
        if match is None:
            raise LayoutError(line_no, column, f"unknown token {token!r} (expected a cell 'row,col')")
        cells.append((int(match.group(1)), int(match.group(2))))
    a, b = cells
    return (a, b) if a <= b else (b, a)

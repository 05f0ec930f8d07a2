"""A world of rooms built as a real MiniGrid environment.

Geometry (tiles, MiniGrid's ``(x, y)`` = ``(column, row)``): each room is a square of ``room_size x room_size``
floor tiles of its colour, with walls between rooms one tile thick, so rooms repeat every ``pitch =
room_size + 1`` tiles and the grid is ``cols * pitch + 1`` wide and ``rows * pitch + 1`` high. Room ``(r, c)``
has its centre tile at ``(c * pitch + 1 + room_size // 2, r * pitch + 1 + room_size // 2)``. Where two rooms are
joined there is an open door in the middle of their shared wall, in line with both centres. Void cells are solid
wall.

Floors are `RoomFloor` tiles, encoded in observations as ``(OBJECT_TO_IDX["floor"], colour index, 0)``, the
colour index being the room's own (0..255, the range of MiniGrid's uint8 encoding) and drawn with
`envs.palette`. Nothing of MiniGrid's global tables (COLORS, COLOR_TO_IDX, ...) is changed; the one consequence
is that ``Grid.decode`` cannot decode a floor of colour index 6 or more.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from minigrid.core.constants import OBJECT_TO_IDX, TILE_PIXELS
from minigrid.core.grid import Grid
from minigrid.core.mission import MissionSpace
from minigrid.core.world_object import Door, Floor, Wall
from minigrid.minigrid_env import MiniGridEnv
from minigrid.utils.rendering import fill_coords, point_in_rect

from aifgraph.envs.named_worlds import resolve_world
from aifgraph.envs.palette import MAX_COLOURS, colour_name, colour_rgb
from aifgraph.envs.reset_options import reset_option
from aifgraph.envs.world import Cell, World

DOOR_COLOUR = "grey"
"""MiniGrid colour of the open doors."""
STEPS_PER_TILE = 4
"""Default MiniGrid episode length per tile of the grid (MiniGrid's own environments use ``4 * size**2``)."""
FLOOR_MARGIN = 0.031
"""Share of a tile left at its top and left for the grid line, as MiniGrid's own floor tiles do."""


class RoomFloor(Floor):
    """A floor tile of any colour index of `envs.palette` (MiniGrid's ``Floor`` knows only six colours)."""

    def __init__(self, colour: int) -> None:
        super().__init__()
        self.colour = colour
        self.color = colour_name(colour)

    def encode(self) -> tuple[int, int, int]:
        return OBJECT_TO_IDX["floor"], self.colour, 0

    def render(self, img) -> None:
        fill_coords(img, point_in_rect(FLOOR_MARGIN, 1, FLOOR_MARGIN, 1), colour_rgb(self.colour))


def _mission() -> str:
    return "visit every room"


class RoomWorldMiniGrid(MiniGridEnv):
    """MiniGrid environment of a world of rooms (geometry in the module docstring).

    Args:
        world: a `World` or a built-in world name; or instead ``layout``: layout text.
        room_size: floor tiles per room side, an odd int >= 3 (odd so that doors line up with room centres).
        agent_view_size, render_mode, tile_size, highlight: as in ``MiniGridEnv``.
        max_steps: MiniGrid's truncation in primitive steps; None: ``STEPS_PER_TILE * width * height``.

    ``reset(options={"start": (row, col)})`` puts the agent on that room's centre tile (otherwise a random
    room's, drawn with ``np_random``), facing a random direction.
    """

    def __init__(
        self,
        world: World | str | None = None,
        *,
        layout: str | None = None,
        room_size: int = 3,
        agent_view_size: int = 7,
        max_steps: int | None = None,
        render_mode: str | None = None,
        tile_size: int = TILE_PIXELS,
        highlight: bool = False,
    ) -> None:
        world = resolve_world(world, layout)
        for argument, value in (("room_size", room_size), ("agent_view_size", agent_view_size)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 3 or value % 2 == 0:
                raise ValueError(f"{argument} must be an odd int >= 3, got {value!r}")
        if world.n_colours > MAX_COLOURS:
            raise ValueError(f"world has {world.n_colours} colours; a MiniGrid world holds at most {MAX_COLOURS}")
        self.world = world
        self.room_size = room_size
        self.pitch = room_size + 1
        rows, cols = world.shape
        width, height = cols * self.pitch + 1, rows * self.pitch + 1
        self._start: Cell | None = None
        super().__init__(
            mission_space=MissionSpace(mission_func=_mission),
            width=width,
            height=height,
            max_steps=STEPS_PER_TILE * width * height if max_steps is None else max_steps,
            agent_view_size=agent_view_size,
            render_mode=render_mode,
            tile_size=tile_size,
            highlight=highlight,
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        start = reset_option(options, "start")
        self._start = None if start is None else self.world.check_room(start, "options['start']")
        return super().reset(seed=seed)

    def room_centre(self, cell: Cell) -> tuple[int, int]:
        """``(x, y)`` of the centre tile of room ``cell``."""
        row, col = self.world.check_room(cell, "cell")
        offset = 1 + self.room_size // 2
        return col * self.pitch + offset, row * self.pitch + offset

    def room_at(self, position: tuple[int, int]) -> Cell | None:
        """The room whose floor holds tile ``(x, y)``, or None on a wall or door tile."""
        x, y = int(position[0]), int(position[1])
        if x % self.pitch == 0 or y % self.pitch == 0:
            return None
        cell = (y // self.pitch, x // self.pitch)
        return cell if self.world.is_room(cell) else None

    def set_world(self, world: World) -> None:
        """Take ``world``'s doors (same rooms and colours, other walls: `envs.uncertainty` ``changes``): the
        tile between two adjacent rooms becomes an open door where ``world`` joins them, else a wall."""
        if world.shape != self.world.shape or not np.array_equal(world.colours, self.world.colours):
            raise ValueError("set_world changes only the doors: the rooms and their colours must stay")
        self.world = world
        if self.grid is None:
            return
        for cell in world.rooms:
            centre_x, centre_y = self.room_centre(cell)
            for other in (c for c in ((cell[0], cell[1] + 1), (cell[0] + 1, cell[1])) if world.is_room(c)):
                other_x, other_y = self.room_centre(other)
                tile = Door(DOOR_COLOUR, is_open=True) if other in world.neighbours(cell) else Wall()
                self.grid.set((centre_x + other_x) // 2, (centre_y + other_y) // 2, tile)

    def place_in_room(self, cell: Cell) -> None:
        """Move the agent to the centre of room ``cell``, keeping its direction."""
        self.agent_pos = self.room_centre(cell)

    def _gen_grid(self, width: int, height: int) -> None:
        self.grid = Grid(width, height)
        for x in range(width):
            for y in range(height):
                self.grid.set(x, y, Wall())
        half = self.room_size // 2
        for cell in self.world.rooms:
            centre_x, centre_y = self.room_centre(cell)
            for dx in range(-half, half + 1):
                for dy in range(-half, half + 1):
                    self.grid.set(centre_x + dx, centre_y + dy, RoomFloor(self.world.colour(cell)))
            for other in self.world.neighbours(cell):
                other_x, other_y = self.room_centre(other)
                self.grid.set((centre_x + other_x) // 2, (centre_y + other_y) // 2, Door(DOOR_COLOUR, is_open=True))
        start = self._start
        if start is None:
            start = self.world.rooms[int(self.np_random.integers(self.world.n_rooms))]
        self.agent_pos = self.room_centre(start)
        self.agent_dir = int(self.np_random.integers(4))
        self.mission = _mission()

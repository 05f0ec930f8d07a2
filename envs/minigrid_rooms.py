"""The room-level interface (`envs.room_level`) on top of a real MiniGrid world (`RoomWorldMiniGrid`).

A room-level move turns the MiniGrid agent (left/right turns) to face the move's direction, looks at the wall
tile ahead in its egocentric view and, if that tile is an open door, walks forward ``pitch`` tiles: through the
door to the centre of the next room. Otherwise the move is blocked and the agent stays. STAY does nothing.

Perception uses only the agent's egocentric observation (``obs["image"]``, MiniGrid's ``(x, y, [type, colour,
state])`` view with the agent at the bottom centre, facing up) and its heading: the colour is the colour index of
the floor tile just ahead; the open doors are read off the middle tile of the walls in view (ahead, to the left
and to the right). The wall behind is not in view, so the agent turns left once more and looks again; with
``door_sense=False`` it skips that second look. Only the true pose in ``info`` is read from the simulator.
"""

from __future__ import annotations

import numpy as np
from minigrid.core.actions import Actions
from minigrid.core.constants import OBJECT_TO_IDX, STATE_TO_IDX, TILE_PIXELS

from aifgraph.envs.minigrid_world import RoomWorldMiniGrid
from aifgraph.envs.named_worlds import resolve_world
from aifgraph.envs.room_level import RoomLevelEnv
from aifgraph.envs.uncertainty import Uncertainty
from aifgraph.envs.world import DOWN, LEFT, MOVES, RIGHT, STAY, UP, Cell, World

MINIGRID_DIRECTION = {RIGHT: 0, DOWN: 1, LEFT: 2, UP: 3}
"""MiniGrid's ``agent_dir`` (0 = +x, 1 = +y, 2 = -x, 3 = -y) for each room-level move."""
_MOVE_OF_DIRECTION = {direction: move for move, direction in MINIGRID_DIRECTION.items()}
_SEED_BOUND = 2**31
"""Seeds for the inner MiniGrid episode are drawn from ``[0, _SEED_BOUND)`` with the wrapper's np_random."""


class MiniGridRooms(RoomLevelEnv):
    """Room-level environment driving a MiniGrid world. Registered as ``aifgraph/MiniGridRooms-v0``.

    Args:
        world: a `World` or a built-in world name; or instead ``layout``: layout text.
        room_size: floor tiles per room side (odd, >= 3).
        agent_view_size: MiniGrid's view (odd); at least ``room_size + 2`` so that the side walls are in view.
        door_sense, kidnap, max_steps, uncertainty: see `envs.room_level` and `envs.uncertainty`; with
            ``changes`` the door tiles of the MiniGrid world are rebuilt at the scheduled steps.
        render_mode: None or ``"rgb_array"`` (`render` then returns the picture of the whole world).
        tile_size: pixels per tile in renders.

    Same spaces, observations and ``info`` as `RoomsEnv`. The MiniGrid environment is ``self.minigrid``; its own
    step counter and truncation are ignored.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        world: World | str | None = None,
        *,
        layout: str | None = None,
        room_size: int = 3,
        agent_view_size: int = 7,
        door_sense: bool = True,
        kidnap: dict | list[dict] | None = None,
        max_steps: int | None = None,
        render_mode: str | None = None,
        tile_size: int = TILE_PIXELS,
        uncertainty: Uncertainty | None = None,
    ) -> None:
        world = resolve_world(world, layout)
        super().__init__(world, door_sense=door_sense, kidnap=kidnap, max_steps=max_steps, uncertainty=uncertainty)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode
        self.minigrid = RoomWorldMiniGrid(
            world, room_size=room_size, agent_view_size=agent_view_size, render_mode=render_mode, tile_size=tile_size
        )
        if agent_view_size < room_size + 2:
            raise ValueError(
                f"agent_view_size must be at least room_size + 2 = {room_size + 2} to see the side walls, "
                f"got {agent_view_size}"
            )
        half = room_size // 2
        view = agent_view_size
        # egocentric view coordinates (x, y) of the middle tiles of the walls ahead, left and right
        self._wall_ahead = (view // 2, view - 2 - half)
        self._wall_left = (view // 2 - half - 1, view - 1)
        self._wall_right = (view // 2 + half + 1, view - 1)
        self._floor_ahead = (view // 2, view - 2)
        self._image: np.ndarray | None = None

    def render(self) -> np.ndarray | None:
        """The whole world as an ``(height, width, 3)`` uint8 picture (``render_mode="rgb_array"``), else None."""
        return self.minigrid.render()

    def close(self) -> None:
        self.minigrid.close()
        super().close()

    def _start_at(self, cell: Cell) -> None:
        seed = int(self.np_random.integers(_SEED_BOUND))
        observation, _ = self.minigrid.reset(seed=seed, options={"start": cell})
        self._image = observation["image"]

    def _set_world(self, world: World) -> None:
        super()._set_world(world)
        if hasattr(self, "minigrid"):
            self.minigrid.set_world(world)
            if self._image is not None:
                self._image = self.minigrid.gen_obs()["image"]

    def _carry_to(self, cell: Cell) -> None:
        self.minigrid.place_in_room(cell)
        self._image = self.minigrid.gen_obs()["image"]

    def _act(self, action: int) -> None:
        if action == STAY:
            return
        self._turn_to(MINIGRID_DIRECTION[action])
        if self._is_open_door(self._wall_ahead):
            for _ in range(self.minigrid.pitch):
                self._primitive(Actions.forward)

    def _pose(self) -> Cell:
        cell = self.minigrid.room_at(self.minigrid.agent_pos)
        if cell is None or tuple(self.minigrid.agent_pos) != self.minigrid.room_centre(cell):
            raise RuntimeError(f"the MiniGrid agent is at {self.minigrid.agent_pos}, not at a room centre")
        return cell

    def _perceive(self) -> tuple[int, np.ndarray]:
        kind, colour, _ = self._image[self._floor_ahead]
        if kind != OBJECT_TO_IDX["floor"]:
            raise RuntimeError(f"expected a floor tile ahead of the MiniGrid agent, saw object type {kind}")
        doors = np.zeros(len(MOVES), dtype=bool)
        if self.door_sense:
            self._read_doors(doors)
            self._primitive(Actions.left)
            self._read_doors(doors)
        return int(colour), doors

    def _read_doors(self, doors: np.ndarray) -> None:
        """Set ``doors[move]`` for the three walls in view: ahead, to the left and to the right."""
        heading = self.minigrid.agent_dir
        for tile, turn in ((self._wall_ahead, 0), (self._wall_left, -1), (self._wall_right, 1)):
            doors[_MOVE_OF_DIRECTION[(heading + turn) % 4]] = self._is_open_door(tile)

    def _is_open_door(self, tile: tuple[int, int]) -> bool:
        """Whether the egocentric view shows an open door at ``tile`` (else it must show a wall)."""
        kind, _, state = self._image[tile]
        if kind == OBJECT_TO_IDX["door"]:
            return bool(state == STATE_TO_IDX["open"])
        if kind != OBJECT_TO_IDX["wall"]:
            raise RuntimeError(f"expected a wall or a door at view tile {tile}, saw object type {kind}")
        return False

    def _turn_to(self, direction: int) -> None:
        while self.minigrid.agent_dir != direction:
            turn = Actions.left if (self.minigrid.agent_dir - direction) % 4 == 1 else Actions.right
            self._primitive(turn)

    def _primitive(self, action: Actions) -> None:
        observation, *_ = self.minigrid.step(action)
        self._image = observation["image"]

"""The room-level world as a gymnasium environment, read straight from the layout (`envs.room_level`)."""

from __future__ import annotations

import numpy as np

from aifgraph.envs.named_worlds import resolve_world
from aifgraph.envs.room_level import RoomLevelEnv
from aifgraph.envs.uncertainty import Uncertainty
from aifgraph.envs.world import Cell, World


class RoomsEnv(RoomLevelEnv):
    """A world of rooms; one step is one room-level action. Registered as ``aifgraph/Rooms-v0``.

    Args:
        world: a `World` or the name of a built-in world (`WORLD_NAMES`); or instead
        layout: layout text (`parse_layout`).
        door_sense, kidnap, max_steps, uncertainty: see `envs.room_level` and `envs.uncertainty`.

    Spaces, observations and ``info`` are described in `envs.room_level`.
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        world: World | str | None = None,
        *,
        layout: str | None = None,
        door_sense: bool = True,
        kidnap: dict | list[dict] | None = None,
        max_steps: int | None = None,
        uncertainty: Uncertainty | None = None,
    ) -> None:
        super().__init__(resolve_world(world, layout), door_sense=door_sense, kidnap=kidnap, max_steps=max_steps,
                         uncertainty=uncertainty)
        self._cell: Cell | None = None

    def _start_at(self, cell: Cell) -> None:
        self._cell = cell

    def _carry_to(self, cell: Cell) -> None:
        self._cell = cell

    def _act(self, action: int) -> None:
        self._cell = self.world.move(self._cell, action)

    def _pose(self) -> Cell:
        return self._cell

    def _perceive(self) -> tuple[int, np.ndarray]:
        return self.world.colour(self._cell), self.world.open_moves(self._cell)

"""What the figures of one episode share: the picture of a world and where its rooms are on it.

Figures are drawn on :class:`matplotlib.figure.Figure` objects (no pyplot, no global state, rendered by the
Agg canvas) and written as PNG. A world is drawn as MiniGrid renders it; ``room_xy`` gives a room's centre
in the picture's pixel coordinates (x to the right, y down, as ``imshow`` places them).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from aifgraph.envs import MiniGridRooms, World
from aifgraph.envs.world import Cell
from aifgraph.experiments.files import atomic_path

TILE_PIXELS = 24
"""Pixels per MiniGrid tile in the pictures."""
DPI = 120


@dataclass(frozen=True)
class WorldPicture:
    """A MiniGrid rendering of a world.

    Attributes:
        image: ``(height, width, 3)`` uint8.
        pitch: tiles from one room's centre to the next.
        room_size: floor tiles per room side.
    """

    image: np.ndarray
    pitch: int
    room_size: int

    def room_xy(self, cells) -> np.ndarray:
        """``(N, 2)`` pixel ``(x, y)`` of the centres of ``cells`` (``(N, 2)`` ``(row, col)``, may be
        fractional)."""
        cells = np.asarray(cells, dtype=float).reshape(-1, 2)
        offset = 1 + self.room_size // 2 + 0.5
        return np.stack([(cells[:, 1] * self.pitch + offset) * TILE_PIXELS,
                         (cells[:, 0] * self.pitch + offset) * TILE_PIXELS], axis=1)

    @property
    def room_pixels(self) -> float:
        """Pixels from one room's centre to the next."""
        return self.pitch * TILE_PIXELS


def world_picture(world: World, agent_at: Cell) -> WorldPicture:
    """The MiniGrid picture of ``world`` with the agent drawn in room ``agent_at``."""
    env = MiniGridRooms(world, render_mode="rgb_array", tile_size=TILE_PIXELS)
    try:
        env.reset(seed=0, options={"start": tuple(agent_at)})
        return WorldPicture(env.render(), env.minigrid.pitch, env.minigrid.room_size)
    finally:
        env.close()


def new_figure(width: float, height: float) -> Figure:
    """A blank figure of ``width`` x ``height`` inches."""
    return Figure(figsize=(width, height), dpi=DPI, layout="constrained")


def save(figure: Figure, path: str | Path) -> Path:
    """Write ``figure`` as a PNG to ``path`` (replacing it whole, `experiments.files`) and return the path."""
    path = Path(path)
    with atomic_path(path) as temporary:
        figure.savefig(temporary, format="png")
    return path

"""The path of one episode drawn over the MiniGrid picture of its world, dark to light in time."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection

from aifgraph.envs import World
from aifgraph.envs.world import Cell

from .canvas import WorldPicture, new_figure, save, world_picture

PATH_CMAP = "viridis"
"""Time runs from the colormap's dark end (the start) to its light end."""
SPREAD = 0.35
"""The path is shifted along the diagonal from ``-SPREAD / 2`` to ``+SPREAD / 2`` of a room over the episode,
so that a corridor walked twice shows two strands in time order."""


def draw_path(ax, picture: WorldPicture, poses, steps: int | None = None):
    """Draw ``picture`` and the true ``poses`` (``(row, col)`` per step) over it on ``ax``; ``steps`` (default:
    the poses') is the episode's length the colours are scaled to, so that a path drawn step by step keeps
    its colours. Returns the path's :class:`~matplotlib.collections.LineCollection`."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 2)
    steps = poses.shape[0] if steps is None else steps
    shift = (np.linspace(-0.5, 0.5, steps)[:poses.shape[0]] * SPREAD)[:, None] if steps > 1 else np.zeros((1, 1))
    xy = picture.room_xy(poses + shift)
    ax.imshow(picture.image)
    lines = LineCollection(np.stack([xy[:-1], xy[1:]], axis=1), cmap=PATH_CMAP, linewidths=2.5, capstyle="round")
    lines.set_array(np.arange(poses.shape[0] - 1))
    lines.set_clim(0, max(steps - 1, 1))
    ax.add_collection(lines)
    ax.scatter(*xy[0], s=90, marker="o", facecolor="white", edgecolor="black", zorder=3, label="start")
    ax.scatter(*xy[-1], s=110, marker="*", facecolor="white", edgecolor="black", zorder=3,
               label="end" if poses.shape[0] == steps else "now")
    ax.set_axis_off()
    return lines


def path_figure(world: World, poses: Sequence[Cell], path: str | Path, title: str = "") -> Path:
    """Draw the true ``poses`` (``(row, col)`` per step) over ``world``, the agent where the path ends, and write
    a PNG to ``path``."""
    poses = np.asarray(poses, dtype=float).reshape(-1, 2)
    picture = world_picture(world, tuple(int(v) for v in poses[-1]))
    steps = poses.shape[0]
    height, width = picture.image.shape[:2]
    figure = new_figure(1.6 + 5.0 * width / max(width, height), 0.6 + 5.0 * height / max(width, height))
    ax = figure.add_subplot()
    lines = draw_path(ax, picture, poses)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    figure.colorbar(lines, ax=ax, shrink=0.7, label="step")
    ax.set_title(title or f"{world.name}: path over {steps - 1} steps", fontsize=10)
    return save(figure, path)

"""What a view from each of many poses would show of a map: MiniGrid's occlusion, computed for all poses at once.

MiniGrid (``Grid.process_vis``) decides which cells of the ``V x V`` view an agent sees: starting from its own
cell ``(V // 2, V - 1)``, row by row from near to far, a visible cell that can be seen through (anything but a
wall or a door that is not open) makes its neighbours to the right, ahead and ahead-right visible in a sweep
left to right, and those to the left, ahead and ahead-left in a sweep right to left. :func:`visible` runs the
same sweeps on ``(P, V, V)`` transparency arrays, one per pose, so that the cost is ``2 V^2`` array operations
whatever ``P``.

On the agent's own map a cell never seen is taken as transparent (the optimistic view: what lies behind it may
be seen), so the cells a pose would reveal are its visible cells that are unseen (:func:`revealed`).
"""

from __future__ import annotations

import numpy as np

from aifgraph.envs.egocentric import DOOR, OPEN, UNSEEN, WALL, openable, view_coordinates

from .cell_map import CellMap


def visible(transparent: np.ndarray) -> np.ndarray:
    """``(P, V, V)`` bools: the view cells an agent sees, given ``transparent`` ``(P, V, V)`` bools indexed like
    MiniGrid's ``image[i, j]`` (the agent at ``(V // 2, V - 1)``), MiniGrid's rule (module docstring)."""
    transparent = np.asarray(transparent, dtype=bool)
    if transparent.ndim != 3 or transparent.shape[1] != transparent.shape[2]:
        raise ValueError(f"transparent must have shape (P, V, V), got {transparent.shape}")
    size = transparent.shape[1]
    mask = np.zeros(transparent.shape, dtype=bool)
    mask[:, size // 2, size - 1] = True
    for j in range(size - 1, -1, -1):
        for i in range(size - 1):
            spread = mask[:, i, j] & transparent[:, i, j]
            mask[:, i + 1, j] |= spread
            if j > 0:
                mask[:, i + 1, j - 1] |= spread
                mask[:, i, j - 1] |= spread
        for i in range(size - 1, 0, -1):
            spread = mask[:, i, j] & transparent[:, i, j]
            mask[:, i - 1, j] |= spread
            if j > 0:
                mask[:, i - 1, j - 1] |= spread
                mask[:, i, j - 1] |= spread
    return mask


def revealed(cell_map: CellMap, poses: np.ndarray, doors_opened: bool = False) -> np.ndarray:
    """``(P,)`` ints: how many cells never seen the view from each canvas pose of ``poses`` ``(P, 3)`` would
    show, on the optimistic view of the map (module docstring; cells beyond the canvas are unseen); with
    ``doors_opened``, after opening a closed door just ahead."""
    xs, ys = view_coordinates(poses, cell_map.view_size)
    width, height = cell_map.shape
    inside = (xs >= 0) & (xs < width) & (ys >= 0) & (ys < height)
    code = cell_map.code[np.clip(xs, 0, width - 1), np.clip(ys, 0, height - 1)]
    kind = np.where(inside, code[..., 0], UNSEEN)
    opaque = (kind == WALL) | ((kind == DOOR) & (code[..., 2] != OPEN))
    if doors_opened:  # the cell just ahead, a closed door, is seen through once toggled
        ahead = (cell_map.view_size // 2, cell_map.view_size - 2)
        opaque[:, ahead[0], ahead[1]] &= ~openable(code[:, ahead[0], ahead[1]])
    unseen = np.where(inside, cell_map.open_unknown()[np.clip(xs, 0, width - 1), np.clip(ys, 0, height - 1)], True)
    return (visible(~opaque) & unseen).sum(axis=(1, 2))

"""MiniGrid's egocentric observation: what its cells mean, where they are, and which can be walked on.

A MiniGrid observation is ``{"image": (V, V, 3) uint8, "direction": int}``. ``image[i, j]`` is the view cell in
column ``i`` (left to right) and row ``j`` (far to near) as ``(object type, colour, state)`` with MiniGrid's
``OBJECT_TO_IDX`` / ``STATE_TO_IDX``; type 0 (``unseen``) marks a cell out of sight. The agent stands at
``(V // 2, V - 1)`` facing up the image; its own cell shows what it carries (``empty`` when nothing).

Allocentric frames are MiniGrid's: ``(x, y)`` = (column, row), ``y`` growing downwards, headings ``0 = +x``
(east), ``1 = +y`` (south), ``2 = -x``, ``3 = -y`` (:data:`HEADING_VECTORS`). The observation's ``direction``
is the heading in that frame; a position is known to the agent only relative to where it started.

View cell ``(i, j)`` lies ``ahead = V - 1 - j`` cells in front of the agent and ``right = i - V // 2`` cells to
its right, so at pose ``(x, y, heading)`` it is world cell ``(x, y) + ahead * HEADING_VECTORS[heading] + right *
HEADING_VECTORS[(heading + 1) % 4]`` (:func:`view_to_world`).
"""

from __future__ import annotations

import numpy as np
from minigrid.core.actions import Actions
from minigrid.core.constants import OBJECT_TO_IDX, STATE_TO_IDX

HEADING_VECTORS = np.array([(1, 0), (0, 1), (-1, 0), (0, -1)], dtype=np.int64)
"""``(dx, dy)`` of a step forward for each heading (MiniGrid's ``DIR_TO_VEC``)."""

LEFT, RIGHT, FORWARD, TOGGLE = int(Actions.left), int(Actions.right), int(Actions.forward), int(Actions.toggle)
"""MiniGrid's primitive actions used for exploring (its ``Actions`` values)."""
EXPLORING_ACTIONS = (LEFT, RIGHT, FORWARD, TOGGLE)
ACTION_NAMES = {int(action): action.name for action in Actions}

UNSEEN = OBJECT_TO_IDX["unseen"]
EMPTY = OBJECT_TO_IDX["empty"]
WALL = OBJECT_TO_IDX["wall"]
FLOOR = OBJECT_TO_IDX["floor"]
DOOR = OBJECT_TO_IDX["door"]
GOAL = OBJECT_TO_IDX["goal"]
LAVA = OBJECT_TO_IDX["lava"]
OPEN, CLOSED, LOCKED = STATE_TO_IDX["open"], STATE_TO_IDX["closed"], STATE_TO_IDX["locked"]
OBJECT_TYPES = len(OBJECT_TO_IDX)
"""Object type codes are ``0 .. OBJECT_TYPES - 1``."""


def standable(cells: np.ndarray) -> np.ndarray:
    """Bools ``(...)`` for encoded cells ``(..., 3)``: the agent can stand there without ending the episode
    (empty, floor, an open door). Goal and lava can be entered but end the episode, so they are not."""
    kind, state = cells[..., 0], cells[..., 2]
    return (kind == EMPTY) | (kind == FLOOR) | ((kind == DOOR) & (state == OPEN))


def openable(cells: np.ndarray) -> np.ndarray:
    """Bools ``(...)`` for encoded cells ``(..., 3)``: a closed door that ``toggle`` opens without a key."""
    return (cells[..., 0] == DOOR) & (cells[..., 2] == CLOSED)


def ahead_of(mask: np.ndarray) -> np.ndarray:
    """``(W, H, 4)`` bools: for each cell ``[x, y]`` of ``mask`` ``(W, H)`` and each heading, ``mask`` at the cell
    ahead (False beyond the grid's edge)."""
    mask = np.asarray(mask, dtype=bool)
    width, height = mask.shape
    padded = np.pad(mask, 1, constant_values=False)
    return np.stack([padded[1 + dx:1 + dx + width, 1 + dy:1 + dy + height] for dx, dy in HEADING_VECTORS], axis=2)


def view_offsets(view_size: int) -> tuple[np.ndarray, np.ndarray]:
    """``(ahead, right)``, two ``(V, V)`` int arrays indexed like ``image[i, j]``: how far each view cell is in
    front of the agent and to its right."""
    i, j = np.meshgrid(np.arange(view_size), np.arange(view_size), indexing="ij")
    return view_size - 1 - j, i - view_size // 2


def view_to_world(x: int, y: int, heading: int, view_size: int) -> tuple[np.ndarray, np.ndarray]:
    """World coordinates ``(xs, ys)``, two ``(V, V)`` int arrays indexed like ``image[i, j]``, of the view cells
    of an agent at ``(x, y)`` facing ``heading`` (module docstring)."""
    xs, ys = view_coordinates(np.array([(x, y, heading)]), view_size)
    return xs[0], ys[0]


def view_coordinates(poses: np.ndarray, view_size: int) -> tuple[np.ndarray, np.ndarray]:
    """``(xs, ys)``, two ``(P, V, V)`` int arrays: the cells of the view from each pose ``(x, y, heading)`` of
    ``poses`` ``(P, 3)`` (:func:`view_to_world`, for many poses at once)."""
    poses = np.asarray(poses, dtype=np.int64).reshape(-1, 3)
    ahead, right = view_offsets(view_size)
    forward, side = HEADING_VECTORS[poses[:, 2]], HEADING_VECTORS[(poses[:, 2] + 1) % 4]
    xs = poses[:, 0, None, None] + ahead * forward[:, 0, None, None] + right * side[:, 0, None, None]
    ys = poses[:, 1, None, None] + ahead * forward[:, 1, None, None] + right * side[:, 1, None, None]
    return xs, ys


def check_observation(obs, view_size: int | None = None) -> tuple[np.ndarray, int]:
    """``(image, direction)`` of a MiniGrid observation, checked.

    Raises:
        TypeError: ``obs`` is not a mapping with ``image`` and ``direction``, or the image is not integers.
        ValueError: an image not ``(V, V, 3)`` with odd ``V`` (or not ``view_size``), a code out of MiniGrid's
            ranges, or a direction not in 0..3.
    """
    if not hasattr(obs, "__getitem__") or not all(key in obs for key in ("image", "direction")):
        raise TypeError("obs must be a MiniGrid observation: a mapping with 'image' and 'direction'")
    image = np.asarray(obs["image"])
    if not np.issubdtype(image.dtype, np.integer):
        raise TypeError(f"obs['image'] must hold integers (MiniGrid's encoding), got dtype {image.dtype}")
    if image.ndim != 3 or image.shape[0] != image.shape[1] or image.shape[2] != 3 or image.shape[0] % 2 == 0:
        raise ValueError(f"obs['image'] must have shape (V, V, 3) with V odd, got {image.shape}")
    if view_size is not None and image.shape[0] != view_size:
        raise ValueError(f"obs['image'] must be {view_size} x {view_size} (the first view's size), got {image.shape}")
    if image.min() < 0 or image[..., 0].max() >= OBJECT_TYPES or image[..., 2].max() > LOCKED:
        raise ValueError("obs['image'] holds a code outside MiniGrid's object types or states")
    direction = obs["direction"]
    if isinstance(direction, bool) or not isinstance(direction, (int, np.integer)) or not 0 <= direction < 4:
        raise ValueError(f"obs['direction'] must be an int in 0..3, got {direction!r}")
    return image, int(direction)

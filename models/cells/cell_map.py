"""An egocentric agent's map of cells, built from MiniGrid views alone: dead-reckoned pose, cells seen, visits.

Frame: the agent's own, ``(x, y)`` cells relative to where it started (the start is ``(0, 0)``), headings
MiniGrid's (``obs["direction"]``: ``0 = +x``, ``1 = +y``, ``2 = -x``, ``3 = -y``; `envs.egocentric`). The map
is a canvas that grows as views reach beyond it; canvas cell ``(i, j)`` is the agent-frame cell
``(i - origin[0], j - origin[1])``.

Pose by dead reckoning: ``forward`` moves one cell iff the cell ahead in the view before the move can be stood
on (`envs.egocentric.standable`), ``left`` / ``right`` turn, nothing else moves. Each new view is then checked
against the map: a cell seen before that now shows another object type (a door that changed state aside) is a
*conflict*, counted in :attr:`CellMap.conflicts` (zero in a static world when the pose is right).

Cells hold the latest code seen there, ``(object type, colour, state)`` (MiniGrid's encoding, ``unseen`` where
nothing was seen); the agent's own cell, which the view shows as what the agent carries, is never written from
the view. :attr:`CellMap.visits` counts the steps spent at each pose.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from aifgraph.envs.egocentric import (
    DOOR, FORWARD, HEADING_VECTORS, LEFT, RIGHT, UNSEEN, ahead_of, check_observation, openable, standable,
    view_to_world)

_FOUR_NEIGHBOURS = ndimage.generate_binary_structure(2, 1)
GROWTH_MARGIN = 8
"""Cells added on each side beyond what a view needs when the canvas grows (it at least doubles)."""


class CellMap:
    """The map of one egocentric MiniGrid agent (module docstring).

    Args:
        obs: the first observation, ``{"image": (V, V, 3) ints, "direction": int}``.

    Attributes:
        pose: ``(x, y, heading)`` in the agent's frame.
        code: ``(W, H, 3)`` uint8, the latest code seen in each canvas cell (``unseen``: never seen).
        visits: ``(W, H, 4)`` int64, the steps spent at each canvas pose ``[i, j, heading]``.
        origin: ``(ox, oy)``, the canvas cell of the start.
        conflicts: views that disagreed with the map (module docstring).
        revision: counts the views that changed a cell of the map (a cell first seen or seen otherwise).
        view_size: ``V``.
    """

    def __init__(self, obs) -> None:
        image, heading = check_observation(obs)
        self.view_size = image.shape[0]
        self.pose = (0, 0, heading)
        self.code = np.zeros((1, 1, 3), dtype=np.uint8)
        self.visits = np.zeros((1, 1, 4), dtype=np.int64)
        self.origin = (0, 0)
        self.conflicts = 0
        self.revision = 0
        self._image = image
        self._see(image)

    # --- the agent frame and the canvas ------------------------------------------------------------------

    @property
    def shape(self) -> tuple[int, int]:
        """``(W, H)`` of the canvas."""
        return self.code.shape[0], self.code.shape[1]

    def canvas_cell(self, x: int, y: int) -> tuple[int, int]:
        """The canvas cell of agent-frame cell ``(x, y)``."""
        return x + self.origin[0], y + self.origin[1]

    @property
    def canvas_pose(self) -> tuple[int, int, int]:
        """``(i, j, heading)``: the pose on the canvas."""
        i, j = self.canvas_cell(self.pose[0], self.pose[1])
        return i, j, self.pose[2]

    def _fit(self, xs: np.ndarray, ys: np.ndarray) -> None:
        """Grow the canvas so that agent-frame cells ``xs, ys`` lie on it."""
        low_x, low_y = int(xs.min()) + self.origin[0], int(ys.min()) + self.origin[1]
        high_x, high_y = int(xs.max()) + self.origin[0], int(ys.max()) + self.origin[1]
        width, height = self.shape
        if low_x >= 0 and low_y >= 0 and high_x < width and high_y < height:
            return
        pad_left = max(0, -low_x) and max(-low_x + GROWTH_MARGIN, width)
        pad_top = max(0, -low_y) and max(-low_y + GROWTH_MARGIN, height)
        pad_right = max(0, high_x - width + 1) and max(high_x - width + 1 + GROWTH_MARGIN, width)
        pad_bottom = max(0, high_y - height + 1) and max(high_y - height + 1 + GROWTH_MARGIN, height)
        pads = ((pad_left, pad_right), (pad_top, pad_bottom), (0, 0))
        self.code = np.pad(self.code, pads)
        self.visits = np.pad(self.visits, pads)
        self.origin = (self.origin[0] + pad_left, self.origin[1] + pad_top)

    # --- one step ----------------------------------------------------------------------------------------

    def ahead(self) -> np.ndarray:
        """``(3,)``: the code of the cell in front of the agent, as the last view shows it."""
        return self._image[self.view_size // 2, self.view_size - 2]

    def update(self, action: int, obs) -> None:
        """Move the pose by ``action`` (MiniGrid's action values) and take in the view that followed it.

        Raises:
            TypeError, ValueError: an observation that is not MiniGrid's, or of another view size.
        """
        image, heading = check_observation(obs, self.view_size)
        x, y, before = self.pose
        if action == FORWARD and standable(self.ahead()):
            x, y = x + int(HEADING_VECTORS[before][0]), y + int(HEADING_VECTORS[before][1])
        elif action == LEFT:
            before = (before - 1) % 4
        elif action == RIGHT:
            before = (before + 1) % 4
        if heading != before:
            self.conflicts += 1  # the compass disagrees with the turns counted
        self.pose = (x, y, heading)
        self._image = image
        self._see(image)

    def _see(self, image: np.ndarray) -> None:
        x, y, heading = self.pose
        xs, ys = view_to_world(x, y, heading, self.view_size)
        visible = image[..., 0] != UNSEEN
        visible[self.view_size // 2, self.view_size - 1] = False  # the agent's own cell shows what it carries
        self._fit(np.append(xs[visible], x), np.append(ys[visible], y))
        i, j = xs[visible] + self.origin[0], ys[visible] + self.origin[1]
        seen = image[visible]
        before = self.code[i, j]
        known = before[:, 0] != UNSEEN
        changed = known & (before[:, 0] != seen[:, 0]) & ~((before[:, 0] == DOOR) & (seen[:, 0] == DOOR))
        self.conflicts += int(changed.any())
        if not known.all() or (before != seen).any():
            self.revision += 1
        self.code[i, j] = seen
        ci, cj, _ = self.canvas_pose
        self.visits[ci, cj, heading] += 1

    # --- what the planners read --------------------------------------------------------------------------

    def seen(self) -> np.ndarray:
        """``(W, H)`` bools: canvas cells seen or stood on."""
        return (self.code[..., 0] != UNSEEN) | (self.visits.sum(axis=2) > 0)

    def passable(self) -> np.ndarray:
        """``(W, H)`` bools: canvas cells the agent can enter, as far as it knows: stood on, seen standable, or a
        closed door it can open (`envs.egocentric`)."""
        return standable(self.code) | openable(self.code) | (self.visits.sum(axis=2) > 0)

    def open_unknown(self) -> np.ndarray:
        """``(W, H)`` bools: the cells never seen that may still be passable, as far as the map says: those joined
        to a passable cell through cells never seen (4-neighbours). A cell never seen that only known walls
        (or the canvas's edge) separate from every passable cell is not among them."""
        seen, passable = self.seen(), self.passable()
        components, _ = ndimage.label(~seen | passable, structure=_FOUR_NEIGHBOURS)
        touching = np.unique(components[passable])
        return ~seen & np.isin(components, touching[touching > 0])

    def frontier_poses(self) -> np.ndarray:
        """``(W, H, 4)`` bools: passable cells whose cell ahead at that heading is unseen (Yamauchi's frontier,
        facing the unknown)."""
        return self.passable()[..., None] & ~ahead_of(self.seen())

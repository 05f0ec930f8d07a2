"""An egocentric agent's map of cells, from MiniGrid views alone: the belief over its pose, the cells seen, visits.

Frame: the agent's own, ``(x, y)`` cells relative to where it started (the start is ``(0, 0)``), headings
MiniGrid's (``obs["direction"]``: ``0 = +x``, ``1 = +y``, ``2 = -x``, ``3 = -y``; `envs.egocentric`). The map
is a canvas that grows as views reach beyond it; canvas cell ``(i, j)`` is the agent-frame cell
``(i - origin[0], j - origin[1])``.

Pose: a belief over the cells the agent may stand on, its heading the compass's (``obs["direction"]``).
``forward`` moves one cell when the cell ahead in the view before the move can be stood on
(`envs.egocentric.standable`), except that with probability ``slip`` it leaves the agent where it was (the
agent's model of a world whose moves may fail; ``slip=0``, the default, is dead reckoning); ``left`` / ``right``
turn, nothing else moves. Each view then weighs each cell the agent may stand on by the probability of the view
from there under the map (`models.cells.cell_counts`: a view agreeing with what the map holds is likelier), and
positions left with less than :data:`PRUNED` of the most probable one's weight are dropped. :attr:`CellMap.pose`
is the most probable pose. A turn the compass contradicts, or a view from the most probable pose showing
another object type in a cell seen before (a door that changed state aside), is a *conflict*, counted in
:attr:`CellMap.conflicts` (zero in a static world when the pose is right).

Cells: Dirichlet counts over the codes ``(object type, colour, state)`` a view can show (MiniGrid's encoding;
`models.cells.cell_counts`), each view counted at each position in proportion to the belief there. A cell the
agent acts on (``toggle``, ``pickup``, ``drop`` on the cell ahead) is forgotten first, in the share of belief
that it was that cell: the agent knows that its act may change it. :attr:`CellMap.code` holds each cell's most
probable code (``unseen`` where nothing was seen); with ``slip=0`` in a static world it is the code seen there.
The agent's own cell, which the view shows as what the agent carries, is never counted from the view.
:attr:`CellMap.visits` counts the steps spent at each most probable pose.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from aifgraph.envs.egocentric import (
    DOOR, FORWARD, HEADING_VECTORS, LEFT, RIGHT, UNSEEN, ahead_of, check_observation, openable, standable,
    view_coordinates)
from minigrid.core.actions import Actions

from .cell_counts import CellCounts

_FOUR_NEIGHBOURS = ndimage.generate_binary_structure(2, 1)
GROWTH_MARGIN = 8
"""Cells added on each side beyond what a view needs when the canvas grows (it at least doubles)."""
PRUNED = 1e-9
"""A position whose belief falls below this share of the most probable one's is dropped."""
CONCENTRATION = 1.0
"""The default weight of each cell's prior (`models.cells.cell_counts`)."""
ACTS_AHEAD = (int(Actions.toggle), int(Actions.pickup), int(Actions.drop))
"""MiniGrid's actions that may change the cell ahead."""


class CellMap:
    """The map of one egocentric MiniGrid agent (module docstring).

    Args:
        obs: the first observation, ``{"image": (V, V, 3) ints, "direction": int}``.
        slip: the agent's belief that a ``forward`` into a cell it can stand on leaves it where it was, in
            ``[0, 1)``; 0 is dead reckoning.
        concentration: the weight of each cell's prior (`models.cells.cell_counts`), > 0.

    Attributes:
        pose: ``(x, y, heading)`` in the agent's frame, the most probable.
        positions: ``(n, 2)`` int64, the agent-frame cells the agent may stand on, and
        belief: ``(n,)`` float64, their probabilities (summing to 1).
        counts: the cells' `CellCounts` on the canvas.
        code: ``(W, H, 3)`` uint8, each canvas cell's most probable code (``unseen``: never seen).
        visits: ``(W, H, 4)`` int64, the steps spent at each canvas pose ``[i, j, heading]``.
        stood: ``(W, H)`` bools, the canvas cells of a pose with a visit (``visits.any(axis=2)``).
        origin: ``(ox, oy)``, the canvas cell of the start.
        conflicts: views that disagreed with the map (module docstring).
        revision: counts the views that changed a cell of the map (a cell first seen or seen otherwise).
        view_size: ``V``.
    """

    def __init__(self, obs, slip: float = 0.0, concentration: float = CONCENTRATION) -> None:
        image, heading = check_observation(obs)
        if isinstance(slip, bool) or not isinstance(slip, (int, float)) or not 0 <= slip < 1:
            raise ValueError(f"slip must be a number in [0, 1), got {slip!r}")
        self.slip = float(slip)
        self.view_size = image.shape[0]
        self.pose = (0, 0, heading)
        self.positions = np.zeros((1, 2), dtype=np.int64)
        self.belief = np.ones(1)
        self.counts = CellCounts(concentration)
        self.code = np.zeros((1, 1, 3), dtype=np.uint8)
        self.visits = np.zeros((1, 1, 4), dtype=np.int64)
        self.stood = np.zeros((1, 1), dtype=bool)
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
        pads = ((pad_left, pad_right), (pad_top, pad_bottom))
        self.code = np.pad(self.code, (*pads, (0, 0)))
        self.visits = np.pad(self.visits, (*pads, (0, 0)))
        self.stood = np.pad(self.stood, pads)
        self.counts.pad(pads)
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
        before = self.pose[2]
        if action == FORWARD and standable(self.ahead()):
            moved = self.positions + HEADING_VECTORS[before]
            if self.slip:
                self._merge(np.concatenate([moved, self.positions]),
                            np.concatenate([self.belief * (1 - self.slip), self.belief * self.slip]))
            else:
                self.positions = moved
        elif action == LEFT:
            before = (before - 1) % 4
        elif action == RIGHT:
            before = (before + 1) % 4
        elif action in ACTS_AHEAD:
            ahead = self.positions + HEADING_VECTORS[before]
            i, j = ahead[:, 0] + self.origin[0], ahead[:, 1] + self.origin[1]
            self.counts.keep(i, j, 1 - self.belief)
        if heading != before:
            self.conflicts += 1  # the compass disagrees with the turns counted
        self.pose = (*self.pose[:2], heading)
        self._image = image
        self._see(image)

    def _merge(self, positions: np.ndarray, belief: np.ndarray) -> None:
        """Set the belief to ``belief`` over ``positions``, adding up the weights of a cell given twice."""
        self.positions, where = np.unique(positions, axis=0, return_inverse=True)
        self.belief = np.bincount(where.ravel(), weights=belief, minlength=len(self.positions))

    def _see(self, image: np.ndarray) -> None:
        heading = self.pose[2]
        visible = image[..., 0] != UNSEEN
        visible[self.view_size // 2, self.view_size - 1] = False  # the agent's own cell shows what it carries
        seen = image[visible]
        poses = np.column_stack([self.positions, np.full(len(self.positions), heading)])
        xs, ys = view_coordinates(poses, self.view_size)
        xs, ys = xs[:, visible], ys[:, visible]  # (n, m): the cells the view shows, from each position
        self._fit(np.append(xs, self.positions[:, 0]), np.append(ys, self.positions[:, 1]))
        i, j = xs + self.origin[0], ys + self.origin[1]
        if len(self.positions) > 1:
            log_weight = np.log(self.belief) + self.counts.log_predictive(i, j, seen[None]).sum(axis=1)
            weight = np.exp(log_weight - log_weight.max())
            kept = weight >= PRUNED
            self.positions, self.belief, i, j = self.positions[kept], weight[kept], i[kept], j[kept]
            self.belief /= self.belief.sum()
        best = int(np.argmax(self.belief))
        self.pose = (int(self.positions[best, 0]), int(self.positions[best, 1]), heading)
        before = self.code[i[best], j[best]]
        known = before[:, 0] != UNSEEN
        changed = known & (before[:, 0] != seen[:, 0]) & ~((before[:, 0] == DOOR) & (seen[:, 0] == DOOR))
        self.conflicts += int(changed.any())
        self.counts.add(i.ravel(), j.ravel(), np.broadcast_to(seen, (*i.shape, 3)).reshape(-1, 3),
                        np.repeat(self.belief, i.shape[1]))
        if len(self.positions) > 1:  # the cells seen from one position are distinct; from several, may repeat
            cells = np.unique(i.ravel() * self.shape[1] + j.ravel())
            i, j = cells // self.shape[1], cells % self.shape[1]
        else:
            i, j = i[0], j[0]
        likeliest = self.counts.most_likely(i, j)
        if (self.code[i, j] != likeliest).any():
            self.revision += 1
        self.code[i, j] = likeliest
        ci, cj, _ = self.canvas_pose
        self.visits[ci, cj, heading] += 1
        self.stood[ci, cj] = True

    # --- what the planners read --------------------------------------------------------------------------

    def seen(self) -> np.ndarray:
        """``(W, H)`` bools: canvas cells seen or stood on."""
        return (self.code[..., 0] != UNSEEN) | self.stood

    def passable(self) -> np.ndarray:
        """``(W, H)`` bools: canvas cells the agent can enter, as far as it knows: stood on, seen standable, or a
        closed door it can open (`envs.egocentric`)."""
        return standable(self.code) | openable(self.code) | self.stood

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

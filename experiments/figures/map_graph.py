"""Our agent's learnt topological map as a graph: one node per state at its pose, coloured by the room colour
it believes, one arrow per learnt transition, as strong as its probability."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import FancyArrowPatch, Rectangle

from aifgraph.envs import World, colour_rgb
from aifgraph.envs.world import Cell
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.model import MOVES

from .canvas import new_figure, save

MIN_PROBABILITY = 0.05
"""Transitions below this probability are not drawn."""
CURVE = 0.2
"""Arc of an arrow (``arc3`` radius), so that the two directions between two rooms are both visible."""
KNOWN_COLOUR = 0.5
"""A state whose most likely colour has at least this probability is drawn in it; others are drawn white
(imagined rooms: the agent knows where they are, not what they look like)."""


def map_figure(agent: NavigationAgent, world: World, start: Cell, path: str | Path, title: str = "") -> Path:
    """Draw ``agent``'s map, its poses placed in the true frame (shifted by the true ``start``), and write a PNG.

    Nodes: states at their pose; the colour of ``argmax A_o[:, s]`` when its probability reaches
    :data:`KNOWN_COLOUR`, else white with a dashed edge. Arrows: ``B[next, prev, a]`` for the four moves,
    ``next != prev``, the largest over actions per pair, width and opacity by probability. Grey squares
    mark the true rooms.
    """
    model = agent.model
    B = model.transition_tensor()
    A_o = model.A_o.table
    poses = np.array(model.poses)[model.state_pose] + np.asarray(start)
    xy = np.stack([poses[:, 1], -poses[:, 0]], axis=1).astype(float)
    rows, cols = world.shape
    low = np.minimum(xy.min(axis=0), (0, -(rows - 1))) - 0.6
    high = np.maximum(xy.max(axis=0), (cols - 1, 0)) + 0.6
    figure = new_figure(max(4.0, 1.1 * (high[0] - low[0])), 0.5 + 1.1 * (high[1] - low[1]))
    ax = figure.add_subplot()
    for row, col in world.rooms:
        ax.add_patch(Rectangle((col - 0.45, -row - 0.45), 0.9, 0.9, facecolor="0.92", edgecolor="0.8", zorder=1))
    strength = B[:, :, list(MOVES)].max(axis=2)
    np.fill_diagonal(strength, 0.0)
    for nxt, prev in zip(*np.nonzero(strength >= MIN_PROBABILITY)):
        p = float(strength[nxt, prev])
        ax.add_patch(FancyArrowPatch(xy[prev], xy[nxt], arrowstyle="-|>", mutation_scale=10,
                                     connectionstyle=f"arc3,rad={CURVE}", linewidth=0.5 + 2.5 * p,
                                     alpha=0.25 + 0.75 * p, color="black", shrinkA=11, shrinkB=11, zorder=2))
    best = A_o.argmax(axis=0)
    known = A_o.max(axis=0) >= KNOWN_COLOUR
    for s in range(model.num_states):
        face = np.array(colour_rgb(model.colours[best[s]])) / 255 if known[s] else "white"
        ax.scatter(*xy[s], s=380, facecolor=face, edgecolor="black", linewidth=1.2,
                   linestyle="-" if known[s] else "--", zorder=3)
        ax.annotate(str(s), xy[s], ha="center", va="center", fontsize=7, zorder=4,
                    color="white" if known[s] and np.mean(face) < 0.45 else "black")
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal")
    ax.set_axis_off()
    ax.set_title(title or f"learnt map: {model.num_states} states", fontsize=10)
    return save(figure, path)


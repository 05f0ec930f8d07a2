"""Our agent's learnt topological map as a graph: one node per state at its pose, coloured by the room colour
it believes, one arrow per learnt transition, as strong as its probability."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.patches import FancyArrowPatch, Rectangle

from aifgraph.envs import World, colour_rgb
from aifgraph.envs.world import Cell
from aifgraph.experiments.agents import MAP_EDGE_PROBABILITY, MapSnapshot, snapshot_map
from aifgraph.models.navigation.agent import NavigationAgent

from .canvas import new_figure, save

CURVE = 0.2
"""Arc of an arrow (``arc3`` radius), so that the two directions between two rooms are both visible."""
KNOWN_COLOUR = 0.5
"""A state whose most likely colour has at least this probability is drawn in it; others are drawn white
(imagined rooms: the agent knows where they are, not what they look like)."""
MARGIN = 0.6
"""Room widths around the drawn rooms and states."""


def map_limits(snapshots: list[MapSnapshot], world: World, start: Cell) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` plot coordinates (x = col, y = -row) that hold the world's rooms and every state of
    ``snapshots`` (their poses shifted by the true ``start``)."""
    rows, cols = world.shape
    xy = np.concatenate([_xy(s, start) for s in snapshots] + [np.array([[0.0, 0.0], [cols - 1, -(rows - 1)]])])
    return xy.min(axis=0) - MARGIN, xy.max(axis=0) + MARGIN


def _xy(snapshot: MapSnapshot, start: Cell) -> np.ndarray:
    poses = snapshot.poses + np.asarray(start)
    return np.stack([poses[:, 1], -poses[:, 0]], axis=1).astype(float)


def draw_map(ax, snapshot: MapSnapshot, world: World, start: Cell, limits=None) -> None:
    """Draw ``snapshot`` on ``ax``, its poses placed in the true frame (shifted by the true ``start``).

    Nodes: states at their pose; their most likely colour when its probability reaches
    :data:`KNOWN_COLOUR`, else white with a dashed edge. Arrows: ``snapshot.edges`` (from
    :data:`~aifgraph.experiments.agents.MAP_EDGE_PROBABILITY` on), width and opacity by probability. Grey squares mark the true rooms.
    ``limits``: ``(low, high)`` of :func:`map_limits` (default: this snapshot's own).
    """
    xy = _xy(snapshot, start)
    low, high = map_limits([snapshot], world, start) if limits is None else limits
    for row, col in world.rooms:
        ax.add_patch(Rectangle((col - 0.45, -row - 0.45), 0.9, 0.9, facecolor="0.92", edgecolor="0.8", zorder=1))
    for nxt, prev, p in snapshot.edges:
        nxt, prev, p = int(nxt), int(prev), float(p)
        ax.add_patch(FancyArrowPatch(xy[prev], xy[nxt], arrowstyle="-|>", mutation_scale=10,
                                     connectionstyle=f"arc3,rad={CURVE}", linewidth=0.5 + 2.5 * p,
                                     alpha=0.25 + 0.75 * p, color="black", shrinkA=11, shrinkB=11, zorder=2))
    known = snapshot.colour_probability >= KNOWN_COLOUR
    for s in range(xy.shape[0]):
        face = np.array(colour_rgb(int(snapshot.colours[s]))) / 255 if known[s] else "white"
        ax.scatter(*xy[s], s=380, facecolor=face, edgecolor="black", linewidth=1.2,
                   linestyle="-" if known[s] else "--", zorder=3)
        ax.annotate(str(s), xy[s], ha="center", va="center", fontsize=7, zorder=4,
                    color="white" if known[s] and np.mean(face) < 0.45 else "black")
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal")
    ax.set_axis_off()


def map_figure(agent: NavigationAgent, world: World, start: Cell, path: str | Path, title: str = "") -> Path:
    """Draw ``agent``'s map as it stands (:func:`draw_map`) and write a PNG."""
    snapshot = snapshot_map(agent)
    low, high = map_limits([snapshot], world, start)
    figure = new_figure(max(4.0, 1.1 * (high[0] - low[0])), 0.5 + 1.1 * (high[1] - low[1]))
    ax = figure.add_subplot()
    draw_map(ax, snapshot, world, start, (low, high))
    ax.set_title(title or f"learnt map: {agent.model.num_states} states", fontsize=10)
    return save(figure, path)

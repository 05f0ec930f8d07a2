"""The figures of cell-level exploration in MiniGrid: one episode's seen area and path over the world, and
coverage against steps for a sweep's agents."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.collections import LineCollection

from .canvas import new_figure, save

UNSEEN_SHADE = 0.25
"""Brightness left to the cells never seen (the seen ones keep MiniGrid's colours)."""
AGENT_COLOURS = {"hierarchical": "tab:red", "motion_places": "tab:purple", "frontier": "tab:blue", "novelty": "tab:orange",
                 "random": "tab:grey"}


def episode_figure(frame: np.ndarray, seen: np.ndarray, poses: Sequence[tuple[int, int, int]], path: str | Path,
                   title: str = "") -> Path:
    """The world as MiniGrid draws it (``frame``, ``(H * tile, W * tile, 3)`` uint8), the cells never seen
    (``seen``, ``(W, H)`` bools, False) shaded, and the true path (``(x, y, heading)`` per step) dark to light."""
    width, height = seen.shape
    tile = frame.shape[0] // height
    shade = np.where(np.repeat(np.repeat(seen.T, tile, axis=0), tile, axis=1)[..., None], 1.0, UNSEEN_SHADE)
    image = (frame[:height * tile, :width * tile] * shade).astype(np.uint8)
    figure = new_figure(1.6 + 5.0 * width / max(width, height), 0.6 + 5.0 * height / max(width, height))
    ax = figure.add_subplot()
    ax.imshow(image)
    xy = (np.asarray(poses, dtype=float).reshape(-1, 3)[:, :2] + 0.5) * tile
    if len(xy) > 1:
        lines = LineCollection(np.stack([xy[:-1], xy[1:]], axis=1), cmap="viridis", linewidths=2, capstyle="round")
        lines.set_array(np.arange(len(xy) - 1))
        ax.add_collection(lines)
        figure.colorbar(lines, ax=ax, shrink=0.7, label="step")
    ax.scatter(*xy[0], s=80, marker="o", facecolor="white", edgecolor="black", zorder=3, label="start")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    ax.set_axis_off()
    ax.set_title(title, fontsize=8)
    return save(figure, path)


def coverage_figure(curves: Mapping[str, Mapping[str, Sequence[tuple[Sequence[int], Sequence[float]]]]],
                    path: str | Path, title: str = "") -> Path:
    """Coverage against steps, a panel per environment, a line per agent (the mean over runs, each run held at
    its last coverage after it stopped) with the runs' range shaded.

    Args:
        curves: ``{env: {agent: [(steps, coverage), ...]}}``, per run the steps at which its coverage changed
            (increasing, from 0) and the coverage from each of them on.
    """
    envs = list(curves)
    columns = min(3, len(envs))
    rows = -(-len(envs) // columns)
    figure = new_figure(4.2 * columns, 3.0 * rows)
    for k, env in enumerate(envs):
        ax = figure.add_subplot(rows, columns, k + 1)
        horizon = max(int(steps[-1]) for runs in curves[env].values() for steps, _ in runs)
        grid = np.arange(horizon + 1)
        for agent, runs in curves[env].items():
            held = np.array([np.asarray(coverage)[np.searchsorted(steps, grid, side="right") - 1]
                             for steps, coverage in runs])
            colour = AGENT_COLOURS.get(agent)
            ax.plot(grid, held.mean(axis=0), color=colour, label=f"{agent} ({len(runs)})")
            ax.fill_between(grid, held.min(axis=0), held.max(axis=0), color=colour, alpha=0.15, linewidth=0)
        ax.set_xscale("symlog", linthresh=10)
        ax.set_ylim(0, 1.02)
        ax.set_title(env, fontsize=9)
        ax.set_xlabel("primitive steps", fontsize=8)
        ax.set_ylabel("share of reachable cells seen", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=7, loc="lower right")
    if title:
        figure.suptitle(title, fontsize=10)
    return save(figure, path)

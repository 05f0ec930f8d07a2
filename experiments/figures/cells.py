"""The figures of cell-level exploration in MiniGrid: one episode's seen area, path and (for an agent that keeps
one) map of places over the world, its animation, and coverage against steps for a sweep's agents."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from aifgraph.experiments.files import atomic_path

from .canvas import new_figure, save

ANIMATION_DPI = 80
UNSEEN_SHADE = 0.25
"""Brightness left to the cells never seen (the seen ones keep MiniGrid's colours)."""
AGENT_COLOURS = {"hierarchical": "tab:red", "motion_places": "tab:purple", "frontier": "tab:blue", "novelty": "tab:orange",
                 "random": "tab:grey"}


def draw_episode(ax, frame: np.ndarray, seen: np.ndarray, poses, places: np.ndarray | None = None,
                 exits=(), steps: int | None = None):
    """Draw on ``ax``: the world (``frame``, ``(H * tile, W * tile, 3)`` uint8) with the cells not ``seen``
    (``(W, H)`` bools) shaded, the agent's places (``places``, ``(W, H)`` place ids over the world, -1 none)
    tinted with a node at each place's centre and a line for each of ``exits`` (pairs of place ids), and the
    true path (``(x, y, heading)`` per step) dark to light, its colours scaled to ``steps`` (default: its
    length). Returns the path's LineCollection, or None for a single pose."""
    width, height = seen.shape
    tile = frame.shape[0] // height
    shade = np.where(np.repeat(np.repeat(seen.T, tile, axis=0), tile, axis=1)[..., None], 1.0, UNSEEN_SHADE)
    image = frame[:height * tile, :width * tile] * shade
    centres = {}
    if places is not None:
        tint = colormaps["tab20"]
        for k, place in enumerate(np.unique(places[places >= 0])):
            cells = places == place
            mask = np.repeat(np.repeat(cells.T, tile, axis=0), tile, axis=1)
            image[mask] = 0.6 * image[mask] + 0.4 * 255 * np.array(tint(k % 20)[:3])
            xs, ys = np.nonzero(cells)
            centres[int(place)] = ((xs.mean() + 0.5) * tile, (ys.mean() + 0.5) * tile)
    ax.imshow(image.astype(np.uint8))
    for a, b in exits:
        if a in centres and b in centres:
            ax.plot(*zip(centres[a], centres[b]), color="black", linewidth=2, zorder=2)
    if centres:
        ax.scatter(*zip(*centres.values()), s=60, color="white", edgecolor="black", zorder=3, label="place")
    xy = (np.asarray(poses, dtype=float).reshape(-1, 3)[:, :2] + 0.5) * tile
    lines = None
    if len(xy) > 1:
        lines = LineCollection(np.stack([xy[:-1], xy[1:]], axis=1), cmap="viridis", linewidths=2, capstyle="round")
        lines.set_array(np.arange(len(xy) - 1))
        lines.set_clim(0, max((steps or len(xy)) - 1, 1))
        ax.add_collection(lines)
    ax.scatter(*xy[0], s=70, marker="s", facecolor="white", edgecolor="black", zorder=4, label="start")
    ax.scatter(*xy[-1], s=90, marker="*", facecolor="yellow", edgecolor="black", zorder=4, label="agent")
    ax.set_axis_off()
    return lines


def episode_figure(frame: np.ndarray, seen: np.ndarray, poses: Sequence[tuple[int, int, int]], path: str | Path,
                   title: str = "", places: np.ndarray | None = None, exits=()) -> Path:
    """:func:`draw_episode` of a whole episode, written as a PNG to ``path``."""
    width, height = seen.shape
    figure = new_figure(1.6 + 5.0 * width / max(width, height), 0.6 + 5.0 * height / max(width, height))
    ax = figure.add_subplot()
    lines = draw_episode(ax, frame, seen, poses, places, exits)
    if lines is not None:
        figure.colorbar(lines, ax=ax, shrink=0.7, label="step")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    ax.set_title(title, fontsize=8)
    return save(figure, path)


def episode_animation(frame: np.ndarray, first_seen: np.ndarray, poses: Sequence[tuple[int, int, int]],
                      path: str | Path, fps: int = 4, title: str = "") -> Path:
    """One frame per step: the world (``frame``, drawn without the agent) with the cells not seen by that step
    shaded (``first_seen``, ``(W, H)`` the step each cell was first seen, -1 never) and the path so far;
    a ``.gif`` or ``.mp4`` (`experiments.figures.animation.check_animation_path`), replaced whole."""
    from .animation import animation_writer, check_animation_path

    path = check_animation_path(path)
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps < 1:
        raise ValueError(f"fps must be an int >= 1, got {fps!r}")
    width, height = first_seen.shape
    figure = Figure(figsize=(1.0 + 5.0 * width / max(width, height), 0.6 + 5.0 * height / max(width, height)),
                    dpi=ANIMATION_DPI)
    with atomic_path(path) as temporary:
        writer = animation_writer(path, int(fps))
        with writer.saving(figure, str(temporary), ANIMATION_DPI):
            for t in range(len(poses)):
                figure.clear()
                ax = figure.add_axes((0.01, 0.01, 0.98, 0.9))
                draw_episode(ax, frame, (first_seen >= 0) & (first_seen <= t), poses[:t + 1], steps=len(poses))
                ax.set_title(f"{title}  step {t}", fontsize=8)
                writer.grab_frame()
    return path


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

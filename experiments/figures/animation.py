"""One episode of our agent as an animation, one frame per step: on the left its path so far over the
MiniGrid picture of the world (the agent drawn where it is), in the middle its map as it stood after that
step (`map_graph`), on the right the negative expected free energy of each policy it scored at that step,
best first, coloured by the policy's first action.

A ``.gif`` is written with Pillow (matplotlib's ``PillowWriter``), an ``.mp4`` with ffmpeg
(``FFMpegWriter``), which must be on ``PATH`` (:func:`check_animation_path`). Frames are drawn on one
:class:`~matplotlib.figure.Figure` (no pyplot) and the file is replaced whole (`experiments.files`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from aifgraph.envs import ACTION_NAMES, World
from aifgraph.envs.world import Cell
from aifgraph.experiments.agents import MapSnapshot, PlanSnapshot
from aifgraph.experiments.files import atomic_path

from .canvas import world_picture
from .map_graph import draw_map, map_limits
from .path import draw_path

FORMATS = (".gif", ".mp4")
"""The file types an animation is written as, by suffix."""
DEFAULT_FPS = 2
"""Frames (steps) per second."""
DPI = 80
FIGURE_INCHES = (13.0, 4.6)
ACTION_CMAP = "tab10"
"""The colour of each first action in the EFE panel (the action's index)."""


class _Pillow(PillowWriter):
    """``PillowWriter`` that names the format (the temporary file it writes has no ``.gif`` suffix)."""

    def finish(self):
        self._frames[0].save(self.outfile, format="GIF", save_all=True, append_images=self._frames[1:],
                             duration=int(1000 / self.fps), loop=0)


def check_animation_path(path: str | Path) -> Path:
    """``path`` if an animation can be written there: its suffix is one of :data:`FORMATS`, and for ``.mp4``
    ffmpeg is on ``PATH``. ValueError otherwise, saying which."""
    path = Path(path)
    if path.suffix.lower() not in FORMATS:
        raise ValueError(f"an animation is a {' or '.join(FORMATS)} file, got {path.name!r}")
    if path.suffix.lower() == ".mp4" and not FFMpegWriter.isAvailable():
        raise ValueError(f"writing {path.name} needs ffmpeg on PATH (not found); write a .gif instead")
    return path


def animation_writer(path: Path, fps: int):
    """The matplotlib writer of an animation file (its suffix, checked by :func:`check_animation_path`)."""
    if path.suffix.lower() == ".gif":
        return _Pillow(fps=fps)
    return FFMpegWriter(fps=fps, extra_args=["-f", "mp4"])


def episode_animation(world: World, start: Cell, poses: Sequence[Cell], maps: Sequence[MapSnapshot],
                      plans: Sequence[PlanSnapshot], path: str | Path, fps: int = DEFAULT_FPS,
                      title: str = "") -> Path:
    """Write the animation of one episode to ``path`` (module docstring) and return the path.

    Args:
        world: the world; start: the true start room (the origin of the agent's frame).
        poses: the true ``(row, col)`` at each step; one frame per pose.
        maps: the agent's map after each step (``len(maps) == len(poses)``).
        plans: the agent's plans (a step without one, e.g. while lost, shows an empty EFE panel).
        fps: frames per second (an int >= 1).
        title: the animation's title (default: the world's name).
    """
    path = check_animation_path(path)
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps < 1:
        raise ValueError(f"fps must be an int >= 1, got {fps!r}")
    if len(maps) != len(poses) or not poses:
        raise ValueError(f"one map per step is needed: {len(poses)} poses, {len(maps)} maps")
    by_step = {plan.step: plan for plan in plans}
    limits = map_limits(list(maps), world, start)
    pictures: dict[Cell, object] = {}
    steps = len(poses)
    figure = Figure(figsize=FIGURE_INCHES, dpi=DPI)  # a fixed layout: constrained layout per frame is slow
    with atomic_path(path) as temporary:
        writer = animation_writer(path, int(fps))
        with writer.saving(figure, str(temporary), DPI):
            for t in range(steps):
                here = tuple(int(v) for v in poses[t])
                if here not in pictures:
                    pictures[here] = world_picture(world, here)
                figure.clear()
                left, middle, right = figure.subplots(1, 3, width_ratios=[1.0, 1.0, 1.1],
                                                      gridspec_kw=dict(left=0.01, right=0.99, top=0.87,
                                                                       bottom=0.12, wspace=0.12))
                draw_path(left, pictures[here], poses[:t + 1], steps)
                left.set_title(f"step {t}: room {here}", fontsize=9)
                draw_map(middle, maps[t], world, start, limits)
                middle.set_title(f"its map: {maps[t].poses.shape[0]} states", fontsize=9)
                _draw_efe(right, by_step.get(t))
                figure.suptitle(title or world.name, fontsize=10)
                writer.grab_frame()
    return path


def _draw_efe(ax, plan: PlanSnapshot | None) -> None:
    """The ``neg_efe`` of each policy of ``plan``, best first, a bar per policy coloured by its first action."""
    if plan is None:
        ax.set_axis_off()
        ax.set_title("no plan at this step", fontsize=9)
        return
    order = np.argsort(-plan.neg_efe, kind="stable")
    first = plan.policies[order, 0]
    cmap = colormaps[ACTION_CMAP]
    ax.vlines(np.arange(order.size), 0.0, plan.neg_efe[order], colors=[cmap(int(a)) for a in first],
              linewidth=max(0.5, 300 / order.size))
    ax.axhline(0.0, color="0.5", linewidth=0.5)
    ax.legend(handles=[Patch(color=cmap(int(a)), label=ACTION_NAMES[a]) for a in sorted(set(first.tolist()))],
              title="first action", fontsize=7, title_fontsize=7, loc="lower left")
    ax.set_xlabel(f"the {order.size} policies, best first", fontsize=8)
    ax.set_ylabel("-G (nats), larger is more desirable", fontsize=8)
    ax.set_title(f"chose {ACTION_NAMES[plan.action]}", fontsize=9)
    ax.tick_params(labelsize=7)

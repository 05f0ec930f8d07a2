"""The expected free energy of imagined trajectories around the agent at chosen steps (as the paper's T-maze
figure): from the agent's plan, each policy drawn as the path of poses it is predicted to reach, darker =
more desirable (larger ``neg_efe``)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import patheffects
from matplotlib.collections import LineCollection
from matplotlib.colors import Normalize

from aifgraph.envs import World
from aifgraph.envs.world import Cell
from aifgraph.experiments.agents import PlanSnapshot

from .canvas import new_figure, save, world_picture

EFE_CMAP = "Greys"
"""More desirable policies are darker."""
PANELS = 4
"""Steps shown by default."""


def chosen_steps(plans: Sequence[PlanSnapshot], until: int | None, count: int = PANELS) -> list[int]:
    """``count`` steps spread evenly from the first snapshot to ``until`` (the exploration's end; the last
    snapshot when None), among those with a snapshot."""
    steps = [p.step for p in plans]
    if not steps:
        return []
    last = steps[-1] if until is None else min(until, steps[-1])
    wanted = np.linspace(steps[0], last, count).round().astype(int)
    picked = [min(steps, key=lambda s: abs(s - w)) for w in wanted]
    return list(dict.fromkeys(picked))


def efe_figure(world: World, start: Cell, plans: Sequence[PlanSnapshot], steps: Sequence[int],
               path: str | Path, title: str = "") -> Path:
    """One panel per step of ``steps`` (those in ``plans``): the world with the agent, and each policy's
    imagined path (agent frame shifted by the true ``start``) coloured by its ``neg_efe`` on that step's
    scale, most desirable on top. Write a PNG to ``path``."""
    by_step = {p.step: p for p in plans}
    shown = [by_step[s] for s in steps if s in by_step]
    if not shown:
        raise ValueError(f"steps {list(steps)} have no plan snapshot (snapshots at {sorted(by_step)[:10]}...)")
    figure = new_figure(3.4 * len(shown), 3.4)
    axes = np.atleast_1d(figure.subplots(1, len(shown)))
    for ax, plan in zip(axes, shown):
        here = tuple(int(v) for v in np.asarray(plan.pose) + np.asarray(start))
        picture = world_picture(world, here)
        ax.imshow(picture.image, alpha=0.55)
        order = np.argsort(plan.neg_efe)
        cells = plan.imagined[order] + np.asarray(start)
        xy = picture.room_xy(cells.reshape(-1, 2)).reshape(cells.shape[0], cells.shape[1], 2)
        norm = Normalize(plan.neg_efe.min(), max(plan.neg_efe.max(), plan.neg_efe.min() + 1e-9))
        lines = LineCollection(list(xy), cmap=EFE_CMAP, norm=norm, linewidths=2.2, capstyle="round",
                               joinstyle="round",
                               path_effects=[patheffects.withStroke(linewidth=3.6, foreground="white")])
        lines.set_array(plan.neg_efe[order])
        ax.add_collection(lines)
        ax.scatter(*xy[0, 0], s=160, marker="o", facecolor="tab:red", edgecolor="white", linewidth=1.5, zorder=4,
                   label="agent")
        ax.scatter(*xy[-1, -1], s=190, marker="*", facecolor="black", edgecolor="white", linewidth=1.0, zorder=5,
                   label="end of the best policy")
        ax.set_axis_off()
        ax.set_title(f"step {plan.step}: best -G {plan.neg_efe.max():.2f}", fontsize=9)
        figure.colorbar(lines, ax=ax, shrink=0.6, label="-G (nats), darker = more desirable")
    axes[0].legend(loc="lower left", bbox_to_anchor=(0.0, -0.12), fontsize=7, ncol=2, frameon=False)
    figure.suptitle(title or f"expected free energy of the {shown[0].policies.shape[0]} policies: each drawn along "
                    "the poses it is predicted to reach", fontsize=9)
    return save(figure, path)

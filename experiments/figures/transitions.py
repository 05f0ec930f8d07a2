"""Our agent's transition matrices, one per action, reordered into the true cell order (the paper's
transition plot): ``B[next cell, cell, action]`` as an image, the true transitions marked."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from aifgraph.envs import ACTION_NAMES, World
from aifgraph.envs.world import Cell
from aifgraph.experiments.episode import cell_to_state
from aifgraph.experiments.scoring import UNMAPPED
from aifgraph.models.navigation.agent import NavigationAgent

from .canvas import new_figure, save

TRANSITION_CMAP = "Blues"


def reordered_transitions(agent: NavigationAgent, world: World, start: Cell) -> np.ndarray:
    """``(n_rooms, n_rooms, 5)`` the agent's ``B[next, prev, action]`` on the states of the true rooms, in room
    order (``World.rooms``); NaN in the rows and columns of rooms the agent has no state for."""
    mapping = cell_to_state(agent, world, start)
    B = agent.model.transition_tensor()
    n = world.n_rooms
    out = np.full((n, n, B.shape[2]), np.nan)
    mapped = np.flatnonzero(mapping != UNMAPPED)
    out[np.ix_(mapped, mapped, np.arange(B.shape[2]))] = B[np.ix_(mapping[mapped], mapping[mapped],
                                                                  np.arange(B.shape[2]))]
    return out


def transitions_figure(agent: NavigationAgent, world: World, start: Cell, path: str | Path, title: str = "") -> Path:
    """One panel per action: the reordered ``B`` (:func:`reordered_transitions`); a ring marks each true
    transition. Write a PNG to ``path``."""
    B = reordered_transitions(agent, world, start)
    n = world.n_rooms
    figure = new_figure(2.2 * B.shape[2] + 0.8, 3.2)
    axes = figure.subplots(1, B.shape[2], sharey=True)
    labels = [f"{r},{c}" for r, c in world.rooms]
    ticks = np.arange(n) if n <= 16 else np.arange(0, n, max(1, n // 8))
    for a, ax in enumerate(axes):
        image = ax.imshow(np.ma.masked_invalid(B[:, :, a]), cmap=TRANSITION_CMAP, vmin=0.0, vmax=1.0,
                          interpolation="nearest")
        ax.scatter(np.arange(n), world.successors[:, a], s=40 if n <= 16 else 12, facecolor="none", edgecolor="tab:red", linewidth=0.8)
        ax.set_title(ACTION_NAMES[a], fontsize=9)
        ax.set_xticks(ticks, [labels[i] for i in ticks], rotation=90, fontsize=6)
        ax.set_yticks(ticks, [labels[i] for i in ticks], fontsize=6)
        ax.set_xlabel("from room (row,col)", fontsize=7)
        ax.set_facecolor("0.85")
    axes[0].set_ylabel("to room", fontsize=7)
    figure.colorbar(image, ax=list(axes), shrink=0.8, label="P(next | prev, action)")
    figure.suptitle(title or "learnt transitions in true room order (red rings: the true ones; grey: no state)",
                    fontsize=9)
    return save(figure, path)

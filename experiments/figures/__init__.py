"""The figures, matplotlib (Agg canvas, no pyplot), PNG, one module per figure:

- `bars`: the paper's two bar charts (structure learned, rooms visited) for a sweep, beside its published
  numbers;
- for one episode: `path` (the path over the MiniGrid picture of the world), `map_graph` (our agent's learnt
  topological map), `transitions` (its transition matrices in true room order) and `efe` (the expected free
  energy of imagined trajectories at chosen steps);
- `animation`: one episode of our agent as a GIF or MP4, a frame per step (``aifgraph explore --animate``).

:func:`sweep_figures` and :func:`episode_figures` draw the set that ``aifgraph reproduce`` and ``aifgraph
explore`` write.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

from aifgraph.envs import World
from aifgraph.experiments.agents import RunOutcome
from aifgraph.experiments.summary import CellSummary, OracleSummary

from .bars import bar_chart
from .efe import chosen_steps, efe_figure
from .map_graph import map_figure
from .path import path_figure
from .transitions import transitions_figure

BAR_CHARTS = {"structure": "structure_learned.png", "discovery": "rooms_discovered.png"}
EPISODE_FIGURES = {"path": "path.png", "map": "map.png", "transitions": "transitions.png", "efe": "efe.png"}
FIGURE_ROOM_LIMIT = 1024
"""Largest world (in rooms) whose episode figures are drawn: beyond it the pictures (a MiniGrid rendering, a
node per state, ``n x n`` transition panels) cost more memory and time than the episode, and show nothing
legible. ``aifgraph explore`` and ``goal`` skip them above it and say so."""


def sweep_figures(cells: Sequence[CellSummary], oracle: Mapping[str, OracleSummary], out_dir: str | Path) -> list[Path]:
    """The two bar charts of a sweep, written into ``out_dir``."""
    out = Path(out_dir)
    return [bar_chart(cells, oracle, measure, out / name) for measure, name in BAR_CHARTS.items()]


def episode_figures(world: World, outcome: RunOutcome, out_dir: str | Path) -> list[Path]:
    """The figures of one episode, written into ``out_dir``: the path for every agent; the map, the
    transitions and the EFE for our agent (the CSCG runner keeps no model to draw)."""
    out = Path(out_dir)
    label = outcome.summary["label"]
    paths = [path_figure(world, outcome.poses, out / EPISODE_FIGURES["path"],
                         title=f"{world.name}, {label}: {len(outcome.poses) - 1} steps (dark to light)")]
    if outcome.agent is None:
        return paths
    paths.append(map_figure(outcome.agent, world, outcome.start, out / EPISODE_FIGURES["map"],
                            title=f"{world.name}, {label}: learnt map, {outcome.agent.model.num_states} states"))
    paths.append(transitions_figure(outcome.agent, world, outcome.start, out / EPISODE_FIGURES["transitions"]))
    if outcome.plans:
        steps = chosen_steps(outcome.plans, outcome.summary.get("steps_discovery"))
        paths.append(efe_figure(world, outcome.start, outcome.plans, steps, out / EPISODE_FIGURES["efe"]))
    return paths

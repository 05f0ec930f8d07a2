"""One exploration episode of a cell-level agent in a MiniGrid world, and its score.

The agent side gets only the egocentric environment (`envs.minigrid_cells.EgocentricMiniGrid`): observations
in, MiniGrid actions out. The scorer side reads the task's truth (`envs.cell_truth`) and which world cells each
view showed (`MiniGridTask.seen`), and never passes either to the agent.

Steps count actions: step ``t`` is the moment after the ``t``-th action (step 0: the first view). The episode
stops at the first of: every reachable cell seen (unless ``stop_at_full_coverage=False``), the agent has
nothing left to explore (``act()`` returns None), the episode ended (a goal or lava entered), the step limit
(default :func:`default_step_limit`). CPU per step is the agent's own (``act`` and ``observe``), not the
simulator's.

Agents (:data:`CELL_AGENTS`) follow :class:`CellAgent`'s interface: ``act() -> action | None`` and
``observe(action, obs)``, built from the first observation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from aifgraph.envs.egocentric import ACTION_NAMES
from aifgraph.envs.minigrid_cells import MiniGridTask
from aifgraph.experiments.cell_scoring import place_map_errors
from aifgraph.experiments.hierarchical import HierarchicalAgent
from aifgraph.models.cells import CellMap, PlaceMap
from aifgraph.planners.cell_efe import NearestViewExplorer
from aifgraph.planners.cell_exploration import NearestFrontier, NoveltyWalker, RandomWalk

STEPS_PER_CELL = 20
"""The default step limit per reachable cell."""

CELL_AGENTS = {
    "frontier": "nearest-frontier exploration (Yamauchi 1997): shortest path to the nearest seen passable cell "
                "facing an unseen one",
    "novelty": "count-based novelty walker: the move to the least-visited pose",
    "random": "random walk over the turns and, when the cell ahead can be entered, forward",
    "hierarchical": "three levels: motion (of the nearest views onto cells never seen, the one of least expected "
                    "free energy), places (the map cut at doorways, recognised by position) and the cognitive map "
                    "(the paper's model over places: it names the exit to take once a place is explored)",
    "motion_places": "the hierarchical agent without its cognitive map: the nearest views onto cells never seen "
                     "anywhere, ranked by expected free energy; its places are mapped and scored",
}
"""The cell-level agents by name."""
_EXPLORERS = {"frontier": NearestFrontier, "novelty": NoveltyWalker, "random": RandomWalk}


class CellAgent(Protocol):
    """What the runner needs of a cell-level agent (``place_map``: None for an agent with no map of places)."""

    cell_map: CellMap
    place_map: PlaceMap | None

    def act(self) -> int | None:
        """MiniGrid's next action, or None when the agent has nothing left to explore."""
        ...

    def observe(self, action: int, obs) -> None:
        """Take in the observation that followed ``action``."""
        ...


class Explorer:
    """A :class:`CellMap` and a policy choosing from it: one of the baselines of `planners.cell_exploration`,
    or the hierarchical agent's motion level (`planners.cell_efe`) with its place level (:class:`PlaceMap`,
    updated after each view).

    Args:
        name: a key of :data:`CELL_AGENTS`.
        obs: the first observation.
        seed: the seed of the agent's own generator (its tie-breaking and random moves).
        policy: a policy to choose in place of the agent's own (``choose(cell_map, rng) -> action | None``;
            for ablations), or None.
        slip: the map's belief that a ``forward`` fails (`models.cells.CellMap`; 0: dead reckoning).
    """

    def __init__(self, name: str, obs, seed: int, policy=None, slip: float = 0.0) -> None:
        self.cell_map = CellMap(obs, slip=slip)
        self.policy = (NearestViewExplorer() if name == "motion_places" else _EXPLORERS[name]()) if policy is None \
            else policy
        self.rng = np.random.default_rng([seed, 0x5EED])
        self.place_map = PlaceMap() if name == "motion_places" else None
        if self.place_map is not None:
            self.place_map.update(self.cell_map)

    def act(self) -> int | None:
        return self.policy.choose(self.cell_map, self.rng)

    def observe(self, action: int, obs) -> None:
        self.cell_map.update(action, obs)
        if self.place_map is not None:
            self.place_map.update(self.cell_map)


def make_agent(name: str, obs, seed: int, slip: float = 0.0) -> CellAgent:
    """The cell-level agent ``name`` (a key of :data:`CELL_AGENTS`) from its first observation, its map
    believing that a ``forward`` fails with probability ``slip``."""
    check_agent_name(name)
    if name == "hierarchical":
        return HierarchicalAgent(obs, seed, slip=slip)
    return Explorer(name, obs, seed, slip=slip)


def check_agent_name(name: str) -> str:
    if name not in CELL_AGENTS:
        raise ValueError(f"unknown cell-level agent {name!r}; choose from {', '.join(CELL_AGENTS)}")
    return name


def default_step_limit(task: MiniGridTask) -> int:
    """:data:`STEPS_PER_CELL` times the reachable cells (the task must have been reset)."""
    return STEPS_PER_CELL * task.truth.n_reachable


@dataclass
class CellEpisode:
    """One episode: its summary (``summary.json``), its trace (one row per step), the agent at the end.

    Attributes:
        poses: the true ``(x, y, heading)`` at each step (index ``t`` = step ``t``).
        actions: the action taken at each step but the last.
        seen_count: reachable cells seen by each step.
        first_seen: ``(W, H)`` ints, the step at which each world cell was first seen (-1: never).
    """

    summary: dict
    agent: CellAgent
    poses: list[tuple[int, int, int]] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    seen_count: list[int] = field(default_factory=list)
    first_seen: np.ndarray | None = None

    @property
    def seen(self) -> np.ndarray:
        """``(W, H)`` bools: the world cells seen by the end."""
        return self.first_seen >= 0

    def coverage_curve(self) -> tuple[list[int], list[float]]:
        """``(steps, coverage)``: the steps at which the coverage changed (step 0 first) and its value from
        each on."""
        counts = np.asarray(self.seen_count)
        changes = np.flatnonzero(np.diff(counts, prepend=-1))
        total = self.summary["reachable_cells"]
        return changes.tolist(), (counts[changes] / total).tolist()

    @property
    def steps(self) -> list[dict]:
        """The trace: ``{"step", "pose", "action", "coverage"}`` per step (no action at the last)."""
        total = self.summary["reachable_cells"]
        return [{"step": t, "pose": list(pose), "action": ACTION_NAMES[self.actions[t]] if t < len(self.actions)
                 else None, "coverage": self.seen_count[t] / total} for t, pose in enumerate(self.poses)]


def run_cell_episode(task: MiniGridTask, agent: str, seed: int, max_steps: int | None = None,
                     stop_at_full_coverage: bool = True,
                     on_step: Callable[[int, int], None] | None = None,
                     build: Callable[[object, int], CellAgent] | None = None,
                     slip: float | None = None) -> CellEpisode:
    """Run ``agent`` (a name of :data:`CELL_AGENTS`) in ``task`` reset with ``seed`` (module docstring);
    ``build(obs, seed)`` makes the agent in place of :func:`make_agent` (a variant of ``agent``, for
    ablations; the summary still names ``agent``). ``slip`` is the agent's belief that a ``forward`` fails
    (`models.cells.CellMap`; 0: dead reckoning); None, the task's own rate (`MiniGridTask`'s ``slip``, a
    parameter of the agent's model like the view size, not a state of the world).

    Returns:
        the :class:`CellEpisode`; its summary holds ``env``, ``agent``, ``seed``, ``start`` (true ``x, y``),
        ``reachable_cells``, ``rooms``, ``coverage``, ``steps_coverage`` (first step at which every reachable
        cell had been seen, or None), ``steps_run``, ``max_steps``, ``finished`` (the agent said it had nothing
        left to explore), ``terminated`` (the episode ended), ``map_correct`` / ``rooms_mapped_twice`` /
        ``false_edges`` / ``places`` / ``rooms_without_place`` of the final map of places
        (`experiments.cell_scoring`; the first four None for an agent with no map of places),
        ``pose_conflicts`` (views that disagreed with the agent's map), ``slip`` (the task's) and
        ``agent_slip``, ``cpu_ms_per_step_median`` and ``cpu_seconds`` (the agent's).
    """
    check_agent_name(agent)
    agent_slip = task.slip if slip is None else slip
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an int >= 0, got {seed!r}")
    obs, _ = task.env.reset(seed=int(seed))
    truth = task.truth
    limit = default_step_limit(task) if max_steps is None else max_steps
    if isinstance(limit, bool) or not isinstance(limit, (int, np.integer)) or limit < 1:
        raise ValueError(f"max_steps must be None or an int >= 1, got {max_steps!r}")
    first_seen = np.full(task.shape, -1, dtype=np.int64)
    episode = CellEpisode(summary={}, agent=None, first_seen=first_seen)  # type: ignore[arg-type]

    def look() -> int:
        xs, ys = task.seen()
        fresh = first_seen[xs, ys] < 0
        first_seen[xs[fresh], ys[fresh]] = len(episode.actions)
        episode.poses.append(task.pose)
        before = episode.seen_count[-1] if episode.seen_count else 0
        episode.seen_count.append(before + int(truth.reachable[xs[fresh], ys[fresh]].sum()))
        return episode.seen_count[-1]

    began = time.process_time()
    explorer = make_agent(agent, obs, int(seed), agent_slip) if build is None else build(obs, int(seed))
    cpu = [time.process_time() - began]
    episode.agent = explorer
    steps_coverage = 0 if look() == truth.n_reachable else None
    finished = terminated = False
    while len(episode.actions) < limit and not terminated:
        if steps_coverage is not None and stop_at_full_coverage:
            break
        began = time.process_time()
        action = explorer.act()
        cpu.append(time.process_time() - began)
        if action is None:
            finished = True
            break
        obs, _, terminated, _, _ = task.env.step(action)
        began = time.process_time()
        explorer.observe(action, obs)
        cpu[-1] += time.process_time() - began
        episode.actions.append(int(action))
        if look() == truth.n_reachable and steps_coverage is None:
            steps_coverage = len(episode.actions)
        if on_step is not None:
            on_step(len(episode.actions), limit)
    scored = ({"map_correct": None, "rooms_mapped_twice": None, "false_edges": None, "places": None}
              if explorer.place_map is None else place_map_errors(explorer.place_map, explorer.cell_map, truth))
    episode.summary = {
        "env": task.name, "agent": agent, "description": CELL_AGENTS[agent], "seed": int(seed),
        "start": list(truth.start), "reachable_cells": truth.n_reachable, "rooms": truth.n_rooms,
        "coverage": truth.coverage(episode.seen), "steps_coverage": steps_coverage, "steps_run": len(episode.actions),
        "max_steps": int(limit), "finished": finished, "terminated": bool(terminated),
        **scored, "pose_conflicts": explorer.cell_map.conflicts, "slip": task.slip,
        "agent_slip": explorer.cell_map.slip,
        "cpu_ms_per_step_median": float(np.median(cpu)) * 1e3, "cpu_seconds": float(np.sum(cpu)),
    }
    return episode

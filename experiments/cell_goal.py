"""Goal mode at cell level: explore a MiniGrid world with the hierarchical agent, then reach a goal on what it
learnt, and score the path against the shortest one.

A goal is an object (``goal``, ``key``, ``ball``, ``box``: MiniGrid's names) or a floor colour (one of the
project's colour names or indices, `envs.palette`; the rooms of a world built tile by tile have one each).
It is *reached* on the step the agent enters a cell of that colour or the goal square, or faces the other
objects from a cell next to them. The episode: the hierarchical agent explores until it has nothing left to
explore (or the exploration's step limit), then seeks the goal (`experiments.hierarchical`); the goal phase
is scored from the pose where exploration ended.

``shortest`` is the fewest primitive actions from that pose to reach the goal on the true grid (turns,
forward moves, a toggle before each closed door), by Dijkstra over poses; ``ratio`` is the agent's actions
over it.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from minigrid.core.constants import OBJECT_TO_IDX

from aifgraph.envs.egocentric import FLOOR, GOAL, HEADING_VECTORS, ahead_of, openable, standable
from aifgraph.envs.minigrid_cells import MiniGridTask
from aifgraph.envs.palette import COLOUR_NAMES
from aifgraph.experiments.cell_episode import run_cell_episode

GOAL_OBJECTS = ("goal", "key", "ball", "box")
"""The objects a goal may name."""
GOAL_STEPS_PER_CELL = 4
"""The goal phase's default step limit per reachable cell."""


@dataclass(frozen=True)
class Goal:
    """What to reach: ``kind`` ``"object"`` (``code`` MiniGrid's object type) or ``"colour"`` (``code`` a floor
    colour index), and its ``name``."""

    kind: str
    code: int
    name: str

    @property
    def enters(self) -> bool:
        """The goal is reached by standing on it (a colour, the goal square), not by facing it."""
        return self.kind == "colour" or self.code == GOAL

    def cells(self, codes: np.ndarray) -> np.ndarray:
        """``(W, H)`` bools: the cells of encoded cells ``codes`` ``(W, H, 3)`` that hold the goal."""
        if self.kind == "colour":
            return (codes[..., 0] == FLOOR) & (codes[..., 1] == self.code)
        return codes[..., 0] == self.code

    def poses(self, codes: np.ndarray) -> np.ndarray:
        """``(W, H, 4)`` bools: the poses that reach the goal (on a goal cell, or facing a goal object from the
        cell before it)."""
        if self.enters:
            return np.repeat(self.cells(codes)[..., None], 4, axis=2)
        return self.facing(codes)

    def facing(self, codes: np.ndarray) -> np.ndarray:
        """``(W, H, 4)`` bools: the poses facing a goal cell from the cell before it."""
        return ahead_of(self.cells(codes))


def parse_goal(text: str | int) -> Goal:
    """The :class:`Goal` named by ``text``: an object of :data:`GOAL_OBJECTS`, a colour name or a colour index.

    Raises:
        ValueError: anything else.
    """
    if isinstance(text, (int, np.integer)) and not isinstance(text, bool) or str(text).isdigit():
        index = int(text)
        return Goal("colour", index, COLOUR_NAMES[index] if index < len(COLOUR_NAMES) else f"colour {index}")
    if text in GOAL_OBJECTS:
        return Goal("object", OBJECT_TO_IDX[text], text)
    if text in COLOUR_NAMES:
        return Goal("colour", COLOUR_NAMES.index(text), text)
    raise ValueError(f"unknown goal {text!r}: give an object ({', '.join(GOAL_OBJECTS)}), a colour name "
                     f"({', '.join(COLOUR_NAMES[:6])}, ...) or a colour index")


def shortest_moves(grid: np.ndarray, pose: tuple[int, int, int], goal: Goal) -> int | None:
    """The fewest actions from ``pose`` ``(x, y, heading)`` that reach ``goal`` on the encoded grid ``grid``
    ``(W, H, 3)`` (module docstring), or None when it cannot be reached."""
    width, height = grid.shape[:2]
    reach = goal.poses(grid)
    walk = standable(grid) | (goal.cells(grid) if goal.enters else False)
    door = openable(grid)
    best = {tuple(pose): 0}
    queue = [(0, tuple(pose))]
    while queue:
        cost, (x, y, heading) = heapq.heappop(queue)
        if cost > best[(x, y, heading)]:
            continue
        if reach[x, y, heading]:
            return cost
        dx, dy = HEADING_VECTORS[heading]
        steps = [((x, y, (heading - 1) % 4), 1), ((x, y, (heading + 1) % 4), 1)]
        if 0 <= x + dx < width and 0 <= y + dy < height:
            if walk[x + dx, y + dy]:
                steps.append(((x + dx, y + dy, heading), 1))
            elif door[x + dx, y + dy]:
                steps.append(((x + dx, y + dy, heading), 2))
        for nxt, extra in steps:
            if cost + extra < best.get(nxt, 1 << 60):
                best[nxt] = cost + extra
                heapq.heappush(queue, (cost + extra, nxt))
    return None


def run_cell_goal(task: MiniGridTask, goal: str | int, seed: int, max_steps: int | None = None,
                  build=None) -> dict:
    """Explore ``task`` reset with ``seed``, then reach ``goal`` (module docstring); ``build(obs, seed)`` makes
    the hierarchical agent in place of the default one (a variant, `experiments.cell_episode.run_cell_episode`).
    Returns the summary:
    ``env``, ``goal``, ``seed``, ``explore_steps``, ``map_correct``, ``start`` (the true pose where the goal
    phase began), ``reached`` (bool), ``steps`` (actions of the goal phase until reached, or until the agent
    stopped), ``shortest``, ``ratio`` (None when not reached; 1 for no step where none was needed),
    ``by_cognitive_map`` (the route was chosen by the top level), ``slip`` (the task's probability that a
    ``forward`` fails, which the agent believes too; the shortest path counts none).

    Raises:
        ValueError: an unknown goal, or one the world does not hold within reach.
    """
    target = parse_goal(goal)
    explored = run_cell_episode(task, "hierarchical", seed, stop_at_full_coverage=False, build=build)
    agent = explored.agent
    grid = task.grid_codes()
    if not (target.cells(grid) & _within_reach(task)).any():
        raise ValueError(f"no {target.name} within reach in {task.name}")
    start = task.pose
    shortest = shortest_moves(grid, start, target)
    limit = GOAL_STEPS_PER_CELL * task.truth.n_reachable if max_steps is None else max_steps
    agent.seek(target)
    reach = target.poses(grid)  # the goal's cells do not move; only doors change as the agent opens them
    steps, reached = 0, bool(reach[task.pose])
    while not reached and steps < limit:
        action = agent.act()
        if action is None:
            break
        obs, *_ = task.env.step(action)
        agent.observe(action, obs)
        steps += 1
        reached = bool(reach[task.pose])
    return {"env": task.name, "goal": target.name, "seed": int(seed), "explore_steps": explored.summary["steps_run"],
            "map_correct": explored.summary["map_correct"], "start": list(start), "reached": bool(reached),
            "steps": steps, "shortest": shortest,
            "ratio": None if not reached else steps / shortest if shortest else 1.0 if steps == 0 else float("inf"),
            "by_cognitive_map": agent.goal_by_cognitive_map, "slip": task.slip}


def _within_reach(task: MiniGridTask) -> np.ndarray:
    return task.truth.reachable | ahead_of(task.truth.reachable).any(axis=2)

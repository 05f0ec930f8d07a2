"""The hierarchical agent for MiniGrid worlds: three levels, each a model with its own beliefs, from the
egocentric view alone.

- *Motion* (`models.cells.CellMap`, `planners.cell_efe`): the pose by dead reckoning checked against the view,
  the cells seen; it moves to the nearest view onto cells never seen that would reveal the most (expected free
  energy), within the place the levels above name, or through the exit they chose.
- *Places* (`models.cells.PlaceMap`): the map cut into places at doorways, recognised by position, each with
  its appearance and its exits by compass side.
- *Cognitive map* (`models.navigation.NavigationAgent`, the paper's pose-state-observation model, used
  unchanged through its room-level interface): places are its states, a place's appearance its colour, its
  exits its door sense, and ``LEFT, RIGHT, UP, DOWN`` through an exit its actions; it imagines the place
  behind an exit not taken yet and chooses exits by expected free energy.

One cycle: the motion level explores the current place until no view onto an unseen cell is left within it;
then the cognitive map takes the place as an observation and names an exit; the motion level walks through
it, and on arrival in another place the cycle starts again. When the cognitive map names no usable exit
(``STAY``, or a side without a doorway), the motion level explores the nearest unseen cells anywhere until
the agent is in another place. Without the cognitive map (``cognitive_map=False``) the motion level explores
the nearest unseen cells anywhere all along.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from aifgraph.envs.egocentric import FLOOR, FORWARD
from aifgraph.envs.world import MOVES
from aifgraph.models.cells import CellMap, PlaceMap
from aifgraph.models.navigation import IMPROVED, NavigationAgent, NavigationConfig
from aifgraph.planners.cell_efe import NearestViewExplorer

MOVE_HEADING = {0: 2, 1: 0, 2: 3, 3: 1}
"""The MiniGrid heading of each of the room level's moves ``LEFT, RIGHT, UP, DOWN`` (``-x, +x, -y, +y``)."""
_STEP = {0: (-1, 0), 1: (1, 0), 2: (0, -1), 3: (0, 1)}


class HierarchicalAgent:
    """The three levels and their cycle (module docstring).

    Args:
        obs: the first observation.
        seed: the seed of the agent's generators.
        config: the cognitive map's configuration (a room-level `NavigationConfig`; door sense on).
        cognitive_map: use the top level (else the motion and place levels alone).
        epistemic: the motion level ranks its nearest views by what they would reveal.

    Attributes:
        top_steps: observations the cognitive map took (one per place explored).
        exits_taken: exits the cognitive map named and the motion level carried out.
    """

    def __init__(self, obs, seed: int, config: NavigationConfig = IMPROVED, cognitive_map: bool = True,
                 epistemic: bool = True) -> None:
        if cognitive_map and not config.door_sense:
            raise ValueError("the cognitive map reads a place's exits as its door sense: config.door_sense=True")
        self.cell_map = CellMap(obs)
        self.place_map = PlaceMap()
        self.place_map.update(self.cell_map)
        self.rng = np.random.default_rng([seed, 0x5EED])
        self.motion = NearestViewExplorer(epistemic)
        self.top = NavigationAgent(config, seed=[seed, 1]) if cognitive_map else None
        self._colours: dict[int, int] = {}
        self._exit: tuple[int, int] | None = None  # (move, the place it leaves)
        self._roaming_from: int | None = None  # the place the motion level explores anywhere from
        self._last_place: int | None = None
        self.top_steps = 0
        self.exits_taken = 0
        self._place_pose: dict[int, tuple[int, int]] = {}  # each place's pose in the cognitive map's frame
        self._goal = None
        self.goal_by_cognitive_map = False
        """In goal mode: the cognitive map chose the route (a colour goal it has seen), else the motion level."""

    def seek(self, goal) -> None:
        """Goal mode (after exploring): reach ``goal`` (an `experiments.cell_goal.Goal`). A floor colour the
        cognitive map has seen as a place's appearance, from a place it has stepped in, is sought by the
        cognitive map in its goal mode (the paper's agent with that colour preferred, on the map it learnt,
        from the current place's pose), which names exits until the agent stands in such a place; anything
        else (an object, a colour or a place the cognitive map never took in, places the motion level alone
        walked) by the motion level's shortest path on its map to a pose that reaches it."""
        self._goal, self._exit, self._roaming_from = goal, None, None
        code = goal.code + 256 * FLOOR if goal.kind == "colour" else None
        i, j, _ = self.cell_map.canvas_pose
        pose = self._place_pose.get(self.place_map.place_at(i, j))
        self.goal_by_cognitive_map = self.top is not None and code in self._colours and pose is not None
        if self.goal_by_cognitive_map:
            config = replace(self.top.config, goal_colour=self._colours[code])
            self.top = NavigationAgent(config, seed=self.rng.integers(2**63), model=self.top.model, pose=pose)
            self._last_place = None

    def act(self) -> int | None:
        if self._goal is not None:
            return self._seek()
        frontier = self.cell_map.frontier_poses()
        if self.top is None or not frontier.any():  # nothing left unseen: finished
            return self.motion.choose(self.cell_map, self.rng, frontier)
        i, j, _ = self.cell_map.canvas_pose
        here = self.place_map.place_at(i, j)
        if self._exit is not None and here >= 0 and here != self._exit[1]:
            self._exit = None  # arrived
            self.exits_taken += 1
        if self._roaming_from is not None and here >= 0 and here != self._roaming_from:
            self._roaming_from = None
        if self._exit is None and self._roaming_from is None and here >= 0:
            inside = frontier & (self.place_map.cell_place == here)[..., None]
            if inside.any():
                action = self.motion.choose(self.cell_map, self.rng, inside)
                if action is not None:
                    return action
            move = self._ask(here)
            if move is None:
                self._roaming_from = here
            else:
                self._exit = (move, here)
        if self._exit is not None:
            action = self.motion.choose(self.cell_map, self.rng, self._through(*self._exit))
            if action is not None:
                return action
            self._roaming_from, self._exit = self._exit[1], None
        return self.motion.choose(self.cell_map, self.rng, frontier)

    def _seek(self) -> int | None:
        reach = self._goal.poses(self.cell_map.code)
        i, j, heading = self.cell_map.canvas_pose
        if reach[i, j, heading]:
            return None
        here = self.place_map.place_at(i, j)
        if self.goal_by_cognitive_map and not self.top.done:
            if self._exit is not None and here >= 0 and here != self._exit[1]:
                self._exit = None
            if self._exit is None and here >= 0:
                move = self._ask(here)
                self._exit = None if move is None else (move, here)
            if self._exit is not None:
                action = self.motion.choose(self.cell_map, self.rng, self._through(*self._exit))
                if action is not None:
                    return action
                self._exit = None
        if self._goal.kind == "object" and self._goal.enters:  # the goal square: walk up to it, then onto it
            facing = self._goal.facing(self.cell_map.code)
            return FORWARD if facing[i, j, heading] else self.motion.choose(self.cell_map, self.rng, facing)
        return self.motion.choose(self.cell_map, self.rng, reach)

    def observe(self, action: int, obs) -> None:
        self.cell_map.update(action, obs)
        self.place_map.update(self.cell_map)

    def _ask(self, here: int) -> int | None:
        """The cognitive map's step at place ``here``: the move it names, if it leads through an exit."""
        exits = self.place_map.exits_of(here)
        colour = self._colours.setdefault(self.place_map.appearance.get(here, -1), len(self._colours))
        observation = {"colour": colour, "doors": np.array([move in exits for move in MOVES], dtype=np.int64),
                       "moved": self._last_place is None or here != self._last_place}
        move = self.top.step(observation)
        self._last_place = here
        if self.top.pose is not None:
            self._place_pose[here] = tuple(self.top.pose)
        self.top_steps += 1
        return move if move in exits else None

    def _through(self, move: int, place: int) -> np.ndarray:
        """``(W, H, 4)`` bools: the poses just beyond the doorway of ``place``'s exit ``move``, facing on."""
        targets = np.zeros((*self.cell_map.shape, 4), dtype=bool)
        exits = self.place_map.exits_of(place)
        if move not in exits:
            return targets
        door, other = exits[move]
        dx, dy = _STEP[move]
        width, height = self.cell_map.shape
        for x, y in door:
            bx, by = x + dx, y + dy
            if 0 <= bx < width and 0 <= by < height and self.place_map.cell_place[bx, by] == other:
                targets[bx, by, MOVE_HEADING[move]] = True
        return targets

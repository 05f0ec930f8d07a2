"""The hierarchical agent for MiniGrid worlds: three levels, each a model with its own beliefs, from the
egocentric view alone.

- *Motion* (`models.cells.CellMap`, `planners.cell_efe`): the belief over the pose, from the moves (dead
  reckoning, or moves that may fail: ``slip``) weighed by each view, and each cell's code learnt from the views
  as Dirichlet counts; it moves to the nearest view onto cells never seen that would reveal the most (expected free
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

Two switches join the levels more closely (both on by default; ``benchmarks/cell_switches.py`` measures each):

- ``exit_costs``: with each observation the cognitive map is told the motion level's cost of each exit (the
  moves from the pose to just beyond its doorway), and among the nearest unvisited places it
  prefers, its frontier rule takes one behind the cheapest exit (`NavigationAgent.step`'s ``move_costs``);
  without it such ties are drawn at random, and the agent may walk across a place to the far exit.
- ``dead_ends_by_sight``: a dead end (a place whose only exit leads back here) seen whole before the agent
  stepped in (no view onto an unseen cell left in it) is taken in by the cognitive map from the view: it is
  stepped into that place and back (the moves it would have walked, the place's appearance and exits as the
  place level knows them) and names its next exit, while the agent stays. Without it the agent walks into
  every dead end the cognitive map names, to look at nothing new.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from aifgraph.envs.egocentric import FLOOR, FORWARD
from aifgraph.envs.world import MOVES
from aifgraph.models.cells import CellMap, PlaceMap, PoseGraph
from aifgraph.models.navigation import IMPROVED, NavigationAgent, NavigationConfig
from aifgraph.models.navigation.model import REVERSE
from aifgraph.planners.cell_efe import NearestViewExplorer, reachable_poses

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
        exit_costs: the cognitive map is told the motion level's cost of each exit (module docstring).
        dead_ends_by_sight: a dead end seen whole is taken in by the cognitive map from the view (module
            docstring).
        goal_planner: the cognitive map's planner in goal mode (:meth:`seek`): ``"viterbi"``, the shortest
            most probable path on its learnt map to a place of the goal colour (`planners.viterbi`), or
            ``"policies"``, the paper's policies scored by expected free energy with utility on the colour
            (they look ``config.lookahead`` places ahead, and in a ring of places may go the long way round).
        slip: the motion level's belief that a ``forward`` fails (`models.cells.CellMap`; 0: dead reckoning).

    Attributes:
        top_steps: observations the cognitive map took (one per place explored, and two per dead end taken in
            by sight).
        exits_taken: exits the cognitive map named and the motion level carried out.
        dead_ends_seen: the places the cognitive map took in by sight (dead ends, in order; a place may come
            back when the cognitive map names it again).
    """

    def __init__(self, obs, seed: int, config: NavigationConfig = IMPROVED, cognitive_map: bool = True,
                 epistemic: bool = True, exit_costs: bool = True, dead_ends_by_sight: bool = True,
                 goal_planner: str = "viterbi", slip: float = 0.0) -> None:
        if cognitive_map and not config.door_sense:
            raise ValueError("the cognitive map reads a place's exits as its door sense: config.door_sense=True")
        if goal_planner not in ("viterbi", "policies"):
            raise ValueError(f"goal_planner must be 'viterbi' or 'policies', got {goal_planner!r}")
        self.goal_planner = goal_planner
        self.cell_map = CellMap(obs, slip=slip)
        self.place_map = PlaceMap()
        self.place_map.update(self.cell_map)
        self.rng = np.random.default_rng([seed, 0x5EED])
        self.motion = NearestViewExplorer(epistemic)
        self.top = NavigationAgent(config, seed=[seed, 1]) if cognitive_map else None
        self.exit_costs = bool(exit_costs)
        self.dead_ends_by_sight = bool(dead_ends_by_sight)
        self._colours: dict[int, int] = {}
        self._exit: tuple[int, int] | None = None  # (move, the place it leaves)
        self._roaming_from: int | None = None  # the place the motion level explores anywhere from
        self._last_place: int | None = None
        self.top_steps = 0
        self.exits_taken = 0
        self.dead_ends_seen: list[int] = []
        self._place_pose: dict[int, tuple[int, int]] = {}  # each place's pose in the cognitive map's frame
        self._goal = None
        self.goal_by_cognitive_map = False
        """In goal mode: the cognitive map chose the route (a colour goal it has seen), else the motion level."""

    def seek(self, goal) -> None:
        """Goal mode (after exploring): reach ``goal`` (an `experiments.cell_goal.Goal`). A floor colour the
        cognitive map has seen as a place's appearance, from a place it has stepped in, is sought by the
        cognitive map in its goal mode (the paper's agent with that colour preferred, on the map it learnt,
        from the current place's pose, planning with ``goal_planner``), which names exits until the agent
        stands in such a place; anything else (an object, a colour or a place the cognitive map never took in,
        places the motion level alone walked) by the motion level's shortest path on its map to a pose that
        reaches it."""
        self._goal, self._exit, self._roaming_from = goal, None, None
        code = goal.code + 256 * FLOOR if goal.kind == "colour" else None
        i, j, _ = self.cell_map.canvas_pose
        pose = self._place_pose.get(self.place_map.place_at(i, j))
        self.goal_by_cognitive_map = self.top is not None and code in self._colours and pose is not None
        if self.goal_by_cognitive_map:
            config = replace(self.top.config, goal_colour=self._colours[code], planner=self.goal_planner)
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
        if self._exit is not None and self.dead_ends_by_sight and here in (self._exit[1], -1):
            self._look_into_dead_ends(frontier)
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

    def _look_into_dead_ends(self, frontier: np.ndarray) -> None:
        """While the exit being carried out leads into a dead end seen whole (``frontier``: the frontier poses,
        none of them in it), the cognitive map is stepped into it and back and names its next exit (module
        docstring); ``self._exit`` becomes that exit, or None with the motion level roaming (also when the
        cognitive map names a dead end it was just stepped through: its map has nothing left to choose by)."""
        move, start = self._exit
        taken: set[int] = set()
        while True:
            door = self.place_map.exits_of(start).get(move)
            beyond = -1 if door is None else door[1]
            back = REVERSE[move]
            leads_back = beyond >= 0 and {side: place for side, (_, place)
                                          in self.place_map.exits_of(beyond).items()} == {back: start}
            if not leads_back or (frontier & (self.place_map.cell_place == beyond)[..., None]).any():
                self._exit = (move, start)
                return
            if beyond in taken:
                self._exit, self._roaming_from = None, start
                return
            taken.add(beyond)
            self.dead_ends_seen.append(beyond)
            self._ask(beyond)
            self.top.replace_action(back)
            move = self._ask(start)
            if move is None:
                self._exit, self._roaming_from = None, start
                return

    def _ask(self, here: int) -> int | None:
        """The cognitive map's step at place ``here``: the move it names, if it leads through an exit. With
        ``exit_costs`` the observation comes with the motion level's cost of each exit of ``here`` from the
        agent's pose (:meth:`_exit_costs`)."""
        exits = self.place_map.exits_of(here)
        colour = self._colours.setdefault(self.place_map.appearance.get(here, -1), len(self._colours))
        observation = {"colour": colour, "doors": np.array([move in exits for move in MOVES], dtype=np.int64),
                       "moved": self._last_place is None or here != self._last_place}
        move = self.top.step(observation, self._exit_costs(here) if self.exit_costs else None)
        self._last_place = here
        if self.top.pose is not None:
            self._place_pose[here] = tuple(self.top.pose)
        self.top_steps += 1
        return move if move in exits else None

    def _exit_costs(self, place: int) -> np.ndarray:
        """``(4,)`` for ``LEFT, RIGHT, UP, DOWN``: the fewest moves (turns and steps forward; opening a closed
        door and stepping in counts as one) from the agent's pose on its map to just beyond each exit of
        ``place`` (:meth:`_through`); ``inf`` where there is no exit or it cannot be reached."""
        costs = np.full(len(MOVES), np.inf)
        beyond = {move: self._through(move, place) for move in self.place_map.exits_of(place)}
        if not beyond:
            return costs
        graph = PoseGraph(self.cell_map, np.logical_or.reduce(list(beyond.values())))
        states, depth, _ = reachable_poses(graph, graph.state(*self.cell_map.canvas_pose))
        reached = np.full(graph.num_states, np.inf)
        reached[states] = depth
        for move, targets in beyond.items():
            if targets.any():
                costs[move] = reached[targets.reshape(-1)].min()
        return costs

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

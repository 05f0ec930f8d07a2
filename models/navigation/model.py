"""The pose-state-observation model of the paper, on the engine, and its growth by imagination.

Variables (of a :class:`~factorgraph.graph.FactorGraph`): ``state`` (a room of the internal map), ``pose``
(where that room is, by dead reckoning in the agent's own frame), ``colour`` (the floor colour) and
``action`` (``LEFT, RIGHT, UP, DOWN, STAY``). Factors, pymdp's axis order, linear space:

- ``A_o = P(colour | state)``: dense :class:`~factorgraph.factor.ConditionalFactor`, ``(num_colours,
  num_states)``.
- ``A_p = P(pose | state)``: :class:`~factorgraph.sparse.SparseConditionalFactor`, ``(num_poses,
  num_states)``.
- ``B_s = P(state_t | state_{t-1}, action)``: sparse, ``[next, prev, action]``; ``B[:, :, STAY]`` is the
  identity.

How each is learnt is the config's (`models.navigation.config`; ``docs/paper_agent.md`` for the authors'
rules):

- ``accumulate_colour_counts`` False (the authors'): the counts of ``A_o`` *are* the authors' ``A`` table
  (``pA`` is reset to ``A`` before each update): an update adds ``2 lr_observation onehot(o) (x) q(s)`` on
  the entries that are > 0 and renormalises every column; outcome ``i`` is colour value ``i``; a new
  outcome row gives every existing column ``1 / (2 rows)`` (not renormalised until the next update, as
  theirs) and a new state's column is uniform. Inference and planning read the counts. True: Dirichlet
  counts accumulate, outcomes in order of first sight, the table is the normalised counts.
- ``certain_pose`` False (the authors'): ``A_p`` is learnt the same way as their ``A_o``; a new pose row
  gives every existing state ``1 / (2 poses)``; a new state's column is certain on its pose. True: each
  state certain on its pose, never learnt.
- ``sparse_transitions`` False (the authors'): ``pB[i, j, a] = c[max(i, j)] + L[i, j, a]``, with ``c[k] = 1 /
  N_k`` (``N_k`` the number of states once state ``k`` was added) the uniform concentration every entry
  gets when the later of its states is added, and ``L`` the learnt counts, stored sparse. The prior is
  never stored densely: ``min(c_i, c_j)`` is ``c[max(i, j)]`` because ``c`` does not increase. True:
  ``B_s`` holds the learnt counts plus ``transition_prior`` counts on the self-loop of each move of a new
  state.
- ``imagine_at_start`` False (the authors'): the model starts with the start state and a blank state
  (taken by the first room entered: it holds the second pose row, which the first new pose gets).

The model knows nothing of the world; :class:`~models.navigation.agent.NavigationAgent` decides what to
learn when. :meth:`PoseStateModel.to_arrays` and :meth:`PoseStateModel.from_arrays` give the whole map as
plain arrays (:data:`MAP_ARRAYS` names them; `models.navigation.persistence` writes them to a file).
"""

from __future__ import annotations

import numpy as np

from aifgraph.factorgraph.graph import FactorGraph
from aifgraph.factorgraph.sparse import EMPTY, SparseConditionalFactor
from aifgraph.factorgraph.storage import GrowableArray

from aifgraph.models.pomdp.conventions import PYMDP_LEGACY

from .config import NavigationConfig

LEFT, RIGHT, UP, DOWN, STAY = 0, 1, 2, 3, 4
NUM_ACTIONS = 5
MOVES = (LEFT, RIGHT, UP, DOWN)
OFFSETS = ((0, -1), (0, 1), (-1, 0), (1, 0), (0, 0))
"""``(d_row, d_col)`` of each action in the agent's frame (UP is row - 1)."""
REVERSE = (RIGHT, LEFT, DOWN, UP, -1)
"""``REVERSE[a]``: the move that undoes move ``a`` (-1 for STAY)."""

Pose = tuple[int, int]

MAP_ARRAYS = {
    "poses": "(num_poses, 2) int64: the (row, col) of each pose index, agent frame, start (0, 0) first",
    "colours": "(num_colours,) int64: the colour of each outcome index",
    "state_pose": "(num_states,) int64: the pose index each state was created at (the blank start state: "
                  "the reserved second index)",
    "visited": "(num_states,) bool: the states whose room the agent has been in",
    "imagined": "(num_states, 4) bool: the (state, move) pairs already imagined",
    "colour_counts": "(num_colours, num_states) float64: counts of A_o",
    "pose_rows": "(num_states, K) int64: A_p slots, the pose index of each slot, -1 when empty",
    "pose_counts": "(num_states, K) float64: A_p slots, the count of each slot",
    "entry_prior": "(num_states,) float64: c, the uniform concentration of the entries whose later state "
                   "is this one (used without sparse_transitions)",
    "transition_rows": "(num_states, 5, K) int64: B_s slots, the next state of each slot, -1 when empty",
    "transition_counts": "(num_states, 5, K) float64: B_s slots, the learnt count of each slot",
}
"""The arrays that are the whole map."""

MAX_COLOUR_VALUE = 4095
"""Without ``accumulate_colour_counts`` an outcome row is a colour value, so colours are capped here."""


def one_hot(index: int, size: int) -> np.ndarray:
    """``(size,)`` float64, 1 at ``index`` and 0 elsewhere (O(size), never an identity matrix)."""
    vector = np.zeros(size)
    vector[index] = 1.0
    return vector


def moved(pose: Pose, action: int) -> Pose:
    """The pose reached from ``pose`` by ``action`` when the move is open."""
    d_row, d_col = OFFSETS[action]
    return pose[0] + d_row, pose[1] + d_col


class PoseStateModel:
    """The agent's growing map: states, their poses and colours, and how actions move between them.

    Args:
        config: the hyper-parameters (rates, priors and rules are read from it).
        first_colour: the colour seen at the start; state 0 at pose ``(0, 0)`` is certain on it (and, without
            ``imagine_at_start``, state 1 is blank: uniform colour, the second pose row).
    """

    def __init__(self, config: NavigationConfig, first_colour: int):
        first_colour = int(first_colour)
        num_states = 1 if config.imagine_at_start else 2
        if config.accumulate_colour_counts:
            colours = np.array([first_colour])
            counts = np.array([[config.lr_observation, config.colour_prior]])[:, :num_states]
        else:
            _check_colour_value(first_colour)
            colours = np.arange(max(2, first_colour + 1))
            counts = np.full((colours.size, num_states), 1.0 / colours.size)
            counts[:, 0] = 0.0
            counts[first_colour, 0] = 1.0
        pose_rows = np.full((num_states, 2), EMPTY)
        pose_counts = np.zeros((num_states, 2))
        pose_rows[0, 0], pose_counts[0, 0] = 0, 1.0
        if num_states == 2:
            if config.certain_pose:
                pose_rows[1, 0], pose_counts[1, 0] = 1, 1.0
            else:
                pose_rows[1], pose_counts[1] = (0, 1), (0.5, 0.5)
        self._assemble(config, {
            "poses": np.zeros((1, 2), dtype=np.int64),
            "colours": colours,
            "state_pose": np.arange(num_states, dtype=np.int64),
            "visited": np.arange(num_states) == 0,
            "imagined": np.zeros((num_states, len(MOVES)), dtype=bool),
            "colour_counts": counts,
            "pose_rows": pose_rows,
            "pose_counts": pose_counts,
            "entry_prior": np.full(num_states, 1.0 / num_states),
            "transition_rows": np.full((num_states, NUM_ACTIONS, 2), EMPTY),
            "transition_counts": np.zeros((num_states, NUM_ACTIONS, 2)),
        })
        for state in range(num_states):
            self._initialise_columns(state)

    @classmethod
    def from_arrays(cls, config: NavigationConfig, arrays) -> "PoseStateModel":
        """The model whose map is ``arrays`` (a mapping with the keys of :data:`MAP_ARRAYS`).

        Raises ValueError naming the array when one is missing, has the wrong shape or type, or holds
        values a map cannot have (see :data:`MAP_ARRAYS`).
        """
        if not isinstance(config, NavigationConfig):
            raise TypeError(f"config must be a NavigationConfig, got {type(config).__name__}")
        model = cls.__new__(cls)
        model._assemble(config, _checked_map_arrays(arrays))
        return model

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The map as plain arrays (copies), keyed as :data:`MAP_ARRAYS`."""
        return {
            "poses": np.array(self.poses, dtype=np.int64).reshape(-1, 2),
            "colours": np.array(self.colours, dtype=np.int64),
            "state_pose": self.state_pose.copy(),
            "visited": self.visited.copy(),
            "imagined": self._imagined.array.copy(),
            "colour_counts": self.A_o.counts.copy(),
            "pose_rows": self.A_p.rows.copy(),
            "pose_counts": self.A_p.counts.copy(),
            "entry_prior": self.entry_prior.copy(),
            "transition_rows": self.B.rows.copy(),
            "transition_counts": self.B.counts.copy(),
        }

    def _assemble(self, config: NavigationConfig, arrays: dict[str, np.ndarray]) -> None:
        """Build the graph, its factors and the bookkeeping from checked map arrays."""
        self.config = config
        num_states = arrays["state_pose"].size
        num_pose_rows = max(arrays["poses"].shape[0], int(arrays["state_pose"].max()) + 1)
        graph = FactorGraph()
        self.graph = graph
        self.state = graph.add_variable("state", num_states)
        self.colour = graph.add_variable("colour", arrays["colours"].size)
        self.pose = graph.add_variable("pose", num_pose_rows)
        self.action = graph.add_variable("action", NUM_ACTIONS)
        self.A_o = graph.add_conditional(self.colour, [self.state], counts=arrays["colour_counts"], name="A_o")
        self.A_p = graph.add(SparseConditionalFactor.from_slots(
            self.pose, [self.state], arrays["pose_rows"], arrays["pose_counts"], name="A_p"))
        self.B = graph.add(SparseConditionalFactor.from_slots(
            self.state, [self.state, self.action], arrays["transition_rows"], arrays["transition_counts"],
            name="B_s"))
        self.poses: list[Pose] = [(int(r), int(c)) for r, c in arrays["poses"]]
        self._pose_index: dict[Pose, int] = {pose: i for i, pose in enumerate(self.poses)}
        self.colours: list[int] = [int(c) for c in arrays["colours"]]
        self._colour_index: dict[int, int] = {colour: i for i, colour in enumerate(self.colours)}
        self._visited = GrowableArray(arrays["visited"], dtype=bool)
        self._imagined = GrowableArray(arrays["imagined"], dtype=bool)
        self._state_pose = GrowableArray(arrays["state_pose"], dtype=np.int64)
        self._state_of_pose: dict[int, int] = {}
        """Pose index -> the state created at it (:meth:`state_at` in O(1))."""
        for state, index in enumerate(arrays["state_pose"].tolist()):
            self._state_of_pose.setdefault(index, state)
        if config.sparse_transitions:
            # B[s, s, m] of every state and move, kept up to date from the columns learning changes
            self.B.watch_columns()
            self._blocked = GrowableArray(self._self_loops(np.arange(num_states)))
        prior = arrays["entry_prior"]
        self._entry_prior = GrowableArray(prior)
        # column sums of the implicit prior: sum_i min(c_i, c_j)
        self._prior_sums = GrowableArray(_sums_of_minima(prior))
        self.recorded: dict[Pose, int] = {}
        """Pose -> the state recorded for it: the belief's most probable state when the agent was last there,
        or the imagined posterior's when it was imagined (the authors' ``agent_state_mapping``)."""

    # --- sizes and lookups -------------------------------------------------------------------------------

    @property
    def num_states(self) -> int:
        return self.state.num_states

    @property
    def num_colours(self) -> int:
        return self.colour.num_states

    @property
    def visited(self) -> np.ndarray:
        """``(num_states,)`` bools: the states whose room the agent has been in."""
        return self._visited.array

    @property
    def state_pose(self) -> np.ndarray:
        """``(num_states,)`` the pose index each state was created at."""
        return self._state_pose.array

    @property
    def entry_prior(self) -> np.ndarray:
        """``(num_states,)`` ``c``: without ``sparse_transitions``, ``pB[i, j, a]`` starts at ``c[max(i, j)]``."""
        return self._entry_prior.array

    def pose_index(self, pose: Pose) -> int | None:
        """The index of ``pose`` (agent frame), or None if it has none."""
        return self._pose_index.get(pose)

    def state_at(self, pose: Pose) -> int | None:
        """The state created at ``pose``, or None."""
        index = self._pose_index.get(pose)
        if index is None:
            return None
        return self._state_of_pose.get(index)

    def map_states(self) -> dict[Pose, int]:
        """Pose -> state: the state created at each pose, overridden by :attr:`recorded`."""
        created = {self.poses[int(p)]: s for s, p in enumerate(self.state_pose) if p < len(self.poses)}
        return {**created, **self.recorded}

    def believed_pose(self, state: int) -> Pose:
        """The pose of ``state``: the most probable pose under its ``A_p`` column."""
        rows, counts = self.A_p.rows[state], self.A_p.counts[state]
        index = int(rows[int(np.argmax(np.where(rows != EMPTY, counts, -1.0)))])
        return self.poses[index] if index < len(self.poses) else self.poses[int(self.state_pose[state])]

    def colour_outcome(self, colour: int) -> int:
        """The outcome index of ``colour``, growing ``A_o``'s outcomes when it is new.

        With ``accumulate_colour_counts``, a new colour gets ``colour_prior`` counts in every unvisited state
        (they may be of any colour) and none in the visited ones. Without, rows up to the colour's value are
        added, each giving every state ``1 / (2 rows)``.
        """
        colour = int(colour)
        if colour in self._colour_index:
            return self._colour_index[colour]
        if self.config.accumulate_colour_counts:
            fill = np.where(self.visited, 0.0, self.config.colour_prior)[None, :]
            self.graph.grow(self.colour, 1, fill={self.A_o.name: fill})
            self._colour_index[colour] = len(self.colours)
            self.colours.append(colour)
            return self._colour_index[colour]
        _check_colour_value(colour)
        rows = colour + 1
        added = rows - self.num_colours
        self.graph.grow(self.colour, added, fill={self.A_o.name: np.full((added, self.num_states), 0.5 / rows)})
        for value in range(len(self.colours), rows):
            self._colour_index[value] = value
            self.colours.append(value)
        return colour

    def index_pose(self, pose: Pose) -> int:
        """The index of ``pose``, giving it one when it has none: the reserved second row of the blank start
        state if still free, else a new row (without ``certain_pose``, every state gets ``1 / (2 poses)``
        on it)."""
        if pose in self._pose_index:
            return self._pose_index[pose]
        index = len(self.poses)
        if index >= self.pose.num_states:
            self.graph.grow(self.pose, 1)
            if not self.config.certain_pose:
                self.A_p.learn_entries(index, [np.arange(self.num_states)], 0.5 / self.pose.num_states)
        self.poses.append(pose)
        self._pose_index[pose] = index
        return index

    # --- growth ------------------------------------------------------------------------------------------

    def add_state(self, pose: Pose) -> int:
        """A new state for the unindexed ``pose``: certain on it, uniform on colour; returns its index."""
        if pose in self._pose_index:
            raise ValueError(f"pose {pose} already has a state")
        pose_index = self.index_pose(pose)
        fill = self.config.colour_prior if self.config.accumulate_colour_counts else 1.0 / self.num_colours
        self.graph.grow(self.state, 1, fill={self.A_o.name: np.full((self.num_colours, 1), fill)})
        state = self.num_states - 1
        self._visited.grow(0, 1, False)
        self._imagined.grow(0, 1, False)
        self._state_pose.grow(0, 1, pose_index)
        self._state_of_pose.setdefault(pose_index, state)
        concentration = 1.0 / self.num_states
        self._prior_sums.array[:] += concentration
        self._prior_sums.grow(0, 1, concentration * self.num_states)
        self._entry_prior.grow(0, 1, concentration)
        self.A_p.learn_entries(pose_index, [state], 1.0)
        self._initialise_columns(state)
        return state

    def _initialise_columns(self, state: int) -> None:
        """Identity for STAY; with ``sparse_transitions`` also the self-loop prior on every move."""
        if self.config.sparse_transitions:
            values = [self.config.transition_prior] * len(MOVES) + [1.0]
            self.B.learn_entries(state, [state, np.array([*MOVES, STAY])], values)
        else:
            self.B.learn_entries(state, [state, STAY], 1.0)

    # --- learning ----------------------------------------------------------------------------------------

    def mark_visited(self, state: int) -> None:
        self._visited.array[state] = True

    def learn_colour(self, belief: np.ndarray, outcome: int) -> None:
        """Learn the colour seen at ``belief``: ``pA_o += lr_observation onehot(outcome) (x) q(s)``, or the
        authors' moving average without ``accumulate_colour_counts`` (module docstring)."""
        onehot = one_hot(outcome, self.num_colours)
        if self.config.accumulate_colour_counts:
            self.A_o.learn_outer(onehot, belief, lr=self.config.lr_observation)
            return
        statistics = np.outer(onehot, belief) * (self.A_o.counts > 0)
        self.A_o.learn(statistics, lr=2.0 * self.config.lr_observation)
        self.A_o.rescale_counts(1.0)

    def learn_pose(self, belief: np.ndarray, pose_index: int) -> None:
        """Without ``certain_pose``: the authors' moving average of ``A_p`` toward ``pose_index`` (module
        docstring); with it, nothing (poses are certain)."""
        if self.config.certain_pose:
            return
        states = np.flatnonzero((belief > 0) & (self.A_p.likelihood(pose_index) > 0))
        self.A_p.learn_entries(pose_index, [states], belief[states], lr=2.0 * self.config.lr_observation)
        self.A_p.rescale_counts(1.0)

    def learn_move(self, previous: np.ndarray, current: np.ndarray, action: int, changed: bool) -> None:
        """An experienced move: ``pB[:, :, a] += lr_move * q(s_t) (x) q(s_t-1)``; its reverse at
        ``lr_move_reverse`` when the state changed."""
        onehot = one_hot(action, NUM_ACTIONS)
        current, previous = _nonzero(current), _nonzero(previous)
        self.B.learn_outer(current, previous, onehot, lr=self.config.lr_move)
        if changed and REVERSE[action] >= 0:
            self.B.learn_outer(previous, current, one_hot(REVERSE[action], NUM_ACTIONS),
                               lr=self.config.lr_move_reverse)

    def learn_walls(self, belief, blocked) -> None:
        """Self-loops of the blocked moves ``blocked`` (action indices): ``pB[:, :, m] += lr_wall q (x) q``.
        ``belief``: ``(num_states,)``, or its non-zero entries ``(indices, weights)``."""
        belief = belief if isinstance(belief, tuple) else _nonzero(belief)
        for move in np.asarray(blocked, dtype=np.int64).reshape(-1):
            self.B.learn_outer(belief, belief, one_hot(move, NUM_ACTIONS), lr=self.config.lr_wall)

    def learn_surroundings(self, pose: Pose, belief: np.ndarray, open_moves, last_action: int | None,
                           infer_imagined=None) -> np.ndarray:
        """Walls and growth by imagination around the agent at ``pose`` with belief ``belief``, move by move
        in action order (as the authors): a blocked move learns its wall (:meth:`learn_walls`); an open move
        to a pose with no index creates a state there (:meth:`add_state`), learns the imagined move at
        ``lr_imagined`` toward the imagined posterior (the new state itself with ``certain_pose`` or
        ``sparse_transitions``, else :meth:`imagined_posterior`) and its reverse at
        ``lr_imagined_reverse``; with ``imagine_known_links``, an open move to a state that exists is
        imagined too, once per (state, move).

        Args:
            open_moves: ``(4,)`` bools (the door sense), or None (every move is a candidate, no wall known).
            last_action: the action that led here (the imagined posterior's prior), or None.
            infer_imagined: optional ``(created, move, transitions) -> (num_states,)`` belief over the state
                an imagined move reaches, given the dense ``B`` as it stands right after growing
                (:meth:`grown_transitions`); by default :meth:`imagined_posterior`. (The agent passes its
                per-policy MMP here, as the authors' MMP agent infers it.)

        Returns:
            ``belief`` padded to the new number of states.
        """
        state = int(np.argmax(belief))
        if open_moves is not None and self.config.door_forgetting < 1 and self.visited[state]:
            self._forget_contradicted(state, pose, open_moves)
        support = _nonzero(belief)  # padding with the new states' zeros keeps it
        for move in MOVES:
            if open_moves is not None and not open_moves[move]:
                self.learn_walls(support, [move])
                continue
            target = moved(pose, move)
            if target not in self._pose_index:
                inferred = not (self.config.certain_pose or self.config.sparse_transitions)
                before = self.mid_step_transitions() if inferred else None
                created = self.add_state(target)
                belief = np.pad(belief, (0, self.num_states - belief.size))
                if not inferred:  # the pose alone identifies the new state
                    imagined = one_hot(created, self.num_states)
                elif infer_imagined is not None:
                    imagined = infer_imagined(created, move, self.grown_transitions(before))
                else:
                    grown = self.grown_transitions(before)[:, :, STAY if last_action is None else last_action]
                    imagined = self.imagined_posterior(created, grown @ belief)
                self.recorded[target] = int(np.argmax(imagined))
                imagined = _nonzero(imagined)
                self.B.learn_outer(imagined, support, one_hot(move, NUM_ACTIONS), lr=self.config.lr_imagined)
                self.B.learn_outer(support, imagined, one_hot(REVERSE[move], NUM_ACTIONS),
                                   lr=self.config.lr_imagined_reverse)
                self._imagined.array[state, move] = True
            elif self.config.imagine_known_links and not self._imagined.array[state, move]:
                known = self.state_at(target)
                if known is not None:
                    self.B.learn_entries(known, [state, move], 1.0, lr=self.config.lr_imagined)
                    self._imagined.array[state, move] = True
        return belief

    def _forget_contradicted(self, state: int, pose: Pose, open_moves) -> None:
        """``door_forgetting``: each move of ``state`` whose door sense contradicts what ``B`` expects (a door
        seen shut where the move is believed to leave the room, or open where it is believed a wall) has its
        column's counts multiplied by ``door_forgetting``; a door seen open again is imagined again toward
        the state at its pose. A move of which nothing was learnt (its column holds only the prior's
        self-loop) contradicts nothing."""
        blocked = self.blocked_probabilities(np.array([state]))[0]
        for move in MOVES:
            if bool(open_moves[move]) == (blocked[move] < 0.5):
                continue
            learnt = self.B.counts[state, move] - np.where(self.B.rows[state, move] == state,
                                                           self.config.transition_prior, 0.0)
            if not (learnt > 1e-12).any():
                continue
            self.B.scale_column([state, move], self.config.door_forgetting)
            target = self.state_at(moved(pose, move)) if open_moves[move] else None
            if target is not None:
                self.B.learn_entries(target, [state, move], 1.0, lr=self.config.lr_imagined)

    @property
    def initial_states(self) -> int:
        """How many states the model started with (1, or 2 with the blank start state)."""
        return int(np.sum(self.entry_prior == self.entry_prior[0]))

    def learn_stay(self, current: np.ndarray, previous: np.ndarray) -> None:
        """Without ``sparse_transitions``, the authors' learning of a STAY step: their update is masked to the
        entries of ``B[:, :, STAY]`` that are > 0, the identity, so ``pB[s, s, STAY] += lr_move q_t(s)
        q_t-1(s)``. (``B[:, :, STAY]`` is the identity again at the end of every step.)"""
        diagonal = np.asarray(current) * np.asarray(previous)
        states = np.flatnonzero(diagonal)
        self.B.learn_entries(states, [states, STAY], diagonal[states], lr=self.config.lr_move)

    def mid_step_transitions(self) -> np.ndarray:
        """Without ``sparse_transitions``: dense ``B[next, prev, action]``, ``(n, n, 5)``, as the authors' code
        holds it between its first update of a step and the end of that step, STAY included: every action's
        ``pB`` normalised over next states the way numpy does it (``pB / pB.sum(axis=0)``, the sum taken row
        by row). Their ``pB[:, :, STAY]`` is the identity on the start states, ``c[max(i, j)]`` elsewhere,
        plus what STAY steps learnt on its diagonal (:meth:`learn_stay`)."""
        every = np.arange(self.num_states)
        c = self.entry_prior
        prior = np.minimum(c[:, None], c[None, :])
        counts = self.B.dense_block(every, every, np.arange(NUM_ACTIONS), counts=True)
        stay = prior.copy()
        n0 = self.initial_states
        stay[:n0, :n0] = np.eye(n0)
        counts[:, :, STAY] -= np.eye(self.num_states)  # the identity count every STAY column holds
        counts += np.concatenate([np.repeat(prior[:, :, None], len(MOVES), axis=2), stay[:, :, None]], axis=2)
        return counts / counts.sum(axis=0, keepdims=True)

    def grown_transitions(self, before: np.ndarray) -> np.ndarray:
        """``B`` right after the newest state was added, ``(n, n, 5)``, from ``before`` (``(n - 1, n - 1, 5)``,
        :meth:`mid_step_transitions` before it was added), as the authors' ``update_B_matrix_size`` leaves it:
        every new entry ``1/n``; every old entry that equals ``1/(n - 1)`` exactly, as a float (an entry of a
        column of which nothing was learnt, or one whose learnt counts are below half an ulp of it), lowered
        to ``1/n - 0.9/n``."""
        n = self.num_states
        old = n - 1
        grown = np.full((n, n, NUM_ACTIONS), 1.0 / n)
        block = np.array(before, dtype=np.float64)
        block[block == 1.0 / old] = 1.0 / n - 0.9 / n
        grown[:old, :old] = block
        return grown

    def imagined_posterior(self, created: int, prior: np.ndarray) -> np.ndarray:
        """The authors' belief (their VANILLA ``partial_ob=1``) over the state an imagined move reaches,
        ``(num_states,)``: ``softmax(ln A_p[p, :] + ln prior)`` from the new state's pose ``p`` alone, with
        ``prior`` the prediction under the *last executed* action on ``B`` as it stands right after growing
        (:meth:`grown_transitions`)."""
        likelihood = self.pose_likelihood(self.poses[int(self.state_pose[created])])
        log_posterior = PYMDP_LEGACY.log.log(likelihood) + PYMDP_LEGACY.log.log(prior)
        posterior = np.exp(log_posterior - log_posterior.max())
        return posterior / posterior.sum()

    # --- inference pieces --------------------------------------------------------------------------------

    def _learnt_totals(self, states: np.ndarray, actions) -> np.ndarray:
        """``(len(states), len(actions))`` learnt counts of each column."""
        return self.B.counts[np.ix_(states, np.asarray(actions, dtype=np.int64))].sum(axis=-1)

    def transition_block(self, next_states, prev_states, actions) -> np.ndarray:
        """Dense ``B[next, prev, action]`` on the given states and actions, ``(len(next), len(prev),
        len(actions))``, prior included (columns sum to 1 when ``next_states`` covers them)."""
        next_states = np.asarray(next_states, dtype=np.int64)
        prev_states = np.asarray(prev_states, dtype=np.int64)
        actions = np.asarray(actions, dtype=np.int64).reshape(-1)
        if self.config.sparse_transitions:
            return self.B.dense_block(next_states, prev_states, actions)
        c = self.entry_prior
        learnt = self.B.dense_block(next_states, prev_states, actions, counts=True)
        prior = np.minimum(c[next_states][:, None], c[prev_states][None, :])
        totals = self._prior_sums.array[prev_states][:, None] + self._learnt_totals(prev_states, actions)
        block = (learnt + prior[:, :, None]) / totals[None, :, :]
        stay = actions == STAY
        if stay.any():
            block[:, :, stay] = (next_states[:, None] == prev_states[None, :])[:, :, None]
        return block

    def predict(self, belief: np.ndarray, action: int) -> np.ndarray:
        """``B[:, :, action] q``, ``(num_states,)`` (linear; with ``sparse_transitions`` it sums to the mass
        of the columns with entries)."""
        action = int(action)
        if self.config.sparse_transitions:
            return self.B.predict(belief, action)
        belief = np.asarray(belief, dtype=np.float64)
        if action == STAY:
            return belief.copy()
        support = np.flatnonzero(belief)
        totals = self._prior_sums.array[support] + self.B.counts[support, action].sum(axis=-1)
        weights = belief[support] / totals
        rows, counts = self.B.rows[support, action], self.B.counts[support, action]
        keep = rows != EMPTY
        out = np.bincount(rows[keep], (counts * weights[:, None])[keep], minlength=self.num_states)
        # prior: sum_j w_j min(c_i, c_j) = c_i sum_{j <= i} w_j + sum_{j > i} w_j c_j (c does not increase)
        w = np.zeros(self.num_states)
        w[support] = weights
        c = self.entry_prior
        below = np.cumsum(w)
        weighted = w * c
        return out + c * below + (weighted.sum() - np.cumsum(weighted))

    def likelihood_of_colour(self, colour: int) -> np.ndarray:
        """``P(colour | s)``, ``(num_states,)``, without growing the model.

        For a colour already seen, the row of :meth:`colour_table`; for a colour never seen, what that row
        will be once :meth:`colour_outcome` adds it.
        """
        colour = int(colour)
        if colour in self._colour_index:
            return self.colour_table()[self._colour_index[colour]]
        if not self.config.accumulate_colour_counts:
            return np.full(self.num_states, 0.5 / (colour + 1))
        prior = self.config.colour_prior
        return np.where(self.visited, 0.0, prior / (self.A_o.counts.sum(axis=0) + prior))

    def colour_table(self) -> np.ndarray:
        """``A_o`` as inference and planning read it, ``(num_colours, num_states)``: the normalised counts,
        or, without ``accumulate_colour_counts``, the counts themselves (the authors' ``A``)."""
        return self.A_o.table if self.config.accumulate_colour_counts else self.A_o.counts

    def pose_block(self, pose_rows, states) -> np.ndarray:
        """``A_p`` on the given pose rows and states, ``(len(pose_rows), len(states))``: certain, or, without
        ``certain_pose``, the counts (the authors' ``A``)."""
        return self.A_p.dense_block(pose_rows, states, counts=not self.config.certain_pose)

    def pose_likelihood(self, pose: Pose) -> np.ndarray:
        """``A_p[pose, :]``, ``(num_states,)``; all zero for a pose with no index."""
        index = self._pose_index.get(pose)
        if index is None:
            return np.zeros(self.num_states)
        return self.A_p.likelihood(index, counts=not self.config.certain_pose)

    def blocked_probabilities(self, states: np.ndarray | None = None) -> np.ndarray:
        """``B[s, s, m]`` for each of ``states`` (default: all) and move, ``(len(states), 4)``: the
        probability that move ``m`` leaves ``s`` where it is (a wall)."""
        states = np.arange(self.num_states) if states is None else np.asarray(states, dtype=np.int64)
        if self.config.sparse_transitions:
            changed = np.unique(self.B.changed_columns() // NUM_ACTIONS)
            if self._blocked.shape[0] < self.num_states:
                self._blocked.grow(0, self.num_states - self._blocked.shape[0], 0.0)
            if changed.size:
                self._blocked.array[changed] = self._self_loops(changed)
            return self._blocked.array[states]
        rows = self.B.rows[states[:, None], list(MOVES), :]
        own = rows == states[:, None, None]
        learnt = np.where(own, self.B.counts[states[:, None], list(MOVES), :], 0.0).sum(axis=-1)
        totals = self._prior_sums.array[states][:, None] + self._learnt_totals(states, MOVES)
        return (learnt + self.entry_prior[states][:, None]) / totals

    def _self_loops(self, states: np.ndarray) -> np.ndarray:
        """With ``sparse_transitions``: ``B[s, s, m]`` read from the slots, ``(len(states), 4)``."""
        own = self.B.rows[states[:, None], list(MOVES), :] == states[:, None, None]
        return np.where(own, self.B.probs[states[:, None], list(MOVES), :], 0.0).sum(axis=-1)

    def predict_felt(self, belief: np.ndarray, action: int, did_move: bool) -> np.ndarray:
        """``P(s_t | s_t-1, action, did_move) q(s_t-1)``, ``(num_states,)``: the prediction given what
        proprioception felt, for a belief that has no pose to check it against.

        Not moved (or STAY): the state is unchanged. Moved: ``B[:, s, action]`` without its self-loop,
        renormalised, where the column has another entry; a column that is only a self-loop (nothing is
        known of that move but the prior, or a wall the agent has just gone through) is kept as it is, so
        the belief does not leave the map.
        """
        belief = np.asarray(belief, dtype=np.float64)
        if not did_move or action == STAY:
            return belief.copy()
        support = np.flatnonzero(belief)
        if not self.config.sparse_transitions:
            columns = self.transition_block(np.arange(self.num_states), support, [action])[:, :, 0]
            columns[support, np.arange(support.size)] = 0.0
            columns /= columns.sum(axis=0, keepdims=True)
            return columns @ belief[support]
        rows = self.B.rows[support, action]
        probs = self.B.probs[support, action]
        elsewhere = np.where(rows != support[:, None], probs, 0.0)
        total = elsewhere.sum(axis=1, keepdims=True)
        column = np.where(total > 0, elsewhere / np.where(total > 0, total, 1.0), probs)
        weights = column * belief[support, None]
        keep = (rows != EMPTY) & (weights > 0)
        return np.bincount(rows[keep], weights[keep], minlength=self.num_states)

    # --- exports -----------------------------------------------------------------------------------------

    def transition_tensor(self) -> np.ndarray:
        """Dense ``B[next, prev, action]``, ``(num_states, num_states, 5)`` (quadratic: for scoring and tests)."""
        every = np.arange(self.num_states)
        return self.transition_block(every, every, np.arange(NUM_ACTIONS))

    def transition_entries(self, min_probability: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Every entry of ``B[next, prev, action]`` (:meth:`transition_block`'s values, STAY included) whose
        probability is at least ``min_probability``, as COO arrays ``(next, prev, action, probability)``, each
        ``(K,)``, in no particular order.

        A column sums to at most 1, so ``K <= 5 num_states / min_probability``: linear in the states where
        :meth:`transition_tensor` is quadratic. Without ``sparse_transitions`` the implicit prior gives every
        entry ``c[max(next, prev)] / total``; an entry outside the learnt slots reaches ``min_probability``
        only in a column ``prev < 1 / min_probability`` (its total is at least ``(prev + 1) c[prev]``), so
        only those columns are searched beyond their slots.
        """
        if not 0.0 < min_probability <= 1.0:
            raise ValueError(f"min_probability must be in (0, 1], got {min_probability!r}")
        n = self.num_states
        prev, action, slot = np.nonzero(self.B.rows != EMPTY)
        nxt = self.B.rows[prev, action, slot]
        if self.config.sparse_transitions:
            probability = self.B.probs[prev, action, slot]
        else:
            moves = action != STAY  # STAY is the identity (transition_block), whatever its slots hold
            prev, action, nxt, slot = prev[moves], action[moves], nxt[moves], slot[moves]
            c, prior_sums = self.entry_prior, self._prior_sums.array
            totals = prior_sums[prev] + self.B.counts[prev, action].sum(axis=-1)
            probability = (self.B.counts[prev, action, slot] + np.minimum(c[nxt], c[prev])) / totals
            parts = [(nxt, prev, action, probability)]
            for state in range(min(n, int(1.0 / min_probability))):
                for move in MOVES:
                    total = prior_sums[state] + self.B.counts[state, move].sum()
                    if c[state] / total < min_probability:
                        continue
                    learnt = self.B.rows[state, move]
                    others = np.setdiff1d(np.flatnonzero(np.minimum(c, c[state]) / total >= min_probability),
                                          learnt[learnt != EMPTY])
                    parts.append((others, np.full(others.size, state), np.full(others.size, move),
                                  np.minimum(c[others], c[state]) / total))
            every = np.arange(n)
            parts.append((every, every, np.full(n, STAY), np.ones(n)))
            nxt, prev, action, probability = (np.concatenate(part) for part in zip(*parts))
        keep = probability >= min_probability
        return nxt[keep], prev[keep], action[keep], probability[keep]

    def pose_tensor(self) -> np.ndarray:
        """Dense ``A_p[pose, state]`` as inference reads it (:meth:`pose_block`)."""
        return self.pose_block(np.arange(self.pose.num_states), np.arange(self.num_states))


def _nonzero(belief: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The non-zero entries of ``belief`` as ``(indices, weights)`` (a belief as the sparse factors learn from)."""
    indices = np.flatnonzero(belief)
    return indices, np.asarray(belief)[indices]


def _sums_of_minima(c: np.ndarray) -> np.ndarray:
    """``sum_i min(c_i, c_j)`` for every ``j``, ``(n,)``, in O(n log n) (not an ``n x n`` table): the ``c_i``
    below ``c_j``, plus ``c_j`` for each of the others."""
    order = np.argsort(c, kind="stable")
    ranked = c[order]
    below = np.concatenate(([0.0], np.cumsum(ranked)))[np.searchsorted(ranked, ranked, side="left")]
    sums = np.empty(c.size)
    sums[order] = below + ranked * (c.size - np.searchsorted(ranked, ranked, side="left"))
    return sums


def _check_colour_value(colour: int) -> None:
    if colour > MAX_COLOUR_VALUE:
        raise ValueError(f"colour {colour} > {MAX_COLOUR_VALUE}: without accumulate_colour_counts an outcome row "
                         f"is a colour value (the authors' A_o); use colours 0..{MAX_COLOUR_VALUE} or turn it on")


def _checked_map_arrays(arrays) -> dict[str, np.ndarray]:
    """The arrays of :data:`MAP_ARRAYS` from ``arrays``, with their types, shapes and values checked."""
    try:
        missing = [name for name in MAP_ARRAYS if name not in arrays]
    except TypeError:
        raise TypeError(f"arrays must be a mapping with keys {sorted(MAP_ARRAYS)}, got {type(arrays).__name__}") from None
    if missing:
        raise ValueError(f"map arrays: missing {missing} (expected {sorted(MAP_ARRAYS)})")
    out = {}
    for name, kind in (("poses", "i"), ("colours", "i"), ("state_pose", "i"), ("visited", "b"),
                       ("imagined", "b"), ("colour_counts", "f"), ("pose_rows", "i"), ("pose_counts", "f"),
                       ("entry_prior", "f"), ("transition_rows", "i"), ("transition_counts", "f")):
        value = np.asarray(arrays[name])
        allowed = {"i": "iu", "b": "b", "f": "fiu"}[kind]
        if value.dtype.kind not in allowed:
            raise ValueError(f"map array {name!r} must hold {dict(i='integers', b='bools', f='numbers')[kind]}, "
                             f"got dtype {value.dtype}")
        out[name] = value.astype({"i": np.int64, "b": bool, "f": np.float64}[kind])
    num_states = out["state_pose"].size
    num_poses = out["poses"].shape[0] if out["poses"].ndim == 2 else -1
    expected = {
        "poses": (num_poses, 2),
        "colours": (out["colours"].size,),
        "state_pose": (num_states,),
        "visited": (num_states,),
        "imagined": (num_states, len(MOVES)),
        "colour_counts": (out["colours"].size, num_states),
        "entry_prior": (num_states,),
    }
    for name, shape in expected.items():
        if out[name].shape != shape or min(shape) < 1:
            raise ValueError(f"map array {name!r} must have shape {shape} (num_states={num_states}), "
                             f"got {out[name].shape}")
    slots = out["transition_rows"].shape
    if len(slots) != 3 or slots[:2] != (num_states, NUM_ACTIONS) or out["transition_counts"].shape != slots:
        raise ValueError(f"map arrays 'transition_rows' and 'transition_counts' must both have shape "
                         f"({num_states}, {NUM_ACTIONS}, K), got {slots} and {out['transition_counts'].shape}")
    pose_slots = out["pose_rows"].shape
    if len(pose_slots) != 2 or pose_slots[0] != num_states or out["pose_counts"].shape != pose_slots:
        raise ValueError(f"map arrays 'pose_rows' and 'pose_counts' must both have shape ({num_states}, K), "
                         f"got {pose_slots} and {out['pose_counts'].shape}")
    prior = out["entry_prior"]
    if not np.isfinite(prior).all() or (prior <= 0).any() or (np.diff(prior) > 0).any():
        raise ValueError("map array 'entry_prior' must be finite, > 0 and non-increasing")
    if len({tuple(p) for p in out["poses"].tolist()}) != num_poses or tuple(out["poses"][0]) != (0, 0):
        raise ValueError("map array 'poses' must hold distinct poses, the start (0, 0) first")
    if len(set(out["colours"].tolist())) != out["colours"].size or (out["colours"] < 0).any():
        raise ValueError("map array 'colours' must hold distinct colours >= 0")
    pose_rows = max(num_poses, 2)  # the blank start state may hold the second row before any pose has it
    if (out["state_pose"] < 0).any() or (out["state_pose"] >= pose_rows).any() \
            or np.unique(out["state_pose"]).size != num_states:
        raise ValueError(f"map array 'state_pose' must give each state its own pose index in [0, {pose_rows})")
    if not out["visited"].any():
        raise ValueError("map array 'visited' must mark at least one state (the start is always visited)")
    counts = out["colour_counts"]
    if not np.isfinite(counts).all() or (counts < 0).any() or (counts.sum(axis=0) <= 0).any():
        raise ValueError("map array 'colour_counts' must be finite, >= 0, with a positive count in every column")
    return out

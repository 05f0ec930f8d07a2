"""The pose-state-observation model of the paper, on the engine, and its growth by imagination.

Variables (of a :class:`~factorgraph.graph.FactorGraph`): ``state`` (a room of the internal map), ``pose``
(where that room is, by dead reckoning in the agent's own frame), ``colour`` (the floor colour, outcome
indices in order of first sight) and ``action`` (``LEFT, RIGHT, UP, DOWN, STAY``). Factors, pymdp's axis
order, linear space, every column normalised over axis 0 or all zero:

- ``A_o = P(colour | state)``: dense :class:`~factorgraph.factor.ConditionalFactor` with Dirichlet counts,
  ``(num_colours, num_states)``.
- ``A_p = P(pose | state)``: :class:`~factorgraph.sparse.SparseConditionalFactor`, one slot per state,
  certain on the pose where the state was created (a pose is where dead reckoning put the room; it is
  not learnt).
- ``B_s = P(state_t | state_{t-1}, action)``: sparse, ``[next, prev, action]``, Dirichlet counts; each
  state has at most a few successors, so memory is linear in the number of states. ``B[:, :, STAY]`` is the
  identity.

Every state, colour and pose is added through ``FactorGraph.grow``. A new state gets: its ``A_p`` column
certain on its pose, its ``A_o`` column uniform (``colour_prior`` counts per colour), ``transition_prior``
counts on the self-loop of each move, and the identity for STAY.

The model knows nothing of the world; :class:`~models.navigation.agent.NavigationAgent` decides what to
learn when. :meth:`PoseStateModel.to_arrays` and :meth:`PoseStateModel.from_arrays` give the whole map as
plain arrays (:data:`MAP_ARRAYS` names them; `models.navigation.persistence` writes them to a file).
"""

from __future__ import annotations

import numpy as np

from factorgraph.graph import FactorGraph
from factorgraph.sparse import EMPTY, SparseConditionalFactor
from factorgraph.storage import GrowableArray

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
    "colours": "(num_colours,) int64: the colour of each outcome index, in order of first sight",
    "state_pose": "(num_states,) int64: the pose index of each state",
    "visited": "(num_states,) bool: the states whose room the agent has been in",
    "imagined": "(num_states, 4) bool: the (state, move) pairs already imagined",
    "colour_counts": "(num_colours, num_states) float64: Dirichlet counts of A_o",
    "transition_rows": "(num_states, 5, K) int64: B_s slots, the next state of each slot, -1 when empty",
    "transition_counts": "(num_states, 5, K) float64: B_s slots, the Dirichlet count of each slot",
}
"""The arrays that are the whole map (``A_p`` is one count per state at its pose, so ``state_pose`` is it)."""


def moved(pose: Pose, action: int) -> Pose:
    """The pose reached from ``pose`` by ``action`` when the move is open."""
    d_row, d_col = OFFSETS[action]
    return pose[0] + d_row, pose[1] + d_col


class PoseStateModel:
    """The agent's growing map: states, their poses and colours, and how actions move between them.

    Args:
        config: the hyper-parameters (rates and priors are read from it).
        first_colour: the colour seen at the start; the model starts with one state at pose ``(0, 0)``,
            certain on that colour (``lr_observation`` counts).
    """

    def __init__(self, config: NavigationConfig, first_colour: int):
        self._assemble(config, {
            "poses": np.zeros((1, 2), dtype=np.int64),
            "colours": np.array([int(first_colour)]),
            "state_pose": np.zeros(1, dtype=np.int64),
            "visited": np.ones(1, dtype=bool),
            "imagined": np.zeros((1, len(MOVES)), dtype=bool),
            "colour_counts": np.array([[config.lr_observation]]),
            "transition_rows": np.full((1, NUM_ACTIONS, 2), EMPTY),
            "transition_counts": np.zeros((1, NUM_ACTIONS, 2)),
        })
        self._initialise_columns(0)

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
            "transition_rows": self.B.rows.copy(),
            "transition_counts": self.B.counts.copy(),
        }

    def _assemble(self, config: NavigationConfig, arrays: dict[str, np.ndarray]) -> None:
        """Build the graph, its factors and the bookkeeping from checked map arrays."""
        self.config = config
        num_states = arrays["state_pose"].size
        graph = FactorGraph()
        self.graph = graph
        self.state = graph.add_variable("state", num_states)
        self.colour = graph.add_variable("colour", arrays["colours"].size)
        self.pose = graph.add_variable("pose", arrays["poses"].shape[0])
        self.action = graph.add_variable("action", NUM_ACTIONS)
        self.A_o = graph.add_conditional(self.colour, [self.state], counts=arrays["colour_counts"], name="A_o")
        self.A_p = graph.add(SparseConditionalFactor(self.pose, [self.state], capacity=1, name="A_p"))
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
        self.A_p.learn_entries(self.state_pose, [np.arange(num_states)], 1.0)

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
        """``(num_states,)`` the pose index each state was created at (its certain ``A_p`` entry)."""
        return self._state_pose.array

    def pose_index(self, pose: Pose) -> int | None:
        """The index of ``pose`` (agent frame), or None if no state was ever placed there."""
        return self._pose_index.get(pose)

    def state_at(self, pose: Pose) -> int | None:
        """The state created at ``pose``, or None."""
        index = self._pose_index.get(pose)
        return None if index is None else int(np.flatnonzero(self.state_pose == index)[0])

    def colour_outcome(self, colour: int) -> int:
        """The outcome index of ``colour``, growing ``A_o``'s outcomes when it is new.

        A new colour gets ``colour_prior`` counts in every unvisited state (they may be of any colour) and
        none in the visited ones (their colour has been seen).
        """
        colour = int(colour)
        if colour in self._colour_index:
            return self._colour_index[colour]
        fill = np.where(self.visited, 0.0, self.config.colour_prior)[None, :]
        self.graph.grow(self.colour, 1, fill={self.A_o.name: fill})
        self._colour_index[colour] = len(self.colours)
        self.colours.append(colour)
        return self._colour_index[colour]

    # --- growth ------------------------------------------------------------------------------------------

    def add_state(self, pose: Pose) -> int:
        """A new state for the unindexed ``pose``: certain on it, uniform on colour; returns its index."""
        if pose in self._pose_index:
            raise ValueError(f"pose {pose} already has a state")
        pose_index = self.pose.num_states
        self.graph.grow(self.pose, 1)
        self.graph.grow(self.state, 1, fill={self.A_o.name: np.full((self.num_colours, 1), self.config.colour_prior)})
        state = self.num_states - 1
        self.poses.append(pose)
        self._pose_index[pose] = pose_index
        self._visited.grow(0, 1, False)
        self._imagined.grow(0, 1, False)
        self._state_pose.grow(0, 1, pose_index)
        self.A_p.learn_entries(pose_index, [state], 1.0)
        self._initialise_columns(state)
        return state

    def _initialise_columns(self, state: int) -> None:
        """Self-loop prior on every move of ``state``, identity for STAY."""
        self.B.learn_entries(state, [state, np.array(MOVES)], self.config.transition_prior)
        self.B.learn_entries(state, [state, STAY], 1.0)

    # --- learning ----------------------------------------------------------------------------------------

    def mark_visited(self, state: int) -> None:
        self._visited.array[state] = True

    def learn_colour(self, belief: np.ndarray, outcome: int) -> None:
        """``pA_o += lr_observation * onehot(outcome) (x) q(s)`` (only the belief's support is touched)."""
        self.A_o.learn_outer(np.eye(self.num_colours)[outcome], belief, lr=self.config.lr_observation)

    def learn_move(self, previous: np.ndarray, current: np.ndarray, action: int, changed: bool) -> None:
        """An experienced move: ``pB[:, :, a] += lr_move * q(s_t) (x) q(s_t-1)``; its reverse at
        ``lr_move_reverse`` when the state changed."""
        onehot = np.eye(NUM_ACTIONS)[action]
        self.B.learn_outer(current, previous, onehot, lr=self.config.lr_move)
        if changed and REVERSE[action] >= 0:
            self.B.learn_outer(previous, current, np.eye(NUM_ACTIONS)[REVERSE[action]], lr=self.config.lr_move_reverse)

    def learn_walls(self, belief: np.ndarray, blocked: np.ndarray) -> None:
        """Self-loops of the blocked moves ``blocked`` (action indices) at ``lr_wall * q(s)``."""
        support = np.flatnonzero(belief)
        if not support.size or not np.size(blocked):
            return
        states = np.repeat(support, np.size(blocked))
        moves = np.tile(np.asarray(blocked, dtype=np.int64), support.size)
        self.B.learn_entries(states, [states, moves], np.repeat(belief[support], np.size(blocked)),
                             lr=self.config.lr_wall)

    def imagine(self, state: int, open_moves: np.ndarray) -> list[int]:
        """Growth by imagination from ``state`` through the open moves ``open_moves`` (action indices).

        A target pose with no state gets a new one, with the imagined move learnt at ``lr_imagined`` and its
        reverse at ``lr_imagined_reverse``. With ``imagine_known_links`` an open move to an existing state
        is imagined too, once per (state, move). Returns the new states.
        """
        pose = self.poses[int(self.state_pose[state])]
        new = []
        for move in np.asarray(open_moves, dtype=np.int64):
            target = moved(pose, int(move))
            if target not in self._pose_index:
                created = self.add_state(target)
                new.append(created)
                self.B.learn_entries(created, [state, move], 1.0, lr=self.config.lr_imagined)
                self.B.learn_entries(state, [created, REVERSE[move]], 1.0, lr=self.config.lr_imagined_reverse)
                self._imagined.array[state, move] = True
            elif self.config.imagine_known_links and not self._imagined.array[state, move]:
                self.B.learn_entries(self.state_at(target), [state, move], 1.0, lr=self.config.lr_imagined)
                self._imagined.array[state, move] = True
        return new

    # --- inference pieces --------------------------------------------------------------------------------

    def predict(self, belief: np.ndarray, action: int) -> np.ndarray:
        """``B[:, :, action] q``, ``(num_states,)`` (linear; sums to the mass of columns with entries)."""
        return self.B.predict(belief, int(action))

    def likelihood_of_colour(self, colour: int) -> np.ndarray:
        """``P(colour | s)``, ``(num_states,)``, without growing the model.

        For a colour already seen, ``A_o[outcome, :]``; for a colour never seen, what that row will be once
        :meth:`colour_outcome` adds it: ``colour_prior / (column total + colour_prior)`` at unvisited states,
        0 at visited ones.
        """
        colour = int(colour)
        if colour in self._colour_index:
            return self.A_o.table[self._colour_index[colour]]
        prior = self.config.colour_prior
        return np.where(self.visited, 0.0, prior / (self.A_o.counts.sum(axis=0) + prior))

    def blocked_probabilities(self, states: np.ndarray | None = None) -> np.ndarray:
        """``B[s, s, m]`` for each of ``states`` (default: all) and move, ``(len(states), 4)``: the
        probability that move ``m`` leaves ``s`` where it is (a wall)."""
        states = np.arange(self.num_states) if states is None else np.asarray(states, dtype=np.int64)
        rows = self.B.rows[states[:, None], list(MOVES), :]
        own = rows == states[:, None, None]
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
        rows = self.B.rows[support, action]
        probs = self.B.probs[support, action]
        elsewhere = np.where(rows != support[:, None], probs, 0.0)
        total = elsewhere.sum(axis=1, keepdims=True)
        column = np.where(total > 0, elsewhere / np.where(total > 0, total, 1.0), probs)
        weights = column * belief[support, None]
        keep = (rows != EMPTY) & (weights > 0)
        return np.bincount(rows[keep], weights[keep], minlength=self.num_states)

    def pose_likelihood(self, pose: Pose) -> np.ndarray:
        """``A_p[pose, :]``, ``(num_states,)``; all zero for a pose with no index."""
        index = self._pose_index.get(pose)
        return np.zeros(self.num_states) if index is None else self.A_p.likelihood(index)

    # --- exports -----------------------------------------------------------------------------------------

    def transition_tensor(self) -> np.ndarray:
        """Dense ``B[next, prev, action]``, ``(num_states, num_states, 5)`` (quadratic: for scoring and tests)."""
        return self.B.dense()

    def pose_tensor(self) -> np.ndarray:
        """Dense ``A_p[pose, state]``."""
        return self.A_p.dense()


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
                       ("imagined", "b"), ("colour_counts", "f"), ("transition_rows", "i"),
                       ("transition_counts", "f")):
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
    }
    for name, shape in expected.items():
        if out[name].shape != shape or min(shape) < 1:
            raise ValueError(f"map array {name!r} must have shape {shape} (num_states={num_states}), "
                             f"got {out[name].shape}")
    slots = out["transition_rows"].shape
    if len(slots) != 3 or slots[:2] != (num_states, NUM_ACTIONS) or out["transition_counts"].shape != slots:
        raise ValueError(f"map arrays 'transition_rows' and 'transition_counts' must both have shape "
                         f"({num_states}, {NUM_ACTIONS}, K), got {slots} and {out['transition_counts'].shape}")
    if len({tuple(p) for p in out["poses"].tolist()}) != num_poses or tuple(out["poses"][0]) != (0, 0):
        raise ValueError("map array 'poses' must hold distinct poses, the start (0, 0) first")
    if len(set(out["colours"].tolist())) != out["colours"].size or (out["colours"] < 0).any():
        raise ValueError("map array 'colours' must hold distinct colours >= 0")
    if (out["state_pose"] < 0).any() or (out["state_pose"] >= num_poses).any() \
            or np.unique(out["state_pose"]).size != num_states:
        raise ValueError(f"map array 'state_pose' must give each state its own pose index in [0, {num_poses})")
    if not out["visited"].any():
        raise ValueError("map array 'visited' must mark at least one state (the start is always visited)")
    counts = out["colour_counts"]
    if not np.isfinite(counts).all() or (counts < 0).any() or (counts.sum(axis=0) <= 0).any():
        raise ValueError("map array 'colour_counts' must be finite, >= 0, with a positive count in every column")
    return out

"""pymdp's task environments as gymnasium environments: the T-maze, cue chaining and the grid world.

Each is a generative process given by pymdp's tables, built here as pymdp 1.0's ``pymdp.envs`` builds them
(``TMaze``, ``CueChainingEnv``, ``GridWorld``), in numpy float64:

- ``A[m]``: ``(num_obs[m], *[num_states[f] for f in A_dependencies[m]])``, ``P(o_m | s)``;
- ``B[f]``: ``(num_states[f], *[num_states[d] for d in B_dependencies[f]], num_controls[f])``,
  ``P(s_f' | s, a_f)``;
- ``D[f]``: ``(num_states[f],)``, the distribution of the first state.

The environment draws the first state from ``D``, each next state from ``B`` and each outcome from ``A``,
with its seeded ``np_random``. :meth:`TableEnv.tables` gives these tables with preferences ``C`` as the
keyword arguments that :class:`~models.pomdp.model.POMDP` and ``Agent.like_pymdp_jax`` take, so an agent
whose model is the process is one line.

Interface (gymnasium's):

- ``reset(seed=, options={"state": [...]})``: the observation and ``info = {"state": [...]}`` (the true
  state, one index per factor; for analysis, not for the agent). Without ``options`` the state is drawn
  from ``D``.
- ``step(action)``: one action per state factor (``MultiDiscrete(num_controls)``; a single int when there is
  one factor), the five-tuple ``(observation, reward, terminated, truncated, info)``. The observation is a
  tuple of ints, one per modality (``Tuple(Discrete(num_obs[m]) ...)``; gymnasium's checker takes a tuple,
  not a list, for a ``Tuple`` space). ``terminated`` and ``truncated`` are always
  False: pymdp's tasks have no end. The reward is the task's (:meth:`TableEnv.reward`).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from aifgraph.envs.reset_options import reset_option


class TableEnv(gym.Env):
    """A generative process given by ``A``, ``B``, ``D`` and their dependencies (module docstring).

    Args:
        A, B, D: lists of arrays, normalised over their first axis.
        A_dependencies, B_dependencies: the state factors each modality / factor reads (pymdp's lists).
        C: the preferences :meth:`tables` gives by default, ``{modality: (num_obs[m],) log-preferences}``;
            the other modalities' are zeros.
    """

    metadata = {"render_modes": []}

    def __init__(self, A, B, D, A_dependencies, B_dependencies, C: dict[int, Sequence[float]] | None = None) -> None:
        self.A = [np.asarray(a, dtype=np.float64) for a in A]
        self.B = [np.asarray(b, dtype=np.float64) for b in B]
        self.D = [np.asarray(d, dtype=np.float64) for d in D]
        self.A_dependencies = [list(deps) for deps in A_dependencies]
        self.B_dependencies = [list(deps) for deps in B_dependencies]
        self.num_obs = [a.shape[0] for a in self.A]
        self.num_states = [b.shape[0] for b in self.B]
        self.num_controls = [b.shape[-1] for b in self.B]
        self.preferences = {} if C is None else {m: np.asarray(c, dtype=np.float64) for m, c in C.items()}
        self.observation_space = spaces.Tuple(spaces.Discrete(n) for n in self.num_obs)
        self.action_space = spaces.MultiDiscrete(self.num_controls)
        self._state: list[int] | None = None

    def tables(self, C: Sequence | None = None) -> dict[str, Any]:
        """``A, B, C, D, A_dependencies, B_dependencies`` as ``POMDP(**...)`` and ``Agent.like_pymdp_jax(**...)``
        take them (copies). ``C``: one ``(num_obs[m],)`` array per modality; default the task's preferences
        (zeros for the modalities it prefers nothing in)."""
        if C is None:
            C = [self.preferences.get(m, np.zeros(n)) for m, n in enumerate(self.num_obs)]
        elif len(C) != len(self.A):
            raise ValueError(f"C must have one array per modality ({len(self.A)}), got {len(C)}")
        return dict(
            A=[a.copy() for a in self.A], B=[b.copy() for b in self.B], C=[np.array(c, dtype=np.float64) for c in C],
            D=[d.copy() for d in self.D], A_dependencies=[list(d) for d in self.A_dependencies],
            B_dependencies=[list(d) for d in self.B_dependencies],
        )

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        state = reset_option(options, "state")
        if state is None:
            self._state = [self._draw(d) for d in self.D]
        else:
            self._state = _indices(state, self.num_states, "options['state']", "state factor")
        return self._observe(), {"state": list(self._state)}

    def step(self, action):
        if self._state is None:
            raise RuntimeError("call reset() before step()")
        action = _indices(action, self.num_controls, "action", "state factor")
        previous = self._state
        self._state = [
            self._draw(b[(slice(None), *[previous[d] for d in deps], a)])
            for b, deps, a in zip(self.B, self.B_dependencies, action)
        ]
        observation = self._observe()
        return observation, self.reward(observation), False, False, {"state": list(self._state)}

    def reward(self, observation: tuple[int, ...]) -> float:
        """The reward of an outcome: 0 unless the task says otherwise."""
        return 0.0

    def _observe(self) -> tuple[int, ...]:
        return tuple(self._draw(a[(slice(None), *[self._state[d] for d in deps])])
                     for a, deps in zip(self.A, self.A_dependencies))

    def _draw(self, p: np.ndarray) -> int:
        return int(self.np_random.choice(len(p), p=p))


class TMaze(TableEnv):
    """pymdp's T-maze (``pymdp.envs.TMaze``): a mouse at the centre, cheese in one arm, a shock in the other,
    a cue below that says which arm has the cheese.

    Factors: location (``CENTRE, LEFT, RIGHT, CUE, MIDDLE``; the arms open off the middle, the cue off the
    centre; action ``a`` goes to location ``a`` if it is adjacent, else stays) and reward condition (cheese
    left 0, right 1; one action). Modalities: location; outcome (none, reward, punishment); cue (none,
    left, right). Reward +1 for the reward outcome, -1 for punishment; :meth:`tables`'s default ``C``
    prefers them by 2 and -3, as pymdp's T-maze demo does.

    Args:
        reward_probability: P(reward) in the arm with the cheese (else no outcome; with
            ``dependent_outcomes``, else punishment).
        punishment_probability: P(punishment) in the other arm (else no outcome); not used with
            ``dependent_outcomes``, where the other arm punishes with ``reward_probability``.
        cue_validity: P(the cue shows the arm with the cheese).
        reward_condition: 0 or 1 to fix the arm with the cheese; None draws it (``D`` uniform).
    """

    CENTRE, LEFT, RIGHT, CUE, MIDDLE = range(5)
    NO_OUTCOME, REWARD, PUNISHMENT = range(3)
    ADJACENT = {(0, 3), (3, 0), (0, 4), (4, 0), (4, 1), (1, 4), (4, 2), (2, 4)}

    def __init__(self, reward_probability: float = 1.0, punishment_probability: float = 1.0,
                 cue_validity: float = 0.95, reward_condition: int | None = None,
                 dependent_outcomes: bool = False) -> None:
        p_reward = _probability(reward_probability, "reward_probability")
        p_punish = _probability(punishment_probability, "punishment_probability")
        validity = _probability(cue_validity, "cue_validity")
        condition = _optional_index(reward_condition, 2, "reward_condition")
        n = 5
        outcome = np.zeros((3, n, 2))
        cue = np.zeros((3, n, 2))
        outcome[self.NO_OUTCOME] = 1.0
        cue[self.NO_OUTCOME] = 1.0
        for c in range(2):
            cheese, shock = (self.LEFT, self.RIGHT) if c == 0 else (self.RIGHT, self.LEFT)
            outcome[:, cheese, c] = 0.0
            outcome[self.REWARD, cheese, c] = p_reward
            outcome[self.PUNISHMENT if dependent_outcomes else self.NO_OUTCOME, cheese, c] = 1.0 - p_reward
            outcome[:, shock, c] = 0.0
            if dependent_outcomes:
                outcome[self.PUNISHMENT, shock, c], outcome[self.REWARD, shock, c] = p_reward, 1.0 - p_reward
            else:
                outcome[self.PUNISHMENT, shock, c], outcome[self.NO_OUTCOME, shock, c] = p_punish, 1.0 - p_punish
            cue[:, self.CUE, c] = 0.0
            cue[1 + c, self.CUE, c] = validity
            cue[2 - c, self.CUE, c] = 1.0 - validity
        location = np.zeros((n, n, n))
        for here in range(n):
            for a in range(n):
                location[a if (here, a) in self.ADJACENT else here, here, a] = 1.0
        super().__init__(
            A=[np.eye(n), outcome, cue], B=[location, np.eye(2).reshape(2, 2, 1)],
            D=[np.eye(n)[self.CENTRE], np.full(2, 0.5) if condition is None else np.eye(2)[condition]],
            A_dependencies=[[0], [0, 1], [0, 1]], B_dependencies=[[0], [1]],
            C={1: [0.0, 2.0, -3.0]},
        )

    def reward(self, observation: tuple[int, ...]) -> float:
        return {self.REWARD: 1.0, self.PUNISHMENT: -1.0}.get(observation[1], 0.0)


class CueChaining(TableEnv):
    """pymdp's cue-chaining grid (``pymdp.envs.CueChainingEnv``): cue 1 says which of the cue-2 locations is
    informative, that one says which reward location has the cheese.

    Factors: location (``row * cols + col``; actions ``UP, DOWN, LEFT, RIGHT, STAY``, a move off the grid
    stays), cue-2 state (which of ``cue2_locations``; one action), reward condition (which of
    ``reward_locations`` has the cheese; one action). Modalities: location; cue 1 (null, or the cue-2
    state at ``cue1_location``); cue 2 (null, or the reward condition at the informative cue-2 location);
    reward (null, cheese, shock at the reward locations). Reward +1 for cheese, -1 for shock;
    :meth:`tables`'s default ``C`` prefers them by 2 and -4 (ours: pymdp's environment carries no
    preferences).

    Args: as ``pymdp.envs.CueChainingEnv`` (``(row, col)`` coordinates; ``cue2_state`` and
    ``reward_condition`` fix the hidden states, None draws them uniformly).
    """

    UP, DOWN, LEFT, RIGHT, STAY = range(5)
    NULL, CHEESE, SHOCK = range(3)

    def __init__(self, grid_shape: tuple[int, int] = (5, 7), start_location: tuple[int, int] = (0, 0),
                 cue1_location: tuple[int, int] = (2, 0),
                 cue2_locations: Sequence[tuple[int, int]] = ((0, 2), (1, 3), (3, 3), (4, 2)),
                 reward_locations: Sequence[tuple[int, int]] = ((1, 5), (3, 5)),
                 cue2_state: int | None = None, reward_condition: int | None = None) -> None:
        rows, cols = _grid_shape(grid_shape, "grid_shape")
        self.grid_shape = (rows, cols)
        if len(cue2_locations) == 0:
            raise ValueError("cue2_locations must name at least one (row, col)")
        if len(reward_locations) != 2:
            raise ValueError(f"reward_locations must name exactly two (row, col) (cheese and shock), "
                             f"got {len(reward_locations)}")
        start = self._index(start_location, "start_location")
        cue1 = self._index(cue1_location, "cue1_location")
        cue2 = [self._index(c, "cue2_locations") for c in cue2_locations]
        rewards = [self._index(r, "reward_locations") for r in reward_locations]
        n, k = rows * cols, len(cue2)
        cue2_state = _optional_index(cue2_state, k, "cue2_state")
        reward_condition = _optional_index(reward_condition, 2, "reward_condition")
        cue1_obs = np.zeros((1 + k, n, k))
        cue1_obs[0] = 1.0
        cue1_obs[:, cue1, :] = np.eye(1 + k)[:, 1:]
        cue2_obs = np.zeros((3, n, k, 2))
        cue2_obs[0] = 1.0
        for state, where in enumerate(cue2):
            cue2_obs[:, where, state, :] = np.eye(3)[:, 1:]
        reward_obs = np.zeros((3, n, 2))
        reward_obs[self.NULL] = 1.0
        for place, where in enumerate(rewards):
            reward_obs[:, where, :] = 0.0
            for condition in range(2):
                reward_obs[self.CHEESE if place == condition else self.SHOCK, where, condition] = 1.0
        location = np.zeros((n, n, 5))
        for here in range(n):
            row, col = divmod(here, cols)
            targets = ((max(row - 1, 0), col), (min(row + 1, rows - 1), col), (row, max(col - 1, 0)),
                       (row, min(col + 1, cols - 1)), (row, col))
            for a, (r, c) in enumerate(targets):
                location[r * cols + c, here, a] = 1.0
        super().__init__(
            A=[np.eye(n), cue1_obs, cue2_obs, reward_obs],
            B=[location, np.eye(k).reshape(k, k, 1), np.eye(2).reshape(2, 2, 1)],
            D=[np.eye(n)[start], _fixed_or_uniform(cue2_state, k), _fixed_or_uniform(reward_condition, 2)],
            A_dependencies=[[0], [0, 1], [0, 1, 2], [0, 2]], B_dependencies=[[0], [1], [2]],
            C={3: [0.0, 2.0, -4.0]},
        )

    def reward(self, observation: tuple[int, ...]) -> float:
        return {self.CHEESE: 1.0, self.SHOCK: -1.0}.get(observation[3], 0.0)

    def _index(self, coord, name: str) -> int:
        return _cell_index(coord, self.grid_shape, name)


class GridWorld(TableEnv):
    """pymdp's grid world (``pymdp.envs.GridWorld``): one location factor ``row * cols + col``, observed
    exactly; actions ``UP, RIGHT, DOWN, LEFT`` and, with ``include_stay``, ``STAY``. A move off the grid or
    into a wall stays; another move succeeds with ``success_prob`` and otherwise stays. Reward 0 and
    no preferences.

    Args:
        shape: ``(rows, cols)``.
        walls: ``(row, col)`` cells that cannot be entered.
        initial_position: ``(row, col)`` or a cell index to start at; None: uniform over the free cells.
        include_stay, success_prob: as above.
    """

    UP, RIGHT, DOWN, LEFT, STAY = range(5)

    def __init__(self, shape: tuple[int, int] = (3, 3), walls: Iterable[tuple[int, int]] | None = None,
                 initial_position: tuple[int, int] | int | None = None, include_stay: bool = True,
                 success_prob: float = 1.0) -> None:
        rows, cols = _grid_shape(shape, "shape")
        self.shape = (rows, cols)
        if not isinstance(include_stay, (bool, np.bool_)):
            raise ValueError(f"include_stay must be a bool, got {include_stay!r}")
        success = _probability(success_prob, "success_prob")
        n = rows * cols
        blocked = {_cell_index(w, self.shape, "walls") for w in (walls or ())}
        location = np.zeros((n, n, 4 + int(include_stay)))
        for here in range(n):
            row, col = divmod(here, cols)
            for a, (r, c) in enumerate(((row - 1, col), (row, col + 1), (row + 1, col), (row, col - 1))):
                there = r * cols + c
                if 0 <= r < rows and 0 <= c < cols and there not in blocked:
                    location[there, here, a] += success
                    location[here, here, a] += 1.0 - success
                else:
                    location[here, here, a] = 1.0
            if include_stay:
                location[here, here, self.STAY] = 1.0
        if initial_position is None:
            free = np.array([i not in blocked for i in range(n)], dtype=np.float64)
            if not free.any():
                raise ValueError("walls cover every cell: give at least one free cell")
            start = free / free.sum()
        else:
            if isinstance(initial_position, (int, np.integer)) and not isinstance(initial_position, bool):
                if not 0 <= initial_position < n:
                    raise ValueError(f"initial_position must be a cell index in 0..{n - 1}, got {initial_position!r}")
                cell = int(initial_position)
            else:
                cell = _cell_index(initial_position, self.shape, "initial_position")
            if cell in blocked:
                raise ValueError(f"initial_position {initial_position!r} is a wall")
            start = np.eye(n)[cell]
        super().__init__(A=[np.eye(n)], B=[location], D=[start], A_dependencies=[[0]], B_dependencies=[[0]])


def _fixed_or_uniform(fixed: int | None, size: int) -> np.ndarray:
    return np.full(size, 1.0 / size) if fixed is None else np.eye(size)[fixed]


def _indices(value, sizes: list[int], name: str, per: str) -> list[int]:
    """``value`` as one int per entry of ``sizes``, each in ``0..size-1`` (an int alone when there is one)."""
    if len(sizes) == 1 and np.ndim(value) == 0:
        value = [value]
    items = list(value) if isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, str) else None
    ranges = ", ".join(f"0..{s - 1}" for s in sizes)
    if (items is None or len(items) != len(sizes)
            or any(isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)) for i in items)):
        raise ValueError(f"{name} must be one int per {per} ({len(sizes)}: {ranges}), got {value!r}")
    if any(not 0 <= int(i) < s for i, s in zip(items, sizes)):
        raise ValueError(f"{name} must be in {ranges}, got {value!r}")
    return [int(i) for i in items]


def _probability(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not 0 <= value <= 1:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
    return float(value)


def _optional_index(value, size: int, name: str) -> int | None:
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 0 <= value < size:
        raise ValueError(f"{name} must be None or an int in 0..{size - 1}, got {value!r}")
    return int(value)


def _grid_shape(shape, name: str) -> tuple[int, int]:
    if (not isinstance(shape, (tuple, list)) or len(shape) != 2
            or any(isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 1 for s in shape)):
        raise ValueError(f"{name} must be (rows, cols) of positive ints, got {shape!r}")
    return int(shape[0]), int(shape[1])


def _cell_index(coord, shape: tuple[int, int], name: str) -> int:
    rows, cols = shape
    if (not isinstance(coord, (tuple, list, np.ndarray)) or len(coord) != 2
            or any(isinstance(c, bool) or not isinstance(c, (int, np.integer)) for c in coord)
            or not (0 <= coord[0] < rows and 0 <= coord[1] < cols)):
        raise ValueError(f"{name}: each cell must be (row, col) with 0 <= row < {rows} and 0 <= col < {cols}, "
                         f"got {coord!r}")
    return int(coord[0]) * cols + int(coord[1])

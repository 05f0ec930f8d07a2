"""The room-level interface every world environment offers (`RoomsEnv`, `MiniGridRooms`).

- Actions: ``Discrete(5)``, ``LEFT=0, RIGHT=1, UP=2, DOWN=3, STAY=4`` on ``(row, col)`` poses, UP is row - 1.
- Observation: ``{"colour": Discrete(n_colours), "doors": MultiBinary(4)}``; ``doors[m]`` is 1 when move ``m``
  (LEFT, RIGHT, UP, DOWN in that order) goes through a door from the current room. With ``door_sense=False``
  the observation has no ``"doors"`` key at all (so nothing can be read off it): walls are learnt by bumping.
- ``info``: ``pose`` (true ``(row, col)`` after the step), ``moved`` (whether the action itself changed the
  room: the agent's proprioception), ``kidnapped`` (whether the agent was carried elsewhere this step) and
  ``slipped`` (whether a slip replaced the action; for analysis, not for the agent).
- Reward 0; ``terminated`` is always False (exploration has no terminal state); ``truncated`` once ``max_steps``
  steps have been taken, if given.
- ``reset(seed=, options={"start": (row, col)})``; without a start, a room drawn uniformly with the
  environment's seeded ``np_random``.
- Kidnapping: ``kidnap={"step": t, "to": (row, col)}`` (or a list of those): at the ``t``-th call of ``step``
  after a reset (1-based), the action is carried out as usual, then the agent is moved to room ``to``; that
  step's observation is of ``to``, ``moved`` still reports the action alone and ``kidnapped`` is True.
- Uncertainty (`envs.uncertainty`): ``slip``, ``colour_noise``, ``door_noise``, ``kidnap_rate`` and
  ``changes``, drawn with the seeded ``np_random``; ``info["slipped"]`` says whether a slip replaced the
  action. With their defaults nothing is drawn. ``self.world`` is the world as it stands (it changes with
  ``changes``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from aifgraph.envs.reset_options import reset_option
from aifgraph.envs.uncertainty import Uncertainty, change_schedule, scheduled_step
from aifgraph.envs.world import ACTION_NAMES, MOVES, N_ACTIONS, STAY, Cell, World


class RoomLevelEnv(gym.Env, ABC):
    """Base of the room-level environments: spaces, options, episode bookkeeping (module docstring).

    A subclass says how the agent is placed, how an action moves it and what it perceives, through
    `_start_at`, `_carry_to`, `_act`, `_pose` and `_perceive`.
    """

    def __init__(
        self,
        world: World,
        *,
        door_sense: bool = True,
        kidnap: dict | list[dict] | None = None,
        max_steps: int | None = None,
        uncertainty: Uncertainty | None = None,
    ) -> None:
        if uncertainty is None:
            uncertainty = Uncertainty()
        if not isinstance(uncertainty, Uncertainty):
            raise TypeError(f"uncertainty must be an envs.Uncertainty, got {type(uncertainty).__name__}")
        if not isinstance(door_sense, bool):
            raise TypeError(f"door_sense must be a bool, got {door_sense!r}")
        if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1):
            raise ValueError(f"max_steps must be None or an int >= 1, got {max_steps!r}")
        self.world = world
        self.initial_world = world
        self.uncertainty = uncertainty
        self._changes = change_schedule(uncertainty.changes, world)
        self.door_sense = door_sense
        self.max_steps = max_steps
        self.kidnaps = _kidnap_schedule(kidnap, world)
        observation = {"colour": spaces.Discrete(world.n_colours)}
        if door_sense:
            observation["doors"] = spaces.MultiBinary(len(MOVES))
        self.observation_space = spaces.Dict(observation)
        self.action_space = spaces.Discrete(N_ACTIONS)
        self._steps: int | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        start = reset_option(options, "start")
        if start is None:
            start = self.world.rooms[int(self.np_random.integers(self.world.n_rooms))]
        if self.world is not self.initial_world:
            self._set_world(self.initial_world)
        self._start_at(self.world.check_room(start, "options['start']"))
        self._steps = 0
        return self._observation(), {"pose": self._pose(), "moved": False, "kidnapped": False, "slipped": False}

    def step(self, action: int) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self._steps is None:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(f"action must be an int in 0..{N_ACTIONS - 1} {ACTION_NAMES}, got {action!r}")
        before = self._pose()
        taken = self._slipped(int(action), before)
        self._act(taken)
        moved = self._pose() != before
        self._steps += 1
        if self._steps in self._changes:
            self._set_world(self._changes[self._steps])
        kidnapped = self._steps in self.kidnaps
        if kidnapped:
            self._carry_to(self.kidnaps[self._steps])
        elif self.uncertainty.kidnap_rate and self.np_random.random() < self.uncertainty.kidnap_rate:
            here = self.world.index(self._pose())
            others = [i for i in range(self.world.n_rooms) if i != here]
            if others:
                kidnapped = True
                self._carry_to(self.world.rooms[others[int(self.np_random.integers(len(others)))]])
        truncated = self.max_steps is not None and self._steps >= self.max_steps
        info = {"pose": self._pose(), "moved": moved, "kidnapped": kidnapped, "slipped": taken != int(action)}
        return self._observation(), 0.0, False, truncated, info

    def _slipped(self, action: int, cell: Cell) -> int:
        """The action carried out: ``action``, or with probability ``slip`` (a move only) STAY or another
        open move, drawn uniformly."""
        if not self.uncertainty.slip or action == STAY or self.np_random.random() >= self.uncertainty.slip:
            return action
        open_moves = self.world.open_moves(cell)
        alternatives = [STAY] + [m for m in MOVES if m != action and open_moves[m]]
        return int(alternatives[int(self.np_random.integers(len(alternatives)))])

    def _observation(self) -> dict[str, Any]:
        colour, doors = self._perceive()
        noise = self.uncertainty
        if noise.colour_noise and self.np_random.random() < noise.colour_noise:
            others = [c for c in self._colours if c != colour]
            if others:
                colour = int(others[int(self.np_random.integers(len(others)))])
        observation: dict[str, Any] = {"colour": colour}
        if self.door_sense:
            if noise.door_noise:
                doors = doors ^ (self.np_random.random(len(MOVES)) < noise.door_noise)
            observation["doors"] = doors.astype(np.int8)
        return observation

    @property
    def change_steps(self) -> tuple[int, ...]:
        """The steps at which the doors change (``uncertainty.changes``), in order."""
        return tuple(sorted(self._changes))

    @property
    def _colours(self) -> list[int]:
        return sorted({int(c) for c in self.world.colours.ravel() if c >= 0})

    def _set_world(self, world: World) -> None:
        """The world's walls changed (``changes``): from now on moves and the door sense follow ``world``."""
        self.world = world

    @abstractmethod
    def _start_at(self, cell: Cell) -> None:
        """Begin an episode with the agent in room ``cell``."""

    @abstractmethod
    def _carry_to(self, cell: Cell) -> None:
        """Move the agent to room ``cell`` mid-episode (kidnapping)."""

    @abstractmethod
    def _act(self, action: int) -> None:
        """Carry out one room-level action."""

    @abstractmethod
    def _pose(self) -> Cell:
        """The agent's true room."""

    @abstractmethod
    def _perceive(self) -> tuple[int, np.ndarray]:
        """The colour of the current room and the ``(4,)`` bool open-move mask (LEFT, RIGHT, UP, DOWN)."""


def _kidnap_schedule(kidnap: object, world: World) -> dict[int, Cell]:
    """``{step: room}`` from None, one ``{"step": t, "to": (row, col)}`` or a list of them."""
    if kidnap is None:
        return {}
    events = [kidnap] if isinstance(kidnap, dict) else kidnap
    if not isinstance(events, (list, tuple)):
        raise TypeError(f"kidnap must be None, a dict or a list of dicts, got {type(kidnap).__name__}")
    schedule: dict[int, Cell] = {}
    for event in events:
        if not isinstance(event, dict) or set(event) != {"step", "to"}:
            raise ValueError(f"kidnap: each event must be a dict with keys 'step' and 'to', got {event!r}")
        schedule[scheduled_step(event, schedule, "kidnap")] = world.check_room(event["to"], "kidnap 'to'")
    return schedule

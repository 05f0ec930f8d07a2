"""A MiniGrid world at cell level: the agent's side sees only the egocentric view, the scorer's side the truth.

:class:`MiniGridTask` builds the simulator, from a registered MiniGrid environment id (``MiniGrid-FourRooms-v0``)
or from one of the project's worlds or layouts built tile by tile (`RoomWorldMiniGrid`, ``room_size`` floor
tiles a side). It keeps the simulator to itself and hands out two things:

- ``task.env``, an :class:`EgocentricMiniGrid`: a gymnasium environment whose observations are exactly what a
  MiniGrid agent gets, ``{"image", "direction"}`` (`envs.egocentric`), whose actions are MiniGrid's primitive
  actions, and whose ``info`` is empty. It holds no reference an agent could follow to the simulator.
- the scorer's view, read from the simulator: :attr:`MiniGridTask.truth` (`envs.cell_truth`, computed at each
  reset from the full grid), :meth:`MiniGridTask.seen` (the world cells in the current view), the true pose
  and a render, for scoring and figures only.

MiniGrid's own step limit is lifted (the runner sets its own); stepping on a goal or lava ends the episode.
With ``slip > 0`` the world's moves may fail: each ``forward`` leaves the agent where it was with that
probability (MiniGrid's ``done`` is stepped instead), drawn from the task's own generator, seeded at each reset.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces
from minigrid.core.actions import Actions
from minigrid.minigrid_env import MiniGridEnv

from aifgraph.envs.cell_truth import CellTruth, cell_truth
from aifgraph.envs.egocentric import UNSEEN, view_to_world
from aifgraph.envs.minigrid_world import RoomWorldMiniGrid
from aifgraph.envs.named_worlds import resolve_world
from aifgraph.envs.world import World

NO_STEP_LIMIT = 2**62
"""The simulator's ``max_steps`` once built: the runner, not MiniGrid, decides when an episode stops."""
SLIP_STREAM = 0x511B
"""The seed's companion for the generator of failed moves (``default_rng([seed, SLIP_STREAM])``)."""
WORLD_SPEC_SEPARATOR = "@"
"""A world at tile level is named ``WORLD@ROOM_SIZE`` (``grid_3x3@5``) in results and sweeps."""


class EgocentricMiniGrid(gymnasium.Env):
    """What an agent gets of a MiniGrid world: the egocentric view and its heading, MiniGrid's actions.

    ``reset(seed=)`` returns ``(obs, {})`` and ``step(action)`` ``(obs, reward, terminated, truncated, {})``
    with ``obs = {"image": (V, V, 3) uint8, "direction": int}``; ``truncated`` is always False (the caller
    stops). Actions are MiniGrid's ``Actions`` values (0 left, 1 right, 2 forward, 3 pickup, 4 drop, 5 toggle,
    6 done). The simulator is reachable only through the :class:`MiniGridTask` that made this.
    """

    metadata = {"render_modes": []}

    def __init__(self, step, reset, view_size: int) -> None:
        self.__step, self.__reset = step, reset
        self.observation_space = spaces.Dict({
            "image": spaces.Box(0, 255, (view_size, view_size, 3), dtype=np.uint8),
            "direction": spaces.Discrete(4),
        })
        self.action_space = spaces.Discrete(len(Actions))

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options:
            raise ValueError("EgocentricMiniGrid.reset takes no options (the start is the task's)")
        return _egocentric(self.__reset(seed)), {}

    def step(self, action):
        if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or not 0 <= action < len(Actions):
            raise ValueError(f"action must be one of MiniGrid's actions 0..{len(Actions) - 1}, got {action!r}")
        obs, reward, terminated = self.__step(int(action))
        return _egocentric(obs), float(reward), bool(terminated), False, {}


def _egocentric(obs: dict) -> dict:
    image = np.array(obs["image"], dtype=np.uint8)
    image.flags.writeable = False
    return {"image": image, "direction": int(obs["direction"])}


class MiniGridTask:
    """A MiniGrid world for a cell-level agent and its scorer (module docstring).

    Args:
        env_id: a registered MiniGrid environment id; or instead
        world / layout: one of the project's worlds (a `World` or a name) or layout text, built at tile level
            with ``room_size`` floor tiles a side (odd, >= 3).
        name: the label of results; default the id or ``WORLD@ROOM_SIZE``.
        slip: the probability that a ``forward`` fails (module docstring), in ``[0, 1)``.
        **kwargs: passed to ``gymnasium.make`` (with an id) or to `RoomWorldMiniGrid`.

    Raises:
        ValueError: neither or both of ``env_id`` and a world, an id that is not registered or not a MiniGrid
            environment, a slip outside ``[0, 1)``.
    """

    def __init__(self, env_id: str | None = None, *, world: World | str | None = None, layout: str | None = None,
                 room_size: int | None = None, name: str | None = None, slip: float = 0.0, **kwargs) -> None:
        if (env_id is None) == (world is None and layout is None):
            raise ValueError("give exactly one of env_id (a MiniGrid environment id) and world / layout")
        if isinstance(slip, bool) or not isinstance(slip, (int, float)) or not 0 <= slip < 1:
            raise ValueError(f"slip must be a number in [0, 1), got {slip!r}")
        self.slip = float(slip)
        self._slips = np.random.default_rng()
        if env_id is not None:
            if room_size is not None:
                raise ValueError("room_size sizes the rooms of a world built at tile level; an env_id has its own")
            sim = _make(env_id, kwargs)
            label = env_id
        else:
            resolved = resolve_world(world, layout)
            room_size = 5 if room_size is None else room_size
            sim = RoomWorldMiniGrid(resolved, room_size=room_size, **kwargs)
            label = f"{resolved.name or 'layout'}{WORLD_SPEC_SEPARATOR}{room_size}"
        sim.max_steps = NO_STEP_LIMIT
        self._sim: MiniGridEnv = sim
        self.name = label if name is None else name
        self.view_size = int(sim.agent_view_size)
        self.truth: CellTruth | None = None
        self._obs: dict | None = None
        task = self  # the environment keeps only two functions, not the task nor the simulator as attributes
        self.env = EgocentricMiniGrid(lambda action: task._step(action), lambda seed: task._reset(seed),
                                      self.view_size)

    def _reset(self, seed: int | None) -> dict:
        obs, _ = self._sim.reset(seed=seed)
        self._slips = np.random.default_rng(None if seed is None else [seed, SLIP_STREAM])
        self.truth = cell_truth(self._sim.grid.encode(), tuple(int(v) for v in self._sim.agent_pos))
        self._obs = obs
        return obs

    def _step(self, action: int) -> tuple[dict, float, bool]:
        if self._obs is None:
            raise RuntimeError("reset the environment before stepping it")
        if action == Actions.forward and self.slip and self._slips.random() < self.slip:
            action = Actions.done
        obs, reward, terminated, _, _ = self._sim.step(action)
        self._obs = obs
        return obs, reward, terminated

    @property
    def shape(self) -> tuple[int, int]:
        """``(W, H)`` of the grid."""
        return int(self._sim.width), int(self._sim.height)

    @property
    def pose(self) -> tuple[int, int, int]:
        """The true ``(x, y, heading)``: for scoring and figures, never for the agent."""
        x, y = self._sim.agent_pos
        return int(x), int(y), int(self._sim.agent_dir)

    def seen(self) -> tuple[np.ndarray, np.ndarray]:
        """``(xs, ys)``: the world cells in the current view (not ``unseen`` in the image; the agent's own cell
        included), inside the grid."""
        if self._obs is None:
            raise RuntimeError("reset the environment first")
        x, y, heading = self.pose
        xs, ys = view_to_world(x, y, heading, self.view_size)
        width, height = self.shape
        visible = (self._obs["image"][..., 0] != UNSEEN) & (xs >= 0) & (xs < width) & (ys >= 0) & (ys < height)
        return xs[visible], ys[visible]

    def grid_codes(self) -> np.ndarray:
        """``(W, H, 3)``: the whole grid as it stands, encoded (`envs.egocentric`): for scoring, never for the
        agent."""
        return self._sim.grid.encode()

    def render(self, agent: bool = True) -> np.ndarray:
        """``(H * tile, W * tile, 3)`` uint8: the whole world as MiniGrid draws it, with the agent or without."""
        if agent:
            return self._sim.get_frame(highlight=False, tile_size=self._sim.tile_size)
        return self._sim.grid.render(self._sim.tile_size, (-1, -1))


def _make(env_id: str, kwargs: dict) -> MiniGridEnv:
    if env_id not in gymnasium.registry:
        known = sorted(i for i in gymnasium.registry if i.startswith("MiniGrid-"))
        raise ValueError(f"unknown environment id {env_id!r}; MiniGrid's include {', '.join(known[:6])}, ...")
    sim = gymnasium.make(env_id, disable_env_checker=True, **kwargs).unwrapped
    if not isinstance(sim, MiniGridEnv):
        raise ValueError(f"{env_id!r} is not a MiniGrid environment (it makes a {type(sim).__name__})")
    return sim


def make_task(spec: str, room_size: int | None = None, slip: float = 0.0) -> MiniGridTask:
    """The task named ``spec``: a MiniGrid id, or ``WORLD@ROOM_SIZE`` / a world name with ``room_size`` for one
    of the project's worlds at tile level (the form results and sweeps record); ``slip`` as `MiniGridTask`."""
    if not isinstance(spec, str):
        raise TypeError(f"spec must be a string, got {type(spec).__name__}")
    if spec in gymnasium.registry or spec.startswith("MiniGrid-"):
        return MiniGridTask(spec, slip=slip)
    world, _, size = spec.partition(WORLD_SPEC_SEPARATOR)
    if size:
        if not size.isdigit():
            raise ValueError(f"{spec!r}: the room size after {WORLD_SPEC_SEPARATOR!r} must be an int")
        if room_size is not None and room_size != int(size):
            raise ValueError(f"{spec!r} names room size {size}, but room_size={room_size} was given")
        room_size = int(size)
    return MiniGridTask(world=world, room_size=room_size, slip=slip)

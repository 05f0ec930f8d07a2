"""The paper's CSCG baselines as agents: observe, retrain on the whole history, act, and score.

An experiment runner (it scores with :mod:`experiments.scoring` and drives an environment), so it lives with
the experiments; the model it trains is :class:`models.cscg.CSCG`.

Four variants (docs/paper_agent.md section 4), chosen by :class:`BaselineConfig`:

- ``observation="colour"``: the CSCG sees the room colour (aliased worlds repeat colours).
- ``observation="pose"`` ("pose ob"): each visited cell is its own symbol, the index of the agent's
  dead-reckoned pose in order of first visit (the agent knows whether it moved, and adds the move's offset);
  new symbols appear as it explores, and the model grows by :meth:`CSCG.add_observations` between
  retrainings.
- ``policy="random"``: a uniformly random move among LEFT, RIGHT, UP, DOWN (walls are bumped into).
- ``policy="navigate"``: navigation by the learned graph, where it can. The authors' "Viterbi navigation"
  falls back to a random walk whenever there is no goal, which in exploration is always; ours plans:

  1. *Untried moves first.* From the current belief over clones (:meth:`CSCG.filtered_belief`), bridge
     (:meth:`CSCG.bridge`: the max-product planner :class:`planners.viterbi.ViterbiPlanner`, which ignores
     pseudocount mass, ties broken by the agent's generator) to the nearest clone on the decoded path that
     has a move never taken from it in the history (zero hard count), then take that move.
  2. *Else the least visited.* Bridge to the decoded clones visited least often.
  3. *Else random.* No model yet (before the first retraining), no reachable target, or an observation
     that contradicts the plan (the plan is dropped; the next step replans).

  A plan is also dropped at every retraining (clone indices change).

Schedule (the paper's, all in :class:`BaselineConfig`): every ``retrain_every`` steps, a new model from
scratch on the whole history (``clones_per_symbol`` clones for every symbol seen, seeded random counts,
pseudocount ``pseudocount``), soft EM up to ``em_iterations`` (early stop), then pseudocount
``viterbi_pseudocount`` and Viterbi training up to ``viterbi_iterations``; decode the clone path, map each
cell to the clone decoded most often in it, and score with :mod:`experiments.scoring`. The CSCG never
takes STAY; for scoring, its STAY transitions are the identity (STAY is known to the agent, as it is to ours).

Steps count moves: step ``t`` is after ``t`` moves; retraining and scoring happen at ``t = 5, 10, ...``, so
the structure-learned step is a multiple of ``retrain_every``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from aifgraph.envs import RoomsEnv
from aifgraph.envs.world import MOVES, OFFSETS, STAY, World
from aifgraph.experiments.scoring import (
    ScoringConfig,
    believed_transitions,
    first_step_all_visited,
    most_frequent_state,
    structure_learned,
    true_transitions_believed,
)

from aifgraph.models.cscg import CSCG

OBSERVATIONS = ("colour", "pose")
POLICIES = ("random", "navigate")
UNKNOWN_CLONE = -1
"""Expected clone after an untried move in a plan: not checked against the observation."""


@dataclass(frozen=True)
class BaselineConfig:
    """A CSCG baseline agent and its training schedule; defaults are the paper's.

    Attributes:
        observation: ``"colour"`` (observations only) or ``"pose"`` (each visited cell a unique symbol).
        policy: ``"random"`` or ``"navigate"`` (module docstring).
        clones_per_symbol: clones of every symbol (10).
        pseudocount: pseudocount of the EM phase (0.05).
        retrain_every: steps between two retrainings from scratch (5).
        em_iterations: most EM iterations per retraining; EM stops earlier when the likelihood stops
            improving (200).
        viterbi_pseudocount: pseudocount of the Viterbi phase (1e-4).
        viterbi_iterations: most Viterbi-training iterations per retraining (100).
        bridge_max_steps: the longest path ``navigate`` plans (longer than any path in the paper's worlds).
        stop_when_learned: end the episode at the first step the structure is learned.
        scoring: the structure-learned criterion.
    """

    observation: str = "colour"
    policy: str = "random"
    clones_per_symbol: int = 10
    pseudocount: float = 0.05
    retrain_every: int = 5
    em_iterations: int = 200
    viterbi_pseudocount: float = 1e-4
    viterbi_iterations: int = 100
    bridge_max_steps: int = 40
    stop_when_learned: bool = True
    scoring: ScoringConfig = field(default_factory=ScoringConfig)

    def __post_init__(self) -> None:
        if self.observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {self.observation!r}")
        if self.policy not in POLICIES:
            raise ValueError(f"policy must be one of {POLICIES}, got {self.policy!r}")
        for name in ("clones_per_symbol", "retrain_every", "em_iterations", "viterbi_iterations", "bridge_max_steps"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")


@dataclass
class Episode:
    """What one baseline episode recorded.

    Attributes:
        rooms: ``(T + 1,)`` true room index (``World.rooms`` order) at each step.
        colours: ``(T + 1,)`` room colour at each step.
        symbols: ``(T + 1,)`` the symbol the CSCG saw (colour, or pose index).
        actions: ``(T,)`` the move taken after each step.
        transition_score: ``(T + 1,)`` fraction of the true transitions the latest model gives at least the
            threshold probability (NaN before the first retraining).
        learned: ``(T + 1,)`` whether the latest model had learned the structure.
        learned_step: the first step at which the structure was learned, or None.
        rooms_discovered_step: the first step at which every room had been visited, or None.
        model: the latest model (the end of the episode's), or None when it never retrained.
        cell_to_clone: ``(n_rooms,)`` the clone of each room (``World.rooms`` order) at the latest scoring,
            the clone decoded most often in it (``experiments.scoring.UNMAPPED``, -1, where none), or None before any.
    """

    rooms: np.ndarray
    colours: np.ndarray
    symbols: np.ndarray
    actions: np.ndarray
    transition_score: np.ndarray
    learned: np.ndarray
    learned_step: int | None
    rooms_discovered_step: int | None
    model: CSCG | None = None
    cell_to_clone: np.ndarray | None = None


class CSCGBaseline:
    """One CSCG baseline agent (module docstring) acting in ``world``.

    Args:
        world: the world (its ``successors`` are the truth when scoring, never read by the policy).
        config: the variant and its schedule.
        rng: seeded generator for model initialisation, tie-breaking and random moves.
    """

    def __init__(self, world: World, config: BaselineConfig, rng: np.random.Generator):
        self.world = world
        self.config = config
        self.rng = rng
        self.model: CSCG | None = None
        self.cell_to_clone: np.ndarray | None = None
        self._plan: list[tuple[int, int]] = []  # (action, clone expected after it)

    def retrain(self, symbols: np.ndarray, actions: np.ndarray) -> CSCG:
        """A model from scratch on the whole history (``actions`` one shorter than ``symbols``)."""
        c = self.config
        n_symbols = int(symbols.max()) + 1
        model = CSCG(np.full(n_symbols, c.clones_per_symbol), len(MOVES), pseudocount=c.pseudocount, rng=self.rng,
                     dense_init=True)  # the reference's random counts in every block: the runs of the paper's baseline
        a = np.append(actions, MOVES[0])  # the last action is never used
        model.learn_em(symbols, a, n_iter=c.em_iterations)
        model.pseudocount = c.viterbi_pseudocount
        model.learn_viterbi(symbols, a, n_iter=c.viterbi_iterations)
        self.model = model
        self._plan = []
        return model

    def score(self, symbols: np.ndarray, actions: np.ndarray, rooms: np.ndarray) -> tuple[float, bool]:
        """``(fraction of true transitions >= threshold, structure learned)`` for the current model; keeps the
        room -> clone map it scored with in ``cell_to_clone``."""
        model = self.model
        path = model.decode(symbols, np.append(actions, MOVES[0]))
        cell_to_state = most_frequent_state(rooms, path, self.world.n_rooms)
        self.cell_to_clone = cell_to_state
        believed = believed_transitions(self.scoring_tensor(model), self.config.scoring.threshold)
        truth = self.world.successors
        fraction = float(true_transitions_believed(believed, cell_to_state, truth, self.config.scoring).mean())
        return fraction, structure_learned(believed, cell_to_state, truth, self.config.scoring)

    @staticmethod
    def scoring_tensor(model: CSCG) -> np.ndarray:
        """``B[next, prev, action]`` over the five actions: the model's four moves, then STAY as the identity."""
        B = np.empty((model.n_states, model.n_states, STAY + 1))
        B[:, :, : len(MOVES)] = model.transition_tensor()
        B[:, :, STAY] = np.eye(model.n_states)
        return B

    def act(self, symbols: np.ndarray, actions: np.ndarray) -> int:
        """The next move, given the history so far."""
        if self.config.policy == "navigate" and self.model is not None:
            action = self._navigate(symbols, actions)
            if action is not None:
                return action
        return int(MOVES[self.rng.integers(len(MOVES))])

    def _navigate(self, symbols: np.ndarray, actions: np.ndarray) -> int | None:
        model = self.model
        if symbols.max() >= model.n_observations:  # a new symbol since the last retraining: grow
            model.add_observations(np.full(symbols.max() + 1 - model.n_observations, self.config.clones_per_symbol))
            self._plan = []
        if self._plan:  # the move taken last step; keep the rest only if it arrived where planned
            _, expected = self._plan.pop(0)
            if expected != UNKNOWN_CLONE and model.observation_of(expected) != symbols[-1]:
                self._plan = []
        if not self._plan:
            self._plan = self._make_plan(symbols, actions)
        return self._plan[0][0] if self._plan else None

    def _make_plan(self, symbols: np.ndarray, actions: np.ndarray) -> list[tuple[int, int]]:
        """``[(action, expected clone), ...]``, the first pair being the move to take now; empty if none."""
        model = self.model
        a = np.append(actions, MOVES[0])
        belief = model.filtered_belief(symbols, a)
        path = model.decode(symbols, a)
        used, visits = np.unique(path, return_counts=True)
        tried = model.dense_counts().sum(axis=2).T[used] > 0  # (used clones, moves)
        untried = used[~tried.all(axis=1)]
        if untried.size:
            plan = model.bridge(belief, untried, self.config.bridge_max_steps)
            if plan is not None:
                end = int(plan.states[-1])
                options = np.flatnonzero(~tried[np.searchsorted(used, end)])
                final = int(MOVES[options[self.rng.integers(options.size)]])
                return [*zip(plan.actions.tolist(), plan.states[1:].tolist()), (final, UNKNOWN_CLONE)]
        plan = model.bridge(belief, used[visits == visits.min()], self.config.bridge_max_steps)
        if plan is None or plan.actions.size == 0:
            return []
        return list(zip(plan.actions.tolist(), plan.states[1:].tolist()))


def run_episode(world: World, config: BaselineConfig, seed: int, step_limit: int, start=None, *, env=None,
                on_step: Callable[[int], None] | None = None) -> Episode:
    """One seeded baseline episode in a room-level environment of ``world``; see :class:`Episode`.

    Args:
        world: a world from ``envs``.
        config: the variant.
        seed: seeds the environment's start room and the agent's generator (models, moves).
        step_limit: most moves (the paper's protocol: ``experiments.agents.step_limit``).
        start: the start cell; a random room when None.
        env: the environment, any with the interface of ``envs.room_level`` on ``world`` (``envs.RoomsEnv``,
            ``envs.MiniGridRooms``); a :class:`~envs.RoomsEnv` of ``world`` when None. Only the colour, the
            pose and ``moved`` are read.
        on_step: called as ``on_step(t)`` after step ``t`` (its retraining and scoring, and its move if any).
    """
    rng = np.random.default_rng(seed)
    limit = int(step_limit)
    agent = CSCGBaseline(world, config, rng)
    if env is None:
        env = RoomsEnv(world)
    elif env.unwrapped.world is not world:
        raise ValueError("env must be an environment of world (env.unwrapped.world is another world)")
    observation, info = env.reset(seed=seed, options=None if start is None else {"start": start})
    pose = (0, 0)
    pose_symbols = {pose: 0}
    rooms, colours, symbols, actions, scores, learned = [], [], [], [], [], []
    fraction, is_learned, learned_step = float("nan"), False, None
    for t in range(limit + 1):
        rooms.append(world.index(info["pose"]))
        colours.append(int(observation["colour"]))
        symbols.append(colours[-1] if config.observation == "colour" else pose_symbols[pose])
        x = np.array(symbols)
        a = np.array(actions, dtype=np.int64)
        if t > 0 and t % config.retrain_every == 0:
            agent.retrain(x, a)
            fraction, is_learned = agent.score(x, a, np.array(rooms))
            if is_learned and learned_step is None:
                learned_step = t
        scores.append(fraction)
        learned.append(is_learned)
        if t == limit or (is_learned and config.stop_when_learned):
            if on_step is not None:
                on_step(t)
            break
        action = agent.act(x, a)
        actions.append(action)
        if on_step is not None:
            on_step(t)
        observation, _, _, _, info = env.step(action)
        if info["moved"]:  # proprioception: the agent knows it moved, and by which offset
            d_row, d_col = OFFSETS[action]
            pose = (pose[0] + d_row, pose[1] + d_col)
            pose_symbols.setdefault(pose, len(pose_symbols))
    rooms_array = np.array(rooms)
    return Episode(
        rooms=rooms_array,
        colours=np.array(colours),
        symbols=np.array(symbols),
        actions=np.array(actions, dtype=np.int64),
        transition_score=np.array(scores),
        learned=np.array(learned),
        learned_step=learned_step,
        rooms_discovered_step=first_step_all_visited(rooms_array, world.n_rooms),
        model=agent.model,
        cell_to_clone=agent.cell_to_clone,
    )

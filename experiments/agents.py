"""The agents a run can name, and how one run of each is carried out and recorded.

Agent names (:data:`AGENTS`):

- ``ours``: our pose-state-observation agent with every improvement on (``models.navigation.config.IMPROVED``;
  beyond the paper: ``benchmarks/ablation.py`` measures each switch beside ``PAPER``).
- ``ours_paper``: the paper's agent as its authors' code runs it (``PAPER``); the paper's "ours" rows.
- ``ours_robust``: ``ours`` with the pose a hidden variable, for worlds whose moves slip and senses err
  (``models.navigation.config.ROBUST``; beyond the paper).
- ``cscg``: the CSCG baseline on colours, navigating by its learned graph (the paper's "CSCG Viterbi nav"
  row, with navigation where the authors' code walks at random; see ``experiments.cscg_baseline``).
- ``cscg_random``: the CSCG on colours with a random policy ("CSCG random policy").
- ``cscg_pose_ob``: the CSCG on pose symbols (each visited cell its own symbol), navigating ("CSCG pose ob").
- ``cscg_pose_ob_random``: the same with a random policy ("CSCG pose ob, random").

Options (:class:`AgentOptions`) of the ``ours`` family: ``inference`` (``"fixed-point"`` or ``"mmp"``),
``planner`` (``"policies"``, the paper's 145, ``"tree"``, or ``"viterbi"``, max-product to the frontier or
the goal), ``door_sense``, ``env`` (``"rooms"`` or ``"minigrid"``). The CSCG baselines take ``env`` only
(they never read the doors, and navigate by their own max-product planner). A run's ``label`` (the row of a
summary) is the agent name with its non-default options, and the inference mode always for ours:
``"ours (fixed-point)"``, ``"ours_paper (mmp)"``, ``"cscg"``, ``"cscg (minigrid)"``.

Seeds: run ``seed`` starts in the room ``start_room(world, seed)`` (drawn with its own generator, so every
agent of a sweep starts in the same rooms, and the starts are those of ``benchmarks/agent_sweep.py``); the
agent's own generator and the environment's (its noise, `envs.uncertainty`) are seeded with ``seed`` too.

Options (:class:`AgentOptions`) also carry the world's uncertainty (``slip``, ``colour_noise``,
``door_noise``, ``kidnap_rate``, and ``changes``, doors that close or open at given steps; every agent takes
them): they are part of a run's label and key.

A run gives a :class:`RunOutcome`: its summary (the fields of ``summary.json`` and of a ``runs.jsonl``
record), one JSON-able row per step (``trace.jsonl``), and what the figures of one episode need.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from importlib.metadata import version as package_version
from pathlib import Path

import networkx as nx
import numpy as np

from aifgraph.envs import (NOISE_OPTIONS, RANDOM_SPEC, WORLD_NAMES, MiniGridRooms, RoomsEnv, Uncertainty, World,
                           format_layout, named_world, oracle, parse_layout, random_world_of_spec, room_graph)
from aifgraph.envs.world import Cell
from aifgraph.experiments.episode import run_episode
from aifgraph.experiments.scoring import UNMAPPED
from aifgraph.experiments.cscg_baseline import BaselineConfig, CSCGBaseline
from aifgraph.experiments.cscg_baseline import run_episode as run_cscg_episode
from aifgraph.experiments.sweep import fingerprint_of
from aifgraph.models.navigation.agent import NavigationAgent
from aifgraph.models.navigation.config import IMPROVED, MAP_SWITCHES, PAPER, ROBUST, SWITCHES, NavigationConfig
from aifgraph.models.navigation.model import OFFSETS, STAY
from aifgraph.models.navigation.planning import local_view
from aifgraph.planners import PolicySetPlanner, PrefixTree, corner_policies, policy_neg_efe

OURS_CONFIGS: dict[str, NavigationConfig] = {"ours": IMPROVED, "ours_paper": PAPER, "ours_robust": ROBUST}
"""The configurations of our agent, by agent name."""
CSCG_CONFIGS: dict[str, BaselineConfig] = {
    "cscg": BaselineConfig(observation="colour", policy="navigate"),
    "cscg_random": BaselineConfig(observation="colour", policy="random"),
    "cscg_pose_ob": BaselineConfig(observation="pose", policy="navigate"),
    "cscg_pose_ob_random": BaselineConfig(observation="pose", policy="random"),
}
"""The CSCG baselines, by agent name."""
AGENTS: dict[str, str] = {
    "ours": "our agent, every improvement on (IMPROVED; beyond the paper)",
    "ours_paper": "the paper's agent, rule for rule as its authors' code runs it (PAPER)",
    "ours_robust": "our agent with the pose a hidden variable, for worlds with uncertainty (ROBUST; beyond the paper)",
    "cscg": "CSCG on colours, navigating by its learned graph (paper: 'CSCG Viterbi nav')",
    "cscg_random": "CSCG on colours, random policy (paper: 'CSCG random policy')",
    "cscg_pose_ob": "CSCG on pose symbols, navigating (paper: 'CSCG pose ob')",
    "cscg_pose_ob_random": "CSCG on pose symbols, random policy (paper: 'CSCG pose ob, random')",
}
"""Every agent name and what it is, in the order of the summaries."""

INFERENCE = {"fixed-point": "fpi", "mmp": "mmp"}
"""Inference modes as the CLI names them -> ``NavigationConfig.inference``."""
PLANNERS = ("policies", "tree", "viterbi")
ENVS = ("rooms", "minigrid")
SMALL_WORLD_SHAPE = (3, 3)
STEP_LIMITS = (400, 600)
"""The paper's step limits: for the 3x3 worlds, and for the others."""
CSCG_OPTIONS = ("env", *NOISE_OPTIONS, "changes")
"""The options a CSCG baseline takes (the world's, not the agent's)."""
GOAL_STEP_LIMIT = 200
"""Step limit of a goal-directed run."""


@dataclass(frozen=True)
class AgentOptions:
    """How an agent of the ``ours`` family is run (a CSCG baseline takes ``env`` only).

    Attributes:
        inference: ``"fixed-point"`` or ``"mmp"`` (:data:`INFERENCE`).
        planner: ``"policies"`` (the paper's 145), ``"tree"`` (tree search) or ``"viterbi"`` (max-product).
        door_sense: walls from the door sense (True, the paper) or learnt by bumping.
        env: ``"rooms"`` (:class:`~envs.RoomsEnv`) or ``"minigrid"`` (:class:`~envs.MiniGridRooms`).
    """

    inference: str = "fixed-point"
    planner: str = "policies"
    door_sense: bool = True
    env: str = "rooms"
    slip: float = 0.0
    colour_noise: float = 0.0
    door_noise: float = 0.0
    kidnap_rate: float = 0.0
    changes: tuple = ()

    def __post_init__(self) -> None:
        for name, allowed in (("inference", tuple(INFERENCE)), ("planner", PLANNERS), ("env", ENVS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {', '.join(allowed)}, got {getattr(self, name)!r}")
        if not isinstance(self.door_sense, bool):
            raise TypeError(f"door_sense must be a bool, got {self.door_sense!r}")
        Uncertainty(**self.noise())  # checks the probabilities
        for change in self.changes:
            if (not isinstance(change, tuple) or len(change) != 3 or change[1] not in ("close", "open")
                    or isinstance(change[0], bool) or not isinstance(change[0], int)):
                raise ValueError(f"changes: each change is (step, 'close' or 'open', ((row, col), (row, col))), "
                                 f"got {change!r}")

    def door_changes(self) -> list[dict]:
        """``changes`` as `envs.uncertainty` takes them: ``[{"step": t, "close": wall}, ...]``."""
        return [{"step": step, kind: wall} for step, kind, wall in self.changes]

    def noise(self) -> dict[str, float]:
        """The world's uncertainty options (`envs.uncertainty`), by name."""
        return {name: float(getattr(self, name)) for name in NOISE_OPTIONS}

    def non_default(self) -> tuple[tuple[str, object], ...]:
        """The options that differ from the defaults, as sorted ``(name, value)`` pairs."""
        default = AgentOptions()
        return tuple(sorted((k, v) for k, v in vars(self).items() if getattr(default, k) != v))


def check_agent(agent: str, options: AgentOptions = AgentOptions()) -> None:
    """ValueError unless ``agent`` is a name of :data:`AGENTS` that accepts ``options``."""
    if agent not in AGENTS:
        raise ValueError(f"unknown agent {agent!r}; known agents: {', '.join(AGENTS)}")
    refused = [(k, v) for k, v in options.non_default() if k not in CSCG_OPTIONS]
    if agent in CSCG_CONFIGS and refused:
        given = ", ".join(f"{k}={v}" for k, v in refused)
        raise ValueError(f"agent {agent!r} (a CSCG baseline) takes only {', '.join(CSCG_OPTIONS)}, got {given}; "
                         f"the others apply to {' and '.join(OURS_CONFIGS)}")


def label(agent: str, options: AgentOptions = AgentOptions()) -> str:
    """The row name of a run in the summaries (module docstring)."""
    noise = [f"{name.replace('_', ' ')} {value:g}" for name, value in options.noise().items() if value]
    noise += [f"{kind} {wall[0][0]},{wall[0][1]}-{wall[1][0]},{wall[1][1]} at {step}"
              for step, kind, wall in options.changes]
    if agent in CSCG_CONFIGS:
        parts = ([] if options.env == "rooms" else [options.env]) + noise
        return agent if not parts else f"{agent} ({', '.join(parts)})"
    parts = [options.inference]
    if options.planner != "policies":
        parts.append(f"{options.planner} planner")
    if not options.door_sense:
        parts.append("no door sense")
    if options.env != "rooms":
        parts.append(options.env)
    return f"{agent} ({', '.join(parts + noise)})"


def navigation_config(agent: str, options: AgentOptions = AgentOptions(), **changes) -> NavigationConfig:
    """The :class:`NavigationConfig` of an ``ours`` agent with ``options`` (and ``changes``) applied."""
    return replace(OURS_CONFIGS[agent], inference=INFERENCE[options.inference], planner=options.planner,
                   door_sense=options.door_sense, **changes)


def read_layout(path: str | Path) -> World:
    """The world of a layout file (``envs.parse_layout``'s format), named by the file's stem; a leading UTF-8
    byte-order mark (as some editors write) is skipped.

    Raises:
        OSError: the file cannot be read.
        ValueError: it is not UTF-8 text, or not a valid layout (the message names the file, and the line).
    """
    path = Path(path)
    data = path.read_bytes()
    try:
        text = data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError as error:
        raise ValueError(f"{path} is not UTF-8 text (byte {error.start} is {data[error.start]:#04x}): a layout "
                         "file is rows of colour numbers and '#'") from None
    try:
        return parse_layout(text, name=path.stem)
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None


def load_world(world: str) -> World:
    """A world by name (:data:`envs.WORLD_NAMES`), a random world's spec (``random:ROWSxCOLS:COLOURS:SEED``,
    `envs.generate`) or from a layout file (:func:`read_layout`)."""
    if world in WORLD_NAMES:
        return named_world(world)
    if world.startswith("random:"):
        return random_world_of_spec(world)
    if not Path(world).is_file():
        raise ValueError(f"world must be one of {', '.join(WORLD_NAMES)}, {RANDOM_SPEC} or a layout file, "
                         f"got {world!r}")
    return read_layout(world)


def step_limit(world: World) -> int:
    """The paper's step limit: 400 for the 3x3 worlds, 600 for the others."""
    return STEP_LIMITS[0] if world.shape == SMALL_WORLD_SHAPE else STEP_LIMITS[1]


def start_room(world: World, seed: int) -> Cell:
    """The start room of run ``seed`` (module docstring)."""
    return world.rooms[int(np.random.default_rng(seed).integers(world.n_rooms))]


def make_env(world: World, options: AgentOptions = AgentOptions()):
    """The room-level environment ``options.env`` of ``world``."""
    kind = RoomsEnv if options.env == "rooms" else MiniGridRooms
    return kind(world, door_sense=options.door_sense,
                uncertainty=Uncertainty(**options.noise(), changes=options.door_changes()))


@dataclass(frozen=True)
class PlanSnapshot:
    """What our agent imagined at one step, over the paper's policy set (docs/paper_agent.md section 3).

    Attributes:
        step: the step.
        pose: the agent's pose (its own frame) when it planned.
        policies: ``(P, L)`` actions of each policy.
        neg_efe: ``(P,)`` negative expected free energy of each policy (larger is more desirable).
        imagined: ``(P, L + 1, 2)`` the pose (agent frame) after each step of each policy: the room a move
            leads to or the one it starts from (blocked), whichever the predicted belief puts more mass on
            (the room it leads to on a tie), so that consecutive poses are one move apart or equal;
            ``imagined[:, 0]`` is the current pose.
        action: the action the agent took.
    """

    step: int
    pose: tuple[int, int]
    policies: np.ndarray
    neg_efe: np.ndarray
    imagined: np.ndarray
    action: int


def snapshot_plan(agent: NavigationAgent, step: int) -> PlanSnapshot | None:
    """The :class:`PlanSnapshot` of ``agent`` right after its ``step`` (None while it has no pose).

    With the policy planner it is the plan the agent just scored; with the tree planner, the paper's policy
    set scored on the same local model.
    """
    if agent.pose is None:
        return None
    model, config = agent.model, agent.config
    view, states = local_view(model, agent.belief, config.lookahead, agent.score_terms())
    belief = agent.belief[states] / agent.belief[states].sum()
    if isinstance(agent.planner, PolicySetPlanner):
        policies = agent.planner.policies
        neg_efe = agent.planner.neg_efe(view, belief)
    else:
        policies = corner_policies(config.lookahead)
        neg_efe = policy_neg_efe(view, belief, PrefixTree.from_policies(policies))
    poses, pose_of = np.array(model.poses), model.state_pose[states]
    placed = pose_of < poses.shape[0]  # the blank start state has no pose row yet
    cells = poses[pose_of[placed]]  # (m', 2) the pose of each placed state of the view

    def mass_at(beliefs: np.ndarray, at: np.ndarray) -> np.ndarray:
        return (beliefs[:, placed] * (cells[None] == at[:, None]).all(axis=2)).sum(axis=1)

    beliefs = np.repeat(belief[None, :], policies.shape[0], axis=0)
    here = np.repeat(np.array(agent.pose)[None, :], policies.shape[0], axis=0)
    imagined = [here]
    for t in range(policies.shape[1]):
        beliefs = view.predict_states(beliefs, policies[:, t])
        moved = here + np.array(OFFSETS)[policies[:, t]]
        here = np.where((mass_at(beliefs, moved) >= mass_at(beliefs, here))[:, None], moved, here)
        imagined.append(here)
    return PlanSnapshot(step, tuple(agent.pose), policies, neg_efe, np.stack(imagined, axis=1),
                        int(agent.last_action))


MAP_EDGE_PROBABILITY = 0.05
"""The smallest move probability a :class:`MapSnapshot` keeps as an edge (the map figures draw no weaker one)."""


@dataclass(frozen=True)
class MapSnapshot:
    """Our agent's map right after one step, as the map figures draw it (`experiments.figures.map_graph`).

    Attributes:
        poses: ``(num_states, 2)`` the pose of each state (agent frame, the start at ``(0, 0)``).
        colours: ``(num_states,)`` the colour value each state most probably has (``argmax A_o``).
        colour_probability: ``(num_states,)`` that colour's probability.
        edges: ``(K, 3)`` rows ``(next, prev, probability)``: for each pair of distinct states, the largest
            ``B[next, prev, a]`` over the four moves, where it is at least :data:`MAP_EDGE_PROBABILITY`
            (linear in the states, so a snapshot per step stays small).
    """

    poses: np.ndarray
    colours: np.ndarray
    colour_probability: np.ndarray
    edges: np.ndarray


def snapshot_map(agent: NavigationAgent) -> MapSnapshot:
    """The :class:`MapSnapshot` of ``agent``'s map as it stands."""
    model = agent.model
    nxt, prev, action, probability = model.transition_entries(MAP_EDGE_PROBABILITY)
    keep = (action != STAY) & (nxt != prev)
    nxt, prev, probability = nxt[keep], prev[keep], probability[keep]
    edges = np.empty((0, 3))
    if nxt.size:
        # the largest probability of each (next, prev) pair: sort by pair, then by probability, keep the last
        order = np.lexsort((probability, prev, nxt))
        nxt, prev, probability = nxt[order], prev[order], probability[order]
        last = np.r_[(nxt[1:] != nxt[:-1]) | (prev[1:] != prev[:-1]), True]
        edges = np.stack([nxt[last], prev[last], probability[last]], axis=1).astype(float)
    A_o = model.A_o.table
    return MapSnapshot(np.array(model.poses).reshape(-1, 2)[model.state_pose],
                       np.asarray(model.colours)[A_o.argmax(axis=0)], A_o.max(axis=0), edges)


class _WatchedAgent:
    """An agent whose every step is reported to ``on_step(agent, step, action)`` after it acted; everything
    else is the agent's own."""

    def __init__(self, agent, on_step: Callable[[object, int, int], None]):
        self._agent = agent
        self._on_step = on_step
        self._step = 0

    def step(self, observation) -> int:
        action = self._agent.step(observation)
        self._on_step(self._agent, self._step, action)
        self._step += 1
        return action

    def __getattr__(self, name):
        return getattr(self._agent, name)


@dataclass(frozen=True)
class _ScoringTransitions:
    """``B[next, prev, action]`` behind ``transition_tensor()``."""

    B: np.ndarray

    def transition_tensor(self) -> np.ndarray:
        return self.B


@dataclass(frozen=True)
class CSCGMap:
    """What the transition figure (``experiments.figures.transitions``) reads of a CSCG baseline at the end of
    a run, in the read-outs of our agent: ``model.transition_tensor()`` and ``map_states()``.

    Attributes:
        model: the CSCG's scoring view: ``transition_tensor()`` is ``B[next, prev, action]`` over the five
            actions, STAY the identity (:meth:`CSCGBaseline.scoring_tensor`).
        cells: pose relative to the start -> the clone of that room at the last scoring.
    """

    model: _ScoringTransitions
    cells: dict[tuple[int, int], int]

    def map_states(self) -> dict[tuple[int, int], int]:
        return dict(self.cells)


def cscg_map(world: World, start: Cell, episode) -> CSCGMap | None:
    """The :class:`CSCGMap` of a CSCG episode (``experiments.cscg_baseline.Episode``), None if it never retrained."""
    if episode.model is None or episode.cell_to_clone is None:
        return None
    cells = {(row - start[0], col - start[1]): int(clone)
             for (row, col), clone in zip(world.rooms, episode.cell_to_clone) if clone != UNMAPPED}
    return CSCGMap(_ScoringTransitions(CSCGBaseline.scoring_tensor(episode.model)), cells)


@dataclass
class RunOutcome:
    """One run.

    Attributes:
        summary: JSON-able fields of ``summary.json`` (:func:`run`).
        steps: one JSON-able dict per step (``trace.jsonl``).
        poses: the true ``(row, col)`` at each step.
        agent: our agent at the end of the run (its map), or None for a CSCG baseline.
        start: the true start room (the origin of our agent's frame).
        plans: our agent's :class:`PlanSnapshot` per step, when asked for.
        maps: our agent's :class:`MapSnapshot` after each step (``maps[t]`` after step ``t``), when asked for.
        cscg: a CSCG baseline's learnt transitions and room -> clone map at the end (:class:`CSCGMap`), or
            None (ours, or a CSCG that never retrained).
    """

    summary: dict
    steps: list[dict]
    poses: list[Cell]
    agent: NavigationAgent | None
    start: Cell
    plans: list[PlanSnapshot] = field(default_factory=list)
    cscg: CSCGMap | None = None
    maps: list[MapSnapshot] = field(default_factory=list)


def _finite_or_none(value: float) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def run(world: World, agent: str, *, seed: int, start: Cell | None = None, max_steps: int | None = None,
        options: AgentOptions = AgentOptions(), record_plans: bool = False, record_maps: bool = False,
        on_step: Callable[[int, int], None] | None = None) -> RunOutcome:
    """One exploration episode of ``agent`` in ``world``, scored (docs/paper_agent.md section 5).

    Args:
        world: the world.
        agent: a name of :data:`AGENTS`.
        seed: the run's seed (module docstring).
        start: the start room; :func:`start_room` of the seed when None.
        max_steps: the step limit; :func:`step_limit` when None.
        options: how an ``ours`` agent runs.
        record_plans: keep a :class:`PlanSnapshot` of every step (ours only; costs one more scoring of the
            policies per step).
        record_maps: keep a :class:`MapSnapshot` after every step (ours only).
        on_step: called as ``on_step(step, max_steps)`` after each step.

    The summary has: ``world``, ``agent``, ``label``, ``options``, ``seed``, ``start``, ``max_steps``,
    ``success`` (the structure was learned, the paper's criterion), ``steps_structure``, ``steps_discovery``
    (ints or None), ``clean_map`` (the final map has one state per room and no false edge) and
    ``success_clean`` (``success`` and ``clean_map``), both None for a CSCG baseline (its map is not scored
    room by room), for ours also ``steps_lost``, ``steps_relearned``, ``rooms_mapped_twice`` and
    ``false_edges`` (`experiments.episode`),
    ``oracle`` (fewest moves that visit every room from the start), ``oracle_exact``, ``n_states`` (the
    agent's states at the end: map states, or clones), ``steps_run`` (moves made) and ``cpu_seconds``.
    """
    check_agent(agent, options)
    start = start_room(world, seed) if start is None else world.check_room(start, "start")
    max_steps = step_limit(world) if max_steps is None else max_steps
    began = time.process_time()
    if agent in OURS_CONFIGS:
        outcome = _run_ours(world, agent, seed, start, max_steps, options, record_plans, record_maps, on_step)
    else:
        outcome = _run_cscg(world, agent, seed, start, max_steps, options, on_step)
    best = oracle(world, start)
    outcome.summary = {
        "world": world.name, "agent": agent, "label": label(agent, options), "options": dict(options.non_default()),
        "seed": seed, "start": list(start), "max_steps": max_steps, **outcome.summary,
        "oracle": best.value, "oracle_exact": best.exact, "cpu_seconds": time.process_time() - began,
    }
    return outcome


def _run_ours(world, agent, seed, start, max_steps, options, record_plans, record_maps, on_step) -> RunOutcome:
    navigator = NavigationAgent(navigation_config(agent, options), seed=seed)
    plans: list[PlanSnapshot] = []
    maps: list[MapSnapshot] = []

    def watch(inner, step, _action):
        if record_plans:
            snapshot = snapshot_plan(inner, step)
            if snapshot is not None:
                plans.append(snapshot)
        if record_maps:
            maps.append(snapshot_map(inner))
        if on_step is not None:
            on_step(step, max_steps)

    trace = run_episode(make_env(world, options), _WatchedAgent(navigator, watch), max_steps=max_steps, seed=seed,
                        start=start)
    steps = [
        {"t": t, "pose": list(trace.poses[t]), "colour": trace.colours[t], "action": trace.actions[t],
         "belief_entropy": trace.belief_entropy[t], "map_size": trace.map_size[t],
         "first_action_neg_efe": [_finite_or_none(v) for v in trace.first_action_neg_efe[t]],
         "step_seconds": trace.step_seconds[t]}
        for t in range(len(trace.poses))
    ]
    scores = trace.summary()
    summary = {"success": trace.success, "steps_structure": trace.steps_structure,
               "steps_discovery": trace.steps_discovery, "n_states": trace.map_size[-1],
               "steps_run": len(trace.poses) - 1,
               **{name: scores.get(name) for name in ("clean_map", "success_clean", "steps_lost", "steps_relearned",
                                                      "rooms_mapped_twice", "false_edges")}}
    return RunOutcome(summary, steps, list(trace.poses), navigator, start, plans, maps=maps)


def _run_cscg(world, agent, seed, start, max_steps, options, on_step) -> RunOutcome:
    config = CSCG_CONFIGS[agent]
    report = None if on_step is None else (lambda t: on_step(t, max_steps))
    episode = run_cscg_episode(world, config, seed, step_limit=max_steps, start=start,
                               env=make_env(world, options), on_step=report)
    poses = [world.rooms[int(i)] for i in episode.rooms]
    steps = [
        {"t": t, "pose": list(poses[t]), "colour": int(episode.colours[t]), "symbol": int(episode.symbols[t]),
         "action": int(episode.actions[t]) if t < episode.actions.size else None,
         "transition_score": _finite_or_none(episode.transition_score[t]), "learned": bool(episode.learned[t])}
        for t in range(len(poses))
    ]
    summary = {"success": episode.learned_step is not None, "steps_structure": episode.learned_step,
               "steps_discovery": episode.rooms_discovered_step,
               "n_states": config.clones_per_symbol * (int(episode.symbols.max()) + 1),
               "steps_run": int(episode.actions.size), "clean_map": None, "success_clean": None}
    return RunOutcome(summary, steps, poses, None, start, cscg=cscg_map(world, start, episode))


def goal_distance(world: World, start: Cell, colour: int) -> int | None:
    """Fewest moves from ``start`` to a room of ``colour`` (None when the world has none)."""
    graph = room_graph(world)
    lengths = nx.single_source_shortest_path_length(graph, world.check_room(start, "start"))
    reached = [d for cell, d in lengths.items() if world.colour(cell) == colour]
    return min(reached) if reached else None


def run_goal(world: World, colour: int, *, seed: int, start: Cell | None = None,
             max_steps: int = GOAL_STEP_LIMIT, options: AgentOptions = AgentOptions(),
             map_model=None, on_step: Callable[[int, int], None] | None = None,
             agent: str = "ours_paper", paper_rules: Sequence[str] = (),
             improved_rules: Sequence[str] = ()) -> RunOutcome:
    """Goal-directed navigation of one of our agents (``agent``, a name of :data:`OURS_CONFIGS`; by default
    the paper's, ``"ours_paper"``), in goal mode (with a map's own
    ``MAP_SWITCHES`` when it starts from one: utility on the goal colour,
    information gain off; or, with ``options.planner="viterbi"``, max-product paths to the goal-coloured
    states) to a room of ``colour``, from scratch or from ``map_model`` (a learnt map, on which
    the agent starts lost and re-localises from what it sees). ``paper_rules`` / ``improved_rules``: switches
    of :data:`~models.navigation.config.SWITCHES` set to their ``PAPER`` / ``IMPROVED`` value in the agent's
    configuration (to measure one switch's part; they are named in the label).

    The summary has ``world``, ``agent``, ``label``, ``goal``, ``seed``, ``start``, ``max_steps``,
    ``from_map``, ``success`` (it settled: it chose STAY in a room of the goal colour, which ends the run),
    ``steps_run``, ``steps_lost`` (the steps before the agent first knew where it was: the first step whose
    ``status`` is not ``"lost"``; 0 from scratch), ``n_states``, ``shortest`` (fewest moves from the start
    to a goal room) and ``cpu_seconds``.
    """
    if colour not in set(world.colours[world.colours >= 0].tolist()):
        raise ValueError(f"no room of colour {colour} in world {world.name or 'from the layout'}")
    config = goal_config(agent, colour, options, map_model, paper_rules, improved_rules)
    start = start_room(world, seed) if start is None else world.check_room(start, "start")
    navigator = NavigationAgent(config, seed=seed, model=map_model)
    began = time.process_time()
    watched = navigator if on_step is None else _WatchedAgent(navigator, lambda _a, t, _x: on_step(t, max_steps))
    trace = run_episode(make_env(world, options), watched, max_steps=max_steps, seed=seed, start=start,
                        score_structure=False)
    steps = [{"t": t, "pose": list(trace.poses[t]), "colour": trace.colours[t], "action": trace.actions[t],
              "map_size": trace.map_size[t]} for t in range(len(trace.poses))]
    rules = "".join([f", paper's {name}" for name in paper_rules] + [f", with {name}" for name in improved_rules])
    summary = {"world": world.name, "agent": agent, "label": f"{label(agent, options)}{rules}, goal",
               "goal": colour, "seed": seed, "start": list(start), "max_steps": max_steps,
               "from_map": map_model is not None, "success": bool(navigator.done),
               "steps_run": len(trace.poses) - 1, "steps_lost": steps_lost(trace.status),
               "n_states": trace.map_size[-1],
               "shortest": goal_distance(world, start, colour), "cpu_seconds": time.process_time() - began}
    return RunOutcome(summary, steps, list(trace.poses), navigator, start)


def goal_config(agent: str, colour: int, options: AgentOptions = AgentOptions(), map_model=None,
                paper_rules: Sequence[str] = (), improved_rules: Sequence[str] = ()) -> NavigationConfig:
    """The configuration of :func:`run_goal`'s agent (its arguments); ValueError naming the problem, also
    when ``agent`` cannot read ``map_model`` (e.g. ``ours_robust`` needs a map made with ``certain_pose``)."""
    if agent not in OURS_CONFIGS:
        raise ValueError(f"agent must be one of {', '.join(OURS_CONFIGS)}, got {agent!r}")
    for argument, names in (("paper_rules", paper_rules), ("improved_rules", improved_rules)):
        if isinstance(names, str) or any(name not in SWITCHES for name in names):
            raise ValueError(f"{argument} must be a sequence of names of SWITCHES ({', '.join(SWITCHES)}), "
                             f"got {names!r}")
    if isinstance(colour, bool) or not isinstance(colour, int) or colour < 0:
        raise ValueError(f"colour must be an int >= 0, got {colour!r}")
    config = navigation_config(agent, options, goal_colour=colour,
                               **{name: getattr(PAPER, name) for name in paper_rules},
                               **{name: getattr(IMPROVED, name) for name in improved_rules})
    if map_model is None:
        return config
    read_with = {name: getattr(map_model.config, name) for name in MAP_SWITCHES}  # a map's own rules
    try:
        return replace(config, **read_with)
    except ValueError as error:
        made = ", ".join(f"{name}={value}" for name, value in read_with.items())
        raise ValueError(f"agent {agent!r} cannot use a map made with {made}: {error}") from None


def steps_lost(status: list[str | None]) -> int:
    """The steps an agent took to re-localise: the index of the first step whose ``status`` (as
    `experiments.episode.EpisodeTrace` records it, after the agent took in that step's observation) is not
    ``"lost"``, so the actions it took while lost; every action, ``len(status) - 1``, when it never was."""
    return next((t for t, value in enumerate(status) if value != "lost"), len(status) - 1)


RUN_FIELDS = ("world", "agent", "label", "options", "seed", "start", "max_steps", "success", "steps_structure",
              "steps_discovery", "clean_map", "success_clean", "n_states", "steps_run", "oracle", "oracle_exact",
              "cpu_seconds")
"""The fields of every run's summary (:func:`run`), so of every ``runs.jsonl`` record."""


def run_spec(spec) -> dict:
    """The summary of one :class:`~experiments.sweep.RunSpec` (a sweep's run function; picklable)."""
    options = AgentOptions(**dict(spec.options))
    return run(load_world(spec.world), spec.agent, seed=spec.seed, max_steps=spec.max_steps,
               options=options).summary


SOURCE_PACKAGES = ("aifgraph.envs", "aifgraph.experiments", "aifgraph.factorgraph", "aifgraph.models",
                   "aifgraph.planners")
"""The packages whose Python sources :func:`source_hash` covers: every module of the package lies in one of their
folders (``aifgraph`` itself only maps them, pyproject.toml)."""


def hash_sources(folders: dict[str, Path]) -> str:
    """A short hash of every ``.py`` file under each folder (by package name, path inside it and content)."""
    digest = hashlib.sha256()
    for name, folder in sorted(folders.items()):
        for path in sorted(Path(folder).rglob("*.py")):
            digest.update(f"{name}/{path.relative_to(folder).as_posix()}\0".encode())
            digest.update(path.read_bytes())
            digest.update(b"\0")
    return digest.hexdigest()[:16]


@functools.cache
def source_hash() -> str:
    """:func:`hash_sources` of the installed package's folders (:data:`SOURCE_PACKAGES`), once per process: in a
    development checkout the code changes without the version, and a run made by other code is another run."""
    folders = {}
    for name in SOURCE_PACKAGES:
        spec = importlib.util.find_spec(name)
        for i, folder in enumerate(spec.submodule_search_locations or ()):
            folders[f"{name}#{i}"] = Path(folder)
    return hash_sources(folders)


def fingerprint(spec) -> str:
    """A hash of everything that determines the run of a :class:`~experiments.sweep.RunSpec` (a sweep's
    fingerprint function): the spec (agent, seed, step limit, options and so the noise), the agent's full
    configuration, the world's content (its rooms, colours and walls, not its file's comments), the
    package's version and its source code (:func:`source_hash`)."""
    options = AgentOptions(**dict(spec.options))
    config = (asdict(navigation_config(spec.agent, options)) if spec.agent in OURS_CONFIGS
              else asdict(CSCG_CONFIGS[spec.agent]))
    return fingerprint_of({"spec": spec.to_json(), "config": config, "noise": options.noise(),
                           "world": format_layout(load_world(spec.world)), "version": package_version("aifgraph"),
                           "source": source_hash()})

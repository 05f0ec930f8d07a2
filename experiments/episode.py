"""Run one episode of an agent in a room-level environment, record its trace, and score it.

Any environment with the interface of `envs.room_level` (``RoomsEnv``, ``MiniGridRooms``) and any agent
with ``step(observation) -> action`` work. The observation handed to the agent is the environment's, plus
``"moved"`` from ``info`` (proprioception). Scoring is `experiments.scoring`'s (docs/paper_agent.md section 5):
steps count actions, step ``t`` being the moment after the ``t``-th action, once the agent has taken in
the observation of step ``t``. Two criteria stand side by side: ``success`` is the paper's (the structure
learned, what reproduces its numbers; the run stops when it holds), and ``success_clean`` adds that the final
map is clean, one state per room and no false edge, so that a map that learned the structure with rooms mapped
twice does not pass it.

The agent is read, for the trace and the score, through: ``last_plan`` (its ``first_action_neg_efe``),
``belief_entropy()``, ``model.num_states``, ``map_states()`` (pose in its own frame, the start at
``(0, 0)``, -> state), ``model`` (``B[next, prev, action]`` as `experiments.scoring.believed_transitions` reads
it: the navigation model's ``transition_entries``, or a dense ``transition_tensor()``) and, when it has one,
``status`` (e.g. the navigation agent's tracking / lost / relocalised). Scoring costs time and memory linear
in the rooms and the agent's states.

The environment may kidnap the agent (``envs.room_level``'s ``kidnap`` option, or ``kidnap_rate``) or make
it slip (`envs.uncertainty`): the trace's poses are the true ones, so a kidnapping shows as a jump; the agent
is told nothing of it. When the doors change, the structure is scored against the world as it stands.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from aifgraph.experiments.scoring import UNMAPPED, clean_map, map_errors, structure_learned


@dataclass
class EpisodeTrace:
    """One episode, step by step (index ``t`` = step ``t``; ``actions[t]`` is taken at step ``t``).

    Attributes:
        poses: true ``(row, col)`` at each step.
        colours: colour observed at each step.
        actions: action chosen at each step.
        belief_entropy: ``H[q(s)]`` (nats) after inference at each step.
        map_size: the agent's number of states at each step.
        first_action_neg_efe: ``(5,)`` per step, the best ``neg_efe`` of the policies starting with each
            action (nan where none).
        step_seconds: CPU time (``time.process_time``) of ``agent.step`` at each step.
        status: the agent's ``status`` after each step, or None for an agent without one.
        states: the agent's most probable state after each step (for an agent with a ``belief``), else None.
        steps_discovery: first step at which every room had been visited, or None.
        steps_structure: first step at which every room had been visited and the structure was learned
            (the paper's criterion, `experiments.scoring.structure_learned`), or None.
        steps_relearned: in a world whose doors change, the steps from the last change until the structure
            of the changed world is learned, or None.
        map_errors: `experiments.scoring.map_errors` of the final map (with ``states``), else None.
        clean_map: whether the final map has one state per room and no false edge
            (`experiments.scoring.clean_map` of ``map_errors``), or None where ``map_errors`` is.
    """

    poses: list[tuple[int, int]] = field(default_factory=list)
    colours: list[int] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    belief_entropy: list[float] = field(default_factory=list)
    map_size: list[int] = field(default_factory=list)
    first_action_neg_efe: list[list[float]] = field(default_factory=list)
    step_seconds: list[float] = field(default_factory=list)
    status: list[str | None] = field(default_factory=list)
    states: list[int] | None = field(default_factory=list)
    steps_discovery: int | None = None
    steps_structure: int | None = None
    steps_relearned: int | None = None
    map_errors: dict | None = None
    clean_map: bool | None = None

    @property
    def success(self) -> bool:
        """The structure was learned, by the paper's criterion (``steps_structure`` is a step)."""
        return self.steps_structure is not None

    @property
    def success_clean(self) -> bool | None:
        """The structure was learned by the paper's criterion and the final map is clean; None where the map
        was not scored."""
        return None if self.clean_map is None else self.success and self.clean_map

    def summary(self) -> dict:
        """JSON-able scores of the episode (the fields of a sweep record)."""
        return {
            "success": self.success,
            "steps_structure": self.steps_structure,
            "steps_discovery": self.steps_discovery,
            "steps": len(self.actions),
            "final_map_size": self.map_size[-1] if self.map_size else 0,
            "median_step_ms": float(np.median(self.step_seconds) * 1e3) if self.step_seconds else None,
            "steps_lost": sum(status == "lost" for status in self.status),
            "steps_relearned": self.steps_relearned,
            "clean_map": self.clean_map,
            "success_clean": self.success_clean,
            **(self.map_errors or {}),
        }


def cell_to_state(agent, world, start) -> np.ndarray:
    """``(n_rooms,)`` the agent's state for each room (row-major), through its poses; -1 where none."""
    mapping = np.full(world.n_rooms, UNMAPPED, dtype=np.int64)
    for (row, col), state in agent.map_states().items():
        cell = (row + start[0], col + start[1])
        if world.is_room(cell):
            mapping[world.index(cell)] = state
    return mapping


def run_episode(env, agent, *, max_steps: int, seed: int | None = None, start=None,
                stop_when_learned: bool = True, score_structure: bool = True) -> EpisodeTrace:
    """Run ``agent`` in ``env`` for at most ``max_steps`` actions.

    Args:
        env: a room-level environment (``env.unwrapped.world`` is its world).
        agent: ``step(observation) -> action`` and the read-outs of the module docstring.
        max_steps: the step limit.
        seed: passed to ``env.reset`` (it draws the start when ``start`` is None).
        start: the start room ``(row, col)``, or None.
        stop_when_learned: stop at the step the structure is learned (or, for an agent with ``done``, when
            it is done).
        score_structure: check the structure (each step after discovery, until it is learned).
    """
    if isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 0:
        raise ValueError(f"max_steps must be an int >= 0, got {max_steps!r}")
    observation, info = env.reset(seed=seed, options=None if start is None else {"start": tuple(start)})
    world = env.unwrapped.world
    last_change = max(getattr(env.unwrapped, "change_steps", ()), default=0)
    origin = tuple(info["pose"])
    trace = EpisodeTrace()
    cells = []
    seen = np.zeros(world.n_rooms, dtype=bool)
    for t in range(max_steps + 1):
        trace.poses.append(tuple(int(v) for v in info["pose"]))
        trace.colours.append(int(observation["colour"]))
        cells.append(world.index(trace.poses[-1]))
        seen[cells[-1]] = True
        began = time.process_time()
        action = agent.step({**observation, "moved": bool(info["moved"])})
        trace.step_seconds.append(time.process_time() - began)
        trace.actions.append(int(action))
        trace.belief_entropy.append(agent.belief_entropy())
        trace.map_size.append(agent.model.num_states)
        trace.status.append(getattr(agent, "status", None))
        belief = getattr(agent, "belief", None)
        if belief is None:
            trace.states = None
        elif trace.states is not None:
            trace.states.append(int(np.argmax(belief)))
        plan = agent.last_plan
        trace.first_action_neg_efe.append([float(v) for v in plan.first_action_neg_efe])
        if trace.steps_discovery is None and seen.all():
            trace.steps_discovery = t
        world = env.unwrapped.world  # the doors may have changed (envs.uncertainty changes)
        relearning = last_change and t >= last_change and trace.steps_relearned is None
        if score_structure and trace.steps_discovery is not None and (trace.steps_structure is None or relearning):
            learned = structure_learned(agent.model, cell_to_state(agent, world, origin), world.successors)
            if learned and trace.steps_structure is None:
                trace.steps_structure = t
            if learned and relearning:
                trace.steps_relearned = t - last_change
        done = trace.steps_structure is not None and (not last_change or trace.steps_relearned is not None)
        if stop_when_learned and (done or getattr(agent, "done", False)):
            break
        if t == max_steps:
            break
        observation, _, _, _, info = env.step(action)
    if trace.states is not None and getattr(agent, "believed_states", None) is not None:
        trace.states = list(agent.believed_states)  # as the agent believes them now (revised past steps)
    if score_structure and trace.states:
        trace.map_errors = map_errors(agent.model, cells, trace.states, world.successors)
        trace.clean_map = clean_map(trace.map_errors, world.n_rooms)
    return trace

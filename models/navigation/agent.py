"""The paper's agent: each step infer the state, learn, grow the map by imagination, plan, act.

``agent.step(observation) -> action``. An observation is a mapping with

- ``"colour"``: the room's colour (int);
- ``"doors"``: ``(4,)`` 0/1 (or bools), whether LEFT, RIGHT, UP, DOWN go through a door (the door sense,
  as `envs.room_level` gives it); not needed when ``config.door_sense`` is False;
- ``"moved"`` (optional): whether the last action moved the agent (proprioception, the env's
  ``info["moved"]``). Without it the agent assumes a move moved it (with the door sense it only takes
  open moves).

One step, after the first. Without ``config.kidnap_detection`` (``PAPER``, the authors' order,
``docs/paper_agent.md`` section 2): the pose is reset to the believed state's pose when the last belief was
confident, moved by dead reckoning, and the step is always learnt from (:meth:`NavigationAgent._learn_step`:
the posterior, the experienced move, the posterior again, colour and pose, walls and imagination). With it
(``IMPROVED``):

1. dead reckoning: the pose moves by the last action if the agent moved. With ``config.pose_tracking``
   (``ROBUST``) the pose is instead the most probable pose of a window of recent steps given what they saw
   (`models.navigation.pose_tracking`, moves may slip); when that revises an earlier step, the model is set
   back to before it and the steps since are learnt again (:meth:`NavigationAgent._step_on_window`);
2. where am I (`models.navigation.localisation`): the posterior over states from the colour and door
   evidence and a prior that is the dead-reckoned prediction at the pose, mixed with a small
   displacement prior over the visited states (without a pose: the prediction by ``B`` alone);
3. confidence: the margin between the two largest entries of that posterior. The step's ``status``:

   - ``"tracking"``: confident, on the state at the dead-reckoned pose: the paper's step, as above;
   - ``"lost"``: not confident (the observations stopped matching, e.g. after a kidnapping): no pose,
     nothing learnt, no growth; the next steps re-localise from colour, doors and the learnt ``B``;
   - ``"relocalised"``: confident on a state away from the dead-reckoned pose, or confident again after
     being lost: the pose is set from the belief (the pose of the state it believes in), nothing is learnt
     at this step, tracking resumes at the next. With ``config.displacement_filter`` (``IMPROVED``) a
     re-localisation, or the filter's own finding (`models.navigation.displacement`: the hypothesis of
     having been carried, kept over the steps), also undoes what was learnt since the first step by which
     the displacement may have happened (:meth:`NavigationAgent._undo_displacement`);

4. (both) planning on the model restricted to what the plan can reach, among the allowed actions (open moves
   and STAY; every action in bump mode). Without a pose the agent plans by information gain alone, the
   colour's (it does not observe its pose), to re-localise.

   With ``config.planner == "viterbi"`` the step is planned by max-product instead
   (`planners.viterbi`): the shortest most probable path on the transitions learnt or imagined (no prior
   mass, `models.navigation.planning.graph_view`) from the most probable state (the start of a max-product
   path; planning from the whole belief would count a small tail of belief on a target as being there) to
   the targets, taking its first move, or STAY when the agent is already at a target or none is reachable.
   The targets: in goal mode, the states whose most probable colour under ``A_o`` is the goal colour
   (strictly: the uniform colour columns of unvisited states are no one's); in exploration, or in goal mode
   while no such state is known, the frontier, the unvisited (imagined) states. A move leads on that graph
   only to its most probable successors, so without the door sense a wall learnt by bumping (its
   self-loop) outweighs the room imagined behind it, and the frontier is sought by another way.

   In goal mode with ``config.settle_on_goal`` (``IMPROVED``), a step that sees the goal colour is STAY,
   whatever the planner, lost or not (the paper's planner would not choose it where goal rooms adjoin; see
   that field); with ``config.goal_search`` (``IMPROVED``), while the map knows no room of the goal colour,
   the policy planner's step is ``seek_frontier``'s, the nearest unvisited room.

The agent can start from a learnt map (``model=``, e.g. `models.navigation.persistence.load_map`), at a
given pose of it or lost (re-localising from its first observations).
"""

from __future__ import annotations

import copy
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from aifgraph.models.pomdp.inference import fixed_point_iteration, marginal_message_passing, sequential_message_passing
from aifgraph.planners.frontier import FrontierPlanner
from aifgraph.planners import PolicySetPlanner, RandomPlanner, TreeSearchPlanner, ViterbiPlanner, corner_policies
from aifgraph.planners.protocol import Path, Plan

from .config import MAP_SWITCHES, NavigationConfig
from .displacement import DisplacementFilter
from .localisation import (LOG, belief_margin, confidently_at_pose, displacement_prior, evidence, lost_prior,
                           one_state_posterior, posterior, tracking_prior)
from .model import MOVES, NUM_ACTIONS, STAY, Pose, PoseStateModel, moved, one_hot
from .pose_tracking import NoiseBeliefs, PoseRecord, PoseTracker, WindowStep, effective_action
from .planning import FrontierView, ScoreTerms, capped_belief, graph_view, local_view, reachable_states


def make_planner(config: NavigationConfig):
    """The planner named by ``config.planner``, with the config's precisions and depth."""
    if config.planner == "policies":
        return PolicySetPlanner(corner_policies(config.lookahead), gamma=config.gamma, alpha=config.alpha)
    if config.planner == "tree":
        return TreeSearchPlanner(depth=config.lookahead, node_budget=config.tree_node_budget,
                                 prune_margin=config.tree_prune_margin, gamma=config.gamma, alpha=config.alpha)
    if config.planner == "viterbi":
        return ViterbiPlanner(max_steps=config.viterbi_max_steps)
    return RandomPlanner()


@dataclass
class _WindowEntry:
    """A step of the pose-tracking window: what happened, the pose it was learnt at (None before it is
    learnt), and the agent as it stood before the step."""

    step: WindowStep
    pose: tuple[int, int] | None
    snapshot: dict
    index: int


@dataclass(frozen=True)
class _Checkpoint:
    """The agent as it stood before step ``index`` (``config.displacement_filter``: a displacement found
    later is undone back to a checkpoint, then the steps up to its onset are replayed)."""

    index: int
    snapshot: dict


@dataclass(frozen=True)
class _Step:
    """What MMP needs of a past tracked step: its outcomes and the action that led to it (None at the
    window's first step when nothing led to it: the start, or a re-localisation)."""

    colour: int
    pose: tuple[int, int]
    action: int | None


TRACKING, LOST, RELOCALISED = "tracking", "lost", "relocalised"
"""The values of ``NavigationAgent.status`` (see the module docstring)."""

CHECKPOINT_EVERY = 64
"""With ``displacement_filter``: the fewest steps between two snapshots the agent can be set back to."""
CHECKPOINTS = 3
"""With ``displacement_filter``: the snapshots kept (the onset of a displacement is undone back to one)."""


class NavigationAgent:
    """The pose-state-observation agent (docs/paper_agent.md sections 2 and 6) with an EFE planner.

    Args:
        config: hyper-parameters; the default is the paper's agent.
        seed: an int or a ``numpy.random.Generator`` for action sampling; no global RNG is used.
        model: a map to start from, or None to start with an empty one. The agent uses it (and learns
            on it) with its own ``config``.
        pose: with ``model``, the pose (the map's frame) of the room the agent starts in, or None: it then
            starts lost and re-localises from its observations.

    Attributes (after the first step):
        model: the :class:`~models.navigation.model.PoseStateModel`.
        belief: ``(num_states,)`` posterior over states at the current step.
        pose: the agent's pose in its own frame (None while lost).
        status: ``"tracking"``, ``"lost"`` or ``"relocalised"`` (module docstring).
        margin: the margin between the two largest entries of the step's posterior.
        confident: ``margin >= config.confidence_margin``.
        last_plan: the planner's :class:`~planners.protocol.Plan` of the last step (with the Viterbi
            planner, its ``path`` in the model's state indices).
        done: goal mode only: the agent chose STAY in a room of the goal colour.
        policy_free_energy: with the authors' per-policy MMP (``inference="mmp"`` without
            ``mmp_shared_window``), ``(P,)`` each policy's free energy at the last step (the order of
            ``corner_policies(config.lookahead)``); else None.
        believed_states: the most probable state at every step so far, as the agent now believes it (with
            ``pose_tracking`` the window's past steps are revised with their poses).
        pose_belief: with ``pose_tracking``, ``{pose: probability}`` at the current step (the window's
            marginal, `models.navigation.pose_tracking`); else None.
        revisions: with ``pose_tracking``, how many times an earlier step's pose was revised (and the model
            set back and relearnt).
        displacements: with ``displacement_filter``, the displacements found (each undone back to its onset,
            :meth:`NavigationAgent._undo_displacement`), as ``(step found, onset, offset)``.
    """

    def __init__(self, config: NavigationConfig = NavigationConfig(), seed=None, *,
                 model: PoseStateModel | None = None, pose: tuple[int, int] | None = None):
        if not isinstance(config, NavigationConfig):
            raise TypeError(f"config must be a NavigationConfig, got {type(config).__name__}")
        self.config = config
        self.rng = np.random.default_rng(seed)
        self.planner = make_planner(config)
        self.model: PoseStateModel | None = None
        self.belief: np.ndarray | None = None
        self.pose: tuple[int, int] | None = (0, 0)
        self.status = TRACKING
        self.margin = 1.0
        self.confident = True
        self.last_action: int | None = None
        self.last_plan: Plan | None = None
        self.done = False
        self._history: deque[_Step] = deque(maxlen=config.mmp_window)
        self._window_prior: deque[np.ndarray] = deque(maxlen=config.mmp_window)
        # per-policy MMP (inference="mmp" without mmp_shared_window, the authors'): the policies it is solved
        # for, the window's first prior, the last saved solution (P, T, n) and its free energies (P,)
        self._per_policy = config.inference == "mmp" and not config.mmp_shared_window
        self._mmp_policies = corner_policies(config.lookahead)
        self._latest_belief: np.ndarray | None = None
        self._policy_beliefs: np.ndarray | None = None
        self.policy_free_energy: np.ndarray | None = None
        self._plans = 0
        # pose tracking (config.pose_tracking): the window of steps, the anchor before it, what the steps
        # before it saw, the assumed noise
        self._window: deque[_WindowEntry] = deque()
        self._record = PoseRecord()
        self._tracker: PoseTracker | None = None
        self._noise = NoiseBeliefs(slip=config.slip, colour_noise=config.colour_noise,
                                   door_noise=config.door_noise, max_slips=config.max_slips)
        self.pose_belief: dict | None = None
        self.revisions = 0
        self.believed_states: list[int] = []
        # displacement filter (config.displacement_filter): the filter, snapshots to undo to, the steps since
        # the oldest snapshot
        self._filter: DisplacementFilter | None = None
        if config.displacement_filter:
            self._filter = DisplacementFilter(config.displacement_filter_weight, config.displacement_filter_recent,
                                              config.colour_noise, config.door_noise)
        self._checkpoints: deque[_Checkpoint] = deque(maxlen=CHECKPOINTS)
        self._replay: deque[tuple[int, WindowStep]] = deque()
        self._reckoned: tuple[int, int] = (0, 0) if pose is None else tuple(int(v) for v in pose)
        self.displacements: list[tuple[int, int, tuple[int, int]]] = []
        if model is not None:
            self._start_from(model, pose)
        elif pose is not None:
            raise ValueError("pose is only given with a model (an empty map starts at (0, 0))")

    def _start_from(self, model: PoseStateModel, pose) -> None:
        """Start on a given map: at ``pose`` (its state certain) or lost (the displacement prior)."""
        if not isinstance(model, PoseStateModel):
            raise TypeError(f"model must be a PoseStateModel, got {type(model).__name__}")
        differ = [name for name in MAP_SWITCHES if getattr(model.config, name) != getattr(self.config, name)]
        if differ:
            made = ", ".join(f"{name}={getattr(model.config, name)}" for name in differ)
            raise ValueError(f"the map was made with {made}, which decide how its tables are held; "
                             f"run it with the same values")
        model.config = self.config
        self.model = model
        self.last_action = STAY
        if pose is None:
            self.pose = None
            self.belief = displacement_prior(model)
            return
        pose = tuple(int(v) for v in pose)
        state = model.state_at(pose)
        if state is None:
            raise ValueError(f"pose {pose} has no state in the model (its poses: {model.poses[:8]}...)")
        self.pose = pose
        self.belief = one_hot(state, model.num_states)
        if self._filter is not None:  # the map's visited rooms, as known before any step
            visited = np.flatnonzero(model.visited)
            colours = model.colour_table()[:, visited].argmax(axis=0)
            doors = model.blocked_probabilities(visited) < 0.5 if self.config.door_sense else [None] * visited.size
            for known, colour, open_doors in zip(visited, colours, doors):
                self._filter.record(model.poses[int(model.state_pose[known])], model.colours[int(colour)],
                                    open_doors, -1)
        if self.config.pose_tracking:
            self._tracker = PoseTracker(pose, None, self._noise, self._record, self.config.pose_window)

    # --- the step ----------------------------------------------------------------------------------------

    def step(self, observation, move_costs=None) -> int:
        """Take in one observation (see the module docstring) and return the next action.

        ``move_costs``: ``(4,)`` floats >= 0 (``inf`` allowed), the cost of each of ``LEFT, RIGHT, UP, DOWN``
        from here as a level below reckons it (a hierarchical agent's motion level: primitive steps to each
        exit), or None. The frontier rule (``config.seek_frontier``) chooses, among the nearest unvisited
        states it prefers, one reached by a first move of least cost; no other planner reads it.
        """
        colour, open_moves, moved_flag = self._parse(observation)
        costs = None
        if move_costs is not None:
            given = np.asarray(move_costs, dtype=float)
            if given.shape != (len(MOVES),) or np.isnan(given).any() or (given < 0).any():
                raise ValueError(f"move_costs must be (4,) floats >= 0 for LEFT, RIGHT, UP, DOWN (inf allowed, "
                                 f"no NaN), got {move_costs!r}")
            costs = np.zeros(NUM_ACTIONS)
            costs[list(MOVES)] = given
        if self.model is None:
            self._begin(colour, open_moves)
            if self._filter is not None:
                self._filter.record(self.pose, colour, open_moves, 0)
            return self._act(colour, open_moves, costs)
        config = self.config
        action = self.last_action
        if not config.kidnap_detection:
            did_move = action != STAY and (moved_flag if moved_flag is not None else True)
            self._step_as_authors(self._padded(self.belief), colour, open_moves, action, did_move)
            return self._act(colour, open_moves, costs)
        step = self._window_step(action, moved_flag, colour, open_moves)
        if config.pose_tracking and self.pose is not None:
            self._step_on_window(step)
            return self._act(colour, open_moves, costs)
        index = len(self.believed_states)
        if self._filter is not None:
            self._keep_checkpoint(index, step)
            if self._watch_before(index, step):
                return self._act(colour, open_moves, costs)
        self._dead_reckoned_step(step)
        if self._filter is not None:
            self._watch_after(index, step)
        if config.pose_tracking and self.pose is not None:  # re-localised after being lost
            self._restart_window(step)
        return self._act(colour, open_moves, costs)

    def _localise(self, previous: np.ndarray, colour: int, open_moves, action: int, did_move: bool) -> None:
        """Steps 2-3 of the module docstring at ``self.pose`` (reached by ``action``): where am I, then
        track, re-localise or get lost."""
        model, config = self.model, self.config
        if self.pose is not None and model.pose_index(self.pose) is None and len(model.poses) < model.pose.num_states:
            model.index_pose(self.pose)  # the first room entered takes the blank start state's pose row
        if self.pose is not None and confidently_at_pose(model, previous, colour, open_moves, action, self.pose,
                                                         config):
            self._track(previous, colour, open_moves, action, did_move)  # the dense posterior would say so
            return
        likelihood = evidence(model, colour, open_moves, config)
        if self.pose is not None:
            prior = tracking_prior(model, previous, action, self.pose, config)
        else:
            prior = lost_prior(model, previous, action, did_move, config)
        belief = posterior(likelihood, prior, config)
        self.margin = belief_margin(belief)
        self.confident = self.margin >= config.confidence_margin
        state = int(np.argmax(belief))
        at_pose = self.pose is not None and model.state_pose[state] == model.pose_index(self.pose)
        if self.confident and at_pose:
            self._track(previous, colour, open_moves, action, did_move)
        elif self.confident:
            self._relocalise(state, colour)
        else:
            self._lose(belief)

    # --- a displacement carried over the steps (config.displacement_filter) ------------------------------

    def _keep_checkpoint(self, index: int, step: WindowStep) -> None:
        """Before step ``index``: a snapshot every ``max(CHECKPOINT_EVERY, num_states // 32)`` tracked steps
        (so that their cost per step does not grow with the map), the last :data:`CHECKPOINTS` kept, and
        the steps since the oldest."""
        every = max(CHECKPOINT_EVERY, self.model.num_states // 32)
        if self.pose is not None and (not self._checkpoints or index - self._checkpoints[-1].index >= every):
            self._checkpoints.append(_Checkpoint(index, self._snapshot()))
            while self._replay and self._replay[0][0] < self._checkpoints[0].index:
                self._replay.popleft()
        if self._checkpoints:
            self._replay.append((index, step))

    def _watch_before(self, index: int, step: WindowStep) -> bool:
        """Step ``index`` seen from the dead-reckoned pose, which moves by every felt move, lost or not:
        the filter's update (`models.navigation.displacement`); True if it found a displacement and undid
        it (the agent is then re-localised: nothing else happens at this step)."""
        if step.action != STAY and step.moved:
            self._reckoned = moved(self._reckoned, step.action)
        watch = self._filter
        watch.observe(index, self._reckoned, step.colour, step.doors)
        found = watch.detection()
        if found is None or found.margin < self.config.confidence_margin:
            return False
        return self._undo_displacement(index, step, found.offset)

    def _watch_after(self, index: int, step: WindowStep) -> None:
        """After the one-step localisation: a tracked room is recorded; a re-localisation away from the
        dead-reckoned pose is a displacement by the difference, undone back to the first step by which it
        may have happened."""
        if self.status == TRACKING:
            self._filter.record(self.pose, step.colour, step.doors, index)
        elif self.status == RELOCALISED:
            offset = (self.pose[0] - self._reckoned[0], self.pose[1] - self._reckoned[1])
            if offset == (0, 0) or not self._undo_displacement(index, step, offset):
                self._reckoned = self.pose
                self._filter.reset()

    def _undo_displacement(self, index: int, step: WindowStep, offset: tuple[int, int]) -> bool:
        """The agent was carried by ``offset`` (true pose = dead-reckoned pose + offset) at some step since
        its oldest checkpoint, ``onset`` the first by which it may have happened (`DisplacementFilter.onset`).
        If the room it is in was recorded before ``onset``: set the agent back to its last checkpoint before
        ``onset``, replay the steps up to it, re-localise the agent in that room (nothing learnt at this
        step) and return True. Everything learnt from ``onset`` on is undone, since it may have been learnt
        in the displaced frame, and the agent places those steps in no room of its map (its believed state
        ``-1``). Else change nothing and return False."""
        watch = self._filter
        if not self._checkpoints:
            return False
        target = (self._reckoned[0] + offset[0], self._reckoned[1] + offset[1])
        onset = watch.onset(offset, self._checkpoints[0].index)
        room = watch.rooms.get(target)
        if room is None or room.step >= onset:
            return False
        checkpoint = next(c for c in reversed(self._checkpoints) if c.index <= onset)
        self._restore(checkpoint.snapshot)
        for replayed, logged in self._replay:
            if checkpoint.index <= replayed < onset:
                self._dead_reckoned_step(logged)
        self.believed_states[onset:index] = [-1] * (index - onset)
        self._relocalise(self.model.state_at(target), step.colour)
        self._reckoned = target
        watch.forget_since(onset)
        watch.reset()
        self._checkpoints.clear()
        self._replay.clear()
        self.displacements.append((index, onset, offset))
        return True

    # --- the pose as a hidden variable (config.pose_tracking) ---------------------------------------------

    def _step_on_window(self, step: WindowStep) -> None:
        """One step with ``pose_tracking``: the step joins the window (`models.navigation.pose_tracking`);
        if the window's most probable trajectory now puts an earlier step elsewhere, the model is set back
        to before that step and the steps since are learnt again at their revised poses; then this step is
        localised at its pose, reached by the action that joins the two poses (STAY when the move slipped
        into staying: nothing is learnt of the move). Steps on whose pose every trajectory agrees leave
        the window."""
        self._window.append(_WindowEntry(step, None, self._snapshot(), len(self.believed_states)))
        tracker = self._tracker
        tracker.add(step, max(2, self.model.num_colours))
        best = tracker.best
        self.pose_belief = tracker.pose_belief()
        window = list(self._window)
        first = next((k for k in range(len(window) - 1) if window[k].pose != best[k]), len(window) - 1)
        if first < len(window) - 1:
            self._restore(window[first].snapshot)
            self.revisions += 1
        broken = False
        for k in range(first, len(window)):
            if k > first:
                window[k].snapshot = self._snapshot()
            if broken:  # an earlier step of the window stopped tracking: the rest by dead reckoning
                self._dead_reckoned_step(window[k].step)
            else:
                previous_pose = tracker.anchor if k == 0 else best[k - 1]
                self._learn_at(window[k].step, previous_pose, best[k])
                window[k].pose = best[k]
                broken = self.status != TRACKING
            if k < len(window) - 1:  # the last step's state is recorded when it is acted on
                self.believed_states[window[k].index] = int(np.argmax(self.belief))
        if broken:
            self._restart_window(step)
            return
        for _ in tracker.commit():
            self._window.popleft()

    @staticmethod
    def _window_step(action, moved_flag, colour, open_moves) -> WindowStep:
        return WindowStep(action, True if moved_flag is None else moved_flag, colour,
                          None if open_moves is None else tuple(bool(v) for v in open_moves))

    def _restart_window(self, step: WindowStep) -> None:
        """Tracking stopped (lost, or re-localised): the window starts again at the current pose, if any."""
        self._window.clear()
        self._tracker = None
        if self.pose is not None:
            self._record.add(self.pose, step, None)
            self._tracker = PoseTracker(self.pose, step.doors, self._noise, self._record, self.config.pose_window)

    def _dead_reckoned_step(self, step: WindowStep) -> None:
        """Steps 1-3 of the module docstring without the window: the pose moved by the action if felt,
        then :meth:`_localise`."""
        did_move = step.action != STAY and step.moved
        if self.pose is not None and did_move:
            self.pose = moved(self.pose, step.action)
        doors = None if step.doors is None else np.array(step.doors)
        self._localise(self._padded(self.belief), step.colour, doors, step.action, did_move)

    def _learn_at(self, step: WindowStep, previous_pose: Pose, pose: Pose) -> None:
        """One step at a given pose: :meth:`_localise` with the action carried out from ``previous_pose``.
        A move felt not to move is a slip with the door sense (it said the door was open: nothing is learnt
        of the move), and a wall bumped into without it."""
        carried = effective_action(previous_pose, pose)
        if carried == STAY and step.action != STAY and not step.moved and step.doors is None:
            carried = step.action
        self.pose = pose
        doors = None if step.doors is None else np.array(step.doors)
        self._localise(self._padded(self.belief), step.colour, doors, carried, previous_pose != pose)

    def _snapshot(self) -> dict:
        """What a step changes: the model, the belief and pose, the status and the MMP window."""
        return {"model": copy.deepcopy(self.model, {id(self.config): self.config}),
                "belief": self.belief.copy(), "pose": self.pose, "status": self.status, "margin": self.margin,
                "confident": self.confident, "history": list(self._history),
                "window_prior": list(self._window_prior)}

    def _restore(self, snapshot: dict) -> None:
        self.model = copy.deepcopy(snapshot["model"], {id(self.config): self.config})
        self.belief = snapshot["belief"].copy()
        self.pose, self.status = snapshot["pose"], snapshot["status"]
        self.margin, self.confident = snapshot["margin"], snapshot["confident"]
        self._history = deque(snapshot["history"], maxlen=self.config.mmp_window)
        self._window_prior = deque(snapshot["window_prior"], maxlen=self.config.mmp_window)

    def replace_action(self, action: int) -> None:
        """Take ``action`` instead of the one :meth:`step` just returned (to replay a given path, as the
        authors' ``given_policy``): the next step takes it as the action that led there."""
        if self.model is None:
            raise ValueError("replace_action comes after a step: nothing has been planned yet")
        if isinstance(action, bool) or not isinstance(action, (int, np.integer)) or not 0 <= action < NUM_ACTIONS:
            raise ValueError(f"action must be an int in [0, {NUM_ACTIONS}), got {action!r}")
        self.last_action = int(action)

    def _begin(self, colour: int, open_moves) -> None:
        """The first step on an empty map. With ``imagine_at_start``: the start state certain, its walls and
        imagined neighbours. Without (the authors'): the posterior over the start state and the blank one
        from the colour, the pose and a uniform prior, and nothing learnt."""
        model = self.model = PoseStateModel(self.config, colour)
        self._history.append(_Step(colour, self.pose, None))
        if self.config.pose_tracking:
            self._restart_window(self._window_step(STAY, False, colour, open_moves))
        if self.config.imagine_at_start:
            self.belief = np.ones(1)
            self._latest_belief = self.belief
            self._window_prior.append(self.belief)
            self._after_inference(open_moves)
            return
        uniform = np.full(model.num_states, 1.0 / model.num_states)
        self._window_prior.append(uniform)
        if self._per_policy:
            self._latest_belief = uniform
            self.belief = self._solve_per_policy(list(self._history), model.transition_tensor(), save=True,
                                                 iterations=self.config.mmp_first_iterations)
        else:
            self.belief = self._infer(model.likelihood_of_colour(colour), uniform)
        self.margin = belief_margin(self.belief)
        self.confident = self.margin >= self.config.confidence_margin

    def _step_as_authors(self, previous: np.ndarray, colour: int, open_moves, action: int, did_move: bool) -> None:
        """One step without ``kidnap_detection``, the authors' order: the pose is reset to the believed
        state's pose when the last belief is confident (margin ``confidence_margin``, or
        ``relocalise_margin`` while the agent has no pose), then moved by dead reckoning; then
        :meth:`_learn_step` there. Without a pose (started lost on a saved map) the posterior is the
        colour's alone and nothing is learnt."""
        model, config = self.model, self.config
        threshold = config.confidence_margin if self.pose is not None else config.relocalise_margin
        if belief_margin(previous) >= threshold:
            self.pose = model.believed_pose(int(np.argmax(previous)))
        if self.pose is None:
            # lost (started on a saved map without a pose): the colour alone, nothing learnt
            self.status = LOST
            self.belief = self._infer(model.likelihood_of_colour(colour), model.predict(previous, action), None)
            self.margin = belief_margin(self.belief)
            self.confident = self.margin >= config.confidence_margin
            self._history.clear()
            self._window_prior.clear()
            return
        if did_move:
            self.pose = moved(self.pose, action)
        self.status = TRACKING
        self._history.append(_Step(colour, self.pose, action))
        self._window_prior.append(previous)
        self._learn_step(previous, colour, open_moves, action, did_move)

    def _track(self, previous: np.ndarray, colour: int, open_moves, action: int, did_move: bool) -> None:
        """Confident at the dead-reckoned pose: the paper's step (:meth:`_learn_step`), unless its posterior
        is not confident, when the agent is lost instead (and learns nothing)."""
        model = self.model
        self._history.append(_Step(colour, self.pose, action))
        self._window_prior.append(previous)
        belief = self._infer(model.likelihood_of_colour(colour), model.predict(previous, action), self.pose)
        if belief_margin(belief) < self.config.confidence_margin:
            self.margin, self.confident = belief_margin(belief), False
            self._lose(belief)
            return
        self.status = TRACKING
        self._learn_step(previous, colour, open_moves, action, did_move)
        self.pose = model.poses[int(model.state_pose[int(np.argmax(self.belief))])]

    def _learn_step(self, previous: np.ndarray, colour: int, open_moves, action: int, did_move: bool) -> None:
        """The paper's step at ``self.pose`` (the authors' order): the colour and pose get their outcome rows;
        the posterior ``q(s_t) = softmax(ln A_o[o_t] + ln A_p[p_t] + ln(B[:, :, a] q(s_t-1)))``; the
        experienced move (or, without the door sense, the wall bumped into) is learnt from it; the posterior
        again under the new ``B`` is the step's belief, from which ``A_o`` and ``A_p`` are learnt; then the
        walls and the imagined neighbours (`PoseStateModel.learn_surroundings`)."""
        model = self.model
        outcome = model.colour_outcome(colour)
        pose_index = model.index_pose(self.pose)
        if self._per_policy:
            belief = self._solve_per_policy(list(self._history), model.transition_tensor(), save=False)
        else:
            belief = self._infer(model.colour_table()[outcome], model.predict(previous, action), self.pose)
        authors_stay = action == STAY and not self.config.sparse_transitions
        if action != STAY and not did_move:
            model.learn_walls(belief, [action])
        elif action != STAY or authors_stay:
            if action == STAY:
                model.learn_stay(belief, previous)
            else:
                model.learn_move(previous, belief, action, int(np.argmax(previous)) != int(np.argmax(belief)))
            if self._per_policy:
                belief = self._solve_per_policy(list(self._history), model.mid_step_transitions(), save=True)
            else:
                prior = (model.mid_step_transitions()[:, :, STAY] @ previous if authors_stay
                         else model.predict(previous, action))
                belief = self._infer(model.colour_table()[outcome], prior, self.pose)
        self.belief = belief
        self.margin = belief_margin(belief)
        self.confident = self.margin >= self.config.confidence_margin
        model.learn_colour(belief, outcome)
        model.learn_pose(belief, pose_index)
        model.recorded[self.pose] = int(np.argmax(belief))
        self._after_inference(open_moves, action)

    def _relocalise(self, state: int, colour: int) -> None:
        """Confident on ``state`` away from dead reckoning: take its pose; learn nothing this step."""
        model = self.model
        self.status = RELOCALISED
        self.pose = model.poses[int(model.state_pose[state])]
        self.belief = one_hot(state, model.num_states)
        self._history.clear()
        self._window_prior.clear()
        self._history.append(_Step(colour, self.pose, None))
        self._window_prior.append(self.belief)

    def _lose(self, belief: np.ndarray) -> None:
        """Not confident: no pose, nothing learnt; the belief is carried on by ``B`` and the evidence."""
        self.status = LOST
        self.pose = None
        self.belief = belief
        self._history.clear()
        self._window_prior.clear()

    def _parse(self, observation):
        try:
            colour = observation["colour"]
        except (TypeError, KeyError):
            raise ValueError(f"observation must be a mapping with a 'colour' entry, got {observation!r}") from None
        if isinstance(colour, (bool, np.bool_)) or not isinstance(colour, (int, np.integer)) or colour < 0:
            raise ValueError(f"observation['colour'] must be an int >= 0, got {colour!r}")
        open_moves = None
        if self.config.door_sense:
            if "doors" not in observation:
                raise ValueError("observation needs 'doors' (4 values 0/1) when config.door_sense is True")
            doors = np.asarray(observation["doors"])
            if doors.shape != (len(MOVES),) or not np.isin(doors, (0, 1)).all():
                raise ValueError(f"observation['doors'] must be (4,) values 0/1, got {doors!r}")
            open_moves = doors.astype(bool)
        moved_flag = observation.get("moved") if hasattr(observation, "get") else None
        if moved_flag is not None:
            moved_flag = bool(moved_flag)
        return int(colour), open_moves, moved_flag

    def _padded(self, belief: np.ndarray) -> np.ndarray:
        """``belief`` with zeros for the states added since it was computed."""
        return np.pad(belief, (0, self.model.num_states - belief.size))

    def _infer(self, colour_likelihood: np.ndarray, prior: np.ndarray, pose=(0, 0)) -> np.ndarray:
        """The paper's posterior at ``pose`` (FPI, or MMP over the window), pruned below ``support_floor``.

        FPI: ``softmax(ln(A_o[o] A_p[pose] + 1e-16) + ln(prior + 1e-16))``, pymdp legacy's log floor on the joint
        likelihood, as the authors' agent takes it; with ``certain_pose`` (``A_p`` an indicator of the state's
        pose) the floor is put on each modality's likelihood, ``ln(A_o[o] + 1e-16) + ln(A_p[pose] + 1e-16)``
        (:func:`~models.navigation.localisation.one_state_posterior` bounds that sum).

        Args:
            colour_likelihood: ``P(o_t | s)``, ``(num_states,)``.
            prior: ``B[:, :, a] q(s_t-1)``, ``(num_states,)``.
            pose: the pose observed, or None for the colour alone.
        """
        model = self.model
        if pose is None:
            log_posterior = LOG.log(colour_likelihood) + LOG.log(prior)
            belief = np.exp(log_posterior - log_posterior.max())
        elif self.config.inference == "mmp" and len(self._history) > 1:
            belief = self._infer_window()
        else:
            certain = one_state_posterior(model, colour_likelihood, prior, pose, self.config)
            if certain is not None:
                return certain
            pose_likelihood = model.pose_likelihood(pose)
            if self.config.certain_pose:
                log_likelihood = [LOG.log(colour_likelihood)[None, :], LOG.log(pose_likelihood)[None, :]]
            else:  # the authors' (pymdp legacy's): the floor on the joint likelihood of both modalities
                log_likelihood = [LOG.log(colour_likelihood * pose_likelihood)[None, :]]
            belief = fixed_point_iteration(log_likelihood, [[0]] * len(log_likelihood), [LOG.log(prior)], 1)[0]
        belief = np.where(belief >= self.config.support_floor, belief, 0.0)
        return belief / belief.sum()

    def _infer_window(self) -> np.ndarray:
        """MMP over the last ``mmp_window`` steps, on the states the window's beliefs can reach."""
        model = self.model
        steps = list(self._history)
        start = self._padded(self._window_prior[0])
        states = reachable_states(model, np.flatnonzero(start), len(steps))
        log_likelihood_o, log_likelihood_p = [], []
        for step in steps:
            log_likelihood_o.append(LOG.log(model.likelihood_of_colour(step.colour)[states]))
            log_likelihood_p.append(LOG.log(model.pose_likelihood(step.pose)[states]))
        first = steps[0].action
        if first is None:
            prior = start[states]
        else:
            prior = model.transition_block(states, states, [first])[:, :, 0] @ start[states]
        transitions = model.transition_block(states, states, [s.action for s in steps[1:]])
        transitions = np.moveaxis(transitions, 2, 0)
        marginals = marginal_message_passing(
            [np.array(log_likelihood_o), np.array(log_likelihood_p)], [transitions], [[0], [0]], [[0]],
            [LOG.log(prior)], self.config.mmp_iterations, self.config.mmp_tau, 0.0, LOG)
        belief = np.zeros(model.num_states)
        belief[states] = marginals[0][-1]
        return belief

    def _after_inference(self, open_moves, action: int | None = None) -> None:
        """Walls from the door sense and growth by imagination from the current (confident) state."""
        model = self.model
        model.mark_visited(int(np.argmax(self.belief)))
        hook = self._imagined_per_policy if self._per_policy else None
        self.belief = model.learn_surroundings(self.pose, self._padded(self.belief), open_moves, action, hook)

    def _solve_per_policy(self, steps: list, transitions: np.ndarray, save: bool, pose_only: bool = False,
                          extra=None, iterations: int | None = None) -> np.ndarray:
        """The authors' MMP over ``steps`` (the window, oldest first) for every policy: pymdp legacy's
        sequential scheme (`models.pomdp.inference.sequential_message_passing`) over the window's actions
        then the policy's own, from the latest belief; returns the average over policies of each policy's
        belief at the window's last step. ``transitions``: dense ``B`` ``(n, n, 5)`` as it stands. With
        ``save`` the solution and its free energies are kept (for the policy posterior and the next
        window's prior). ``extra``: ``(likelihood, action)`` of one more step after ``steps`` (an imagined
        move); ``pose_only``: the likelihood of the pose alone; ``iterations``: default ``mmp_iterations``."""
        model = self.model
        rows = []
        for step in steps:
            likelihood = model.pose_likelihood(step.pose)
            if not pose_only:
                likelihood = likelihood * model.colour_table()[model.colour_outcome(step.colour)]
            rows.append(likelihood)
        actions = [step.action for step in steps[1:]]
        if extra is not None:
            rows.append(extra[0])
            actions.append(extra[1])
        prior = np.pad(self._latest_belief, (0, model.num_states - self._latest_belief.size))
        policies = self._mmp_policies
        sequences = np.hstack([np.tile(np.asarray(actions, dtype=np.int64), (len(policies), 1)), policies])
        iterations = self.config.mmp_iterations if iterations is None else iterations
        beliefs, free_energy = sequential_message_passing(np.array(rows), transitions, sequences, prior,
                                                          iterations, self.config.mmp_tau)
        if save:
            self._policy_beliefs, self.policy_free_energy = beliefs, free_energy
        return beliefs[:, len(rows) - 1].mean(axis=0)

    def _imagined_per_policy(self, created: int, move: int, transitions: np.ndarray) -> np.ndarray:
        """The authors' MMP agent's belief over the state an imagined ``move`` reaches: the window's poses
        alone (its last ``mmp_window - 1`` steps), then the new state's pose after ``move``, on ``B`` as it
        stands right after growing."""
        model = self.model
        steps = list(self._history)[-(self.config.mmp_window - 1):]
        new_pose = model.pose_likelihood(model.poses[int(model.state_pose[created])])
        return self._solve_per_policy(steps, transitions, save=False, pose_only=True, extra=(new_pose, move))

    def _act(self, colour: int, open_moves, move_costs: np.ndarray | None = None) -> int:
        belief = self._padded(self.belief)
        self.belief = belief
        allowed = np.ones(NUM_ACTIONS, dtype=bool)
        if open_moves is not None:
            allowed[list(MOVES)] = open_moves
        plan = self._settle(colour)
        if plan is None:
            plan = self._plan_frontier(allowed, move_costs)
        if plan is None:
            plan = self._plan_path(allowed) if isinstance(self.planner, ViterbiPlanner) else self._plan_efe(allowed)
        self.last_plan = plan
        self.last_action = plan.action
        self.believed_states.append(int(np.argmax(belief)))
        if self.config.goal_colour is not None and plan.action == STAY and colour == self.config.goal_colour:
            self.done = True
        return plan.action

    def _plan_efe(self, allowed: np.ndarray) -> Plan:
        """The expected-free-energy planner's step (policies or tree search) from the current belief."""
        model, belief = self.model, self.belief
        planned = belief
        if self.pose is None and self.config.lost_view_limit:
            planned = capped_belief(model, belief, self.config.lookahead, self.config.lost_view_limit)
        view, states = local_view(model, planned, self.config.lookahead, self.score_terms(),
                                  observe_pose=self.pose is not None)
        # the authors' MMP scores policies by q(pi) = softmax(gamma G - F)
        scored = (self._per_policy and self.policy_free_energy is not None
                  and isinstance(self.planner, PolicySetPlanner))
        extra = {"log_prior": -self.policy_free_energy} if scored else {}
        plan = self.planner.plan(view, planned[states] / planned[states].sum(), allowed, self.rng, **extra)
        self._advance_window_prior(plan)
        return plan

    def _settle(self, colour: int) -> Plan | None:
        """With ``config.settle_on_goal`` in goal mode, when ``colour`` (the colour seen) is the goal: STAY,
        chosen with certainty, no policy scored; else None."""
        config = self.config
        if not config.settle_on_goal or config.goal_colour is None or colour != config.goal_colour:
            return None
        stay = np.eye(NUM_ACTIONS)[STAY]
        return Plan(STAY, stay, stay.copy(), np.full(NUM_ACTIONS, np.nan), 0, 0)

    def _plan_frontier(self, allowed: np.ndarray, move_costs: np.ndarray | None) -> Plan | None:
        """With the policy planner and a pose, exploring with ``config.seek_frontier``, or in goal mode with
        ``config.goal_search`` while the map knows no room of the goal colour (:meth:`goal_states`): the first
        move of a shortest path on the learnt graph to the nearest unvisited state (`planners.frontier`,
        `models.navigation.planning.FrontierView`), ties broken by ``move_costs`` ``(NUM_ACTIONS,)`` when
        given; None when the rule does not apply or no unvisited state is reachable."""
        config = self.config
        if config.planner != "policies" or self.pose is None:
            return None
        if config.goal_colour is None and not config.seek_frontier:
            return None
        if config.goal_colour is not None and (not config.goal_search or self.goal_states().size):
            return None
        return FrontierPlanner().plan(FrontierView(self.model), int(np.argmax(self.belief)), allowed, self.rng,
                                      move_costs)

    def _advance_window_prior(self, plan: Plan) -> None:
        """Per-policy MMP: once ``mmp_window`` plans were made, the window's first prior becomes the
        policy-averaged first belief of the last saved solution (pymdp legacy's ``set_latest_beliefs``,
        averaged under ``q(pi)``)."""
        self._plans += 1
        if not self._per_policy or self._plans < self.config.mmp_window or self._policy_beliefs is None \
                or plan.policy_posterior is None:
            return
        first = self._policy_beliefs[:, 0]
        first = np.pad(first, ((0, 0), (0, self.model.num_states - first.shape[1])))
        self._latest_belief = plan.policy_posterior @ first

    def _plan_path(self, allowed: np.ndarray) -> Plan:
        """The Viterbi planner's step (module docstring), its path in model state indices."""
        model = self.model
        start = one_hot(int(np.argmax(self.belief)), model.num_states)
        view, states = graph_view(model, start, self.config.viterbi_max_steps, self.path_targets())
        plan = self.planner.plan(view, start[states], allowed, self.rng)
        if plan.path is None:
            return plan
        return replace(plan, path=Path(plan.path.actions, states[plan.path.states]))

    def goal_states(self) -> np.ndarray:
        """In goal mode, the states whose most probable colour under ``A_o`` is the goal colour, and only it
        (the uniform colour column of an unvisited state is no one's); empty in exploration."""
        model, goal = self.model, self.config.goal_colour
        if goal is None or goal not in model.colours:
            return np.zeros(0, dtype=np.int64)
        A_o = model.A_o.table
        unique = (A_o == A_o.max(axis=0)).sum(axis=0) == 1
        return np.flatnonzero(unique & (A_o.argmax(axis=0) == model.colours.index(goal)))

    def path_targets(self) -> np.ndarray:
        """The Viterbi planner's targets, model state indices (module docstring)."""
        goals = self.goal_states()
        return goals if goals.size else np.flatnonzero(~self.model.visited)

    def score_terms(self) -> ScoreTerms:
        """Exploration: information gain (and novelty if configured), no utility; goal mode: utility only,
        no information gain of either kind. Without a pose (lost): the state information gain alone, the
        agent only seeks to re-localise (it learns nothing, so novelty would lure it to rooms it cannot
        learn)."""
        config = self.config
        if self.pose is None:
            return ScoreTerms(info_gain=True)
        if config.goal_colour is None:
            return ScoreTerms(info_gain=True, novelty=config.use_param_info_gain)
        preferences = np.zeros(self.model.num_colours)
        if config.goal_colour in self.model.colours:
            preferences[self.model.colours.index(config.goal_colour)] = config.goal_preference
        return ScoreTerms(info_gain=False, preferences=preferences)

    # --- read-outs ---------------------------------------------------------------------------------------

    def map_states(self) -> dict[tuple[int, int], int]:
        """Pose (agent frame, the start is ``(0, 0)``) -> the model's state for it
        (`PoseStateModel.map_states`)."""
        return self.model.map_states()

    def belief_entropy(self) -> float:
        """``H[q(s)]`` in nats."""
        b = self.belief[self.belief > 0]
        return float(-(b * np.log(b)).sum())

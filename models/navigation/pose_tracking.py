"""Where has the agent been: the posterior over its recent poses when moves can slip and senses err.

Beyond the paper (``NavigationConfig.pose_tracking``). Dead reckoning trusts every move; here the pose of
each of the last ``W`` steps (the window) is a hidden variable, the anchor (the pose of the step before the
window) is taken as known, and the window's poses are inferred jointly from the actions, the proprioceptive
``moved`` signal, the colours and the door senses, with the map's unknowns (each pose's colour, each door)
integrated out. The answer is a distribution over trajectories, from which the agent takes the most
probable one, and the pose belief at each step (its marginal).

The generative model, step ``k`` of the window (``x_0`` the anchor):

- pose: ``x_k = x_{k-1}`` after STAY or a move that did not move the agent (``moved`` False: the move
  slipped into staying); after a move ``a`` that moved it, ``x_k = x_{k-1} + a`` with weight ``1 - slip``,
  or ``x_{k-1} + b`` with weight ``slip / n_open`` for every other door ``b`` seen open at ``x_{k-1}``
  (`envs.uncertainty`: a slip replaces the action by one drawn among STAY and the other open moves);
- colour: each pose has a true colour, uniform over the ``C`` colours known; each sighting is that colour
  with probability ``1 - colour_noise``, each other with ``colour_noise / (C - 1)``;
- doors: each door (an edge between two adjacent poses, the same door seen from either side) is open with
  prior probability ``door_prior``; each reading of it is wrong with probability ``door_noise``; a move
  between two poses means the door between them is open.

The record (:class:`PoseRecord`) holds what the steps before the window saw, at their final poses.
:class:`PoseTracker` keeps the window's trajectories, extended one step at a time; the oldest step leaves
the window when every trajectory kept agrees on its pose (or the window is too long). Without pruning the
posterior is exact (``tests/models/test_pose_tracking.py`` checks it against enumerating the poses and every
colour and door of the map).

Poses are ``(row, col)`` tuples in the agent's frame; actions are those of `models.navigation.model`.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from .model import MOVES, STAY, Pose, moved

Edge = tuple[Pose, Pose]


def edge(pose: Pose, move: int) -> Edge:
    """The door between ``pose`` and its neighbour by ``move``, the same key from either side."""
    other = moved(pose, move)
    return (pose, other) if pose <= other else (other, pose)


@dataclass(frozen=True)
class WindowStep:
    """One step of the window: the action that led to it, whether the agent felt it move, what it saw.

    Attributes:
        action: the action taken before this step (STAY included).
        moved: the proprioceptive signal (True when unknown).
        colour: the colour seen.
        doors: ``(4,)`` bools, the door sense (LEFT, RIGHT, UP, DOWN open), or None without it.
    """

    action: int
    moved: bool
    colour: int
    doors: tuple[bool, ...] | None


@dataclass
class PoseRecord:
    """What the steps before the window saw, at their poses: colour counts per pose, readings per door.

    Attributes:
        colours: ``pose -> {colour: count}``.
        doors: ``edge -> [open readings, shut readings]``.
        traversed: the doors walked through.
    """

    colours: dict = field(default_factory=lambda: defaultdict(dict))
    doors: dict = field(default_factory=lambda: defaultdict(lambda: [0, 0]))
    traversed: set = field(default_factory=set)

    def add(self, pose: Pose, step: WindowStep, previous: Pose | None) -> None:
        """Record ``step`` seen at ``pose``, reached from ``previous`` (None: not a move)."""
        counts = self.colours[pose]
        counts[step.colour] = counts.get(step.colour, 0) + 1
        if step.doors is not None:
            for move, is_open in zip(MOVES, step.doors):
                self.doors[edge(pose, move)][0 if is_open else 1] += 1
        if previous is not None and previous != pose:
            self.traversed.add(_between(previous, pose))


@dataclass(frozen=True)
class NoiseBeliefs:
    """What the agent assumes of its world's uncertainty.

    Attributes:
        slip: probability that a move is replaced (by STAY or another open move).
        colour_noise: probability that the colour seen is another one.
        door_noise: probability that one door of the door sense is misread.
        door_prior: prior probability that a door never seen is open.
        max_slips: the most slips a trajectory of the window may hold.
    """

    slip: float
    colour_noise: float
    door_noise: float
    door_prior: float = 0.5
    max_slips: int = 2


def _between(a: Pose, b: Pose) -> Edge:
    return (a, b) if a <= b else (b, a)


def _direction(a: Pose, b: Pose) -> int | None:
    for move in MOVES:
        if moved(a, move) == b:
            return move
    return None


def effective_action(previous: Pose, pose: Pose) -> int:
    """The action that takes ``previous`` to ``pose`` (STAY when equal); ValueError if not adjacent."""
    if previous == pose:
        return STAY
    move = _direction(previous, pose)
    if move is None:
        raise ValueError(f"poses {previous} and {pose} are not adjacent")
    return move


def candidate_moves(step: WindowStep, previous_doors, slip: float) -> list[tuple[int, float]]:
    """``[(action carried out, log weight)]`` of one step: STAY alone after STAY or an unfelt move, else the
    intended move (``1 - slip``) and each other door seen open at the previous pose (``slip / n_open``)."""
    if step.action == STAY or not step.moved:
        return [(STAY, 0.0)]
    out = [(step.action, math.log1p(-slip))]
    if slip > 0 and previous_doors is not None:
        others = [m for m in MOVES if previous_doors[m] and m != step.action]
        n_open = len(others) + 1
        out += [(m, math.log(slip / n_open)) for m in others]
    return out


def _colour_term(counts: dict, n_colours: int, noise: float) -> float:
    """``log sum_z P(z) prod P(sighting | z)`` over the room's true colour ``z`` (uniform over ``n_colours``;
    each sighting is ``z`` with probability ``1 - noise``, each other colour with ``noise / (n_colours - 1)``)."""
    noise = min(max(noise, 1e-9), 1.0 - 1e-9)
    log_right = math.log1p(-noise)
    log_wrong = math.log(noise / max(1, n_colours - 1))
    total = sum(counts.values())
    terms = [n * log_right + (total - n) * log_wrong for n in counts.values() if n]
    unseen = n_colours - len(terms)
    if unseen > 0:
        terms.append(math.log(unseen) + total * log_wrong)
    return float(np.logaddexp.reduce(terms)) - math.log(n_colours)


def _door_term(readings, is_traversed: bool, beliefs: NoiseBeliefs) -> float:
    """``log sum_D P(D) prod P(reading | D)``, D restricted to open when the door was walked through."""
    n_open, n_shut = readings
    eps = beliefs.door_noise
    log_open = math.log(beliefs.door_prior) + n_open * math.log1p(-eps) + n_shut * math.log(eps)
    if is_traversed:
        return log_open
    log_shut = math.log1p(-beliefs.door_prior) + n_open * math.log(eps) + n_shut * math.log1p(-eps)
    return float(np.logaddexp(log_open, log_shut))


@dataclass
class _Hypothesis:
    """One trajectory of the window: its poses, its log score (prior + likelihood, up to a constant
    shared by all), its slips, and what its window saw where (relative to the record)."""

    poses: tuple
    score: float
    slips: int
    colours: dict  # pose -> {colour: count}, the window's sightings
    doors: dict  # edge -> [open, shut], the window's readings
    walked: frozenset

    def extended(self, pose: Pose, log_weight: float, slipped: bool) -> "_Hypothesis":
        return _Hypothesis(self.poses + (pose,), self.score + log_weight, self.slips + slipped,
                           self.colours, self.doors, self.walked)


class PoseTracker:
    """The posterior over the poses of the window's steps, kept as a set of trajectories (hypotheses) that
    grows by one step at a time (the module docstring's model).

    Each new step extends every trajectory by the step's candidate moves and adds the new sighting's
    likelihood given everything that trajectory has seen (record plus window). Trajectories below
    ``prune_ratio`` of the best, beyond ``max_hypotheses`` or with more than ``max_slips`` slips are dropped;
    the oldest step leaves the window (:meth:`commit`) once the trajectories kept agree on its pose, or when
    the window is longer than ``max_window``. With no pruning (``prune_ratio=0``, ``max_hypotheses``
    unbounded, ``max_slips`` at least the window's moves) the posterior is exact.

    Args:
        anchor: the pose of the step before the window (taken as known).
        anchor_doors: its door sense (the doors a slip from it can take), or None.
        beliefs: the assumed noise.
        record: what the steps before the window saw (shared; :meth:`commit` adds to it).
    """

    def __init__(self, anchor: Pose, anchor_doors, beliefs: NoiseBeliefs, record: PoseRecord,
                 max_window: int = 24, max_hypotheses: int = 48, prune_ratio: float = 1e-3):
        self.anchor, self.anchor_doors = anchor, anchor_doors
        self.beliefs, self.record = beliefs, record
        self.max_window, self.max_hypotheses = max_window, max_hypotheses
        self.log_prune = math.log(prune_ratio) if prune_ratio > 0 else -math.inf
        self.steps: list[WindowStep] = []
        self.hypotheses = [_Hypothesis((), 0.0, 0, {}, {}, frozenset())]

    # --- the posterior --------------------------------------------------------------------------------

    @property
    def best(self) -> tuple:
        """The most probable trajectory's poses, one per step of the window (oldest first)."""
        return self.hypotheses[0].poses

    def probabilities(self) -> np.ndarray:
        """``(K,)`` the posterior probability of each trajectory kept, most probable first."""
        scores = np.array([h.score for h in self.hypotheses])
        weights = np.exp(scores - scores.max())
        return weights / weights.sum()

    def pose_belief(self, k: int = -1) -> dict[Pose, float]:
        """``P(x_k = pose)`` at window step ``k`` (default: the last; with every step committed, the anchor),
        over the poses with mass."""
        if not self.steps:
            return {self.anchor: 1.0}
        belief: dict[Pose, float] = defaultdict(float)
        for hypothesis, p in zip(self.hypotheses, self.probabilities()):
            belief[hypothesis.poses[k]] += float(p)
        return dict(belief)

    # --- growing and committing -----------------------------------------------------------------------

    def add(self, step: WindowStep, n_colours: int) -> None:
        """A new step (the action that led to it, ``moved``, what was seen); ``n_colours`` colours known."""
        if n_colours < 1:
            raise ValueError(f"n_colours must be >= 1, got {n_colours}")
        doors = self.steps[-1].doors if self.steps else self.anchor_doors
        candidates = candidate_moves(step, doors, self.beliefs.slip)
        grown = []
        for hypothesis in self.hypotheses:
            here = hypothesis.poses[-1] if hypothesis.poses else self.anchor
            for carried, log_weight in candidates:
                slipped = carried != step.action and step.action != STAY and step.moved
                if hypothesis.slips + slipped > self.beliefs.max_slips:
                    continue
                child = hypothesis.extended(moved(here, carried), log_weight, slipped)
                self._see(child, here, step, n_colours)
                grown.append(child)
        if not grown:
            raise ValueError("no trajectory is left (max_slips is 0 and a move slipped?)")
        grown.sort(key=lambda h: -h.score)
        best = grown[0].score
        self.hypotheses = [h for h in grown[:self.max_hypotheses] if h.score - best >= self.log_prune]
        self.steps.append(step)

    def commit(self) -> list[tuple[WindowStep, Pose]]:
        """The oldest steps that leave the window, with their poses: while every trajectory kept agrees on
        the oldest step's pose, or the window is longer than ``max_window`` (the trajectories that disagree
        with the best are then dropped). Each is added to the record and becomes the anchor."""
        out = []
        while self.steps:
            pose = self.hypotheses[0].poses[0]
            agree = all(h.poses[0] == pose for h in self.hypotheses)
            if not agree and len(self.steps) <= self.max_window:
                break
            if not agree:
                self.hypotheses = [h for h in self.hypotheses if h.poses[0] == pose]
            step = self.steps.pop(0)
            self.record.add(pose, step, self.anchor)
            for hypothesis in self.hypotheses:
                self._forget(hypothesis, pose, step)
                hypothesis.poses = hypothesis.poses[1:]
            self.anchor, self.anchor_doors = pose, step.doors
            out.append((step, pose))
        return out

    def _see(self, h: _Hypothesis, previous: Pose, step: WindowStep, n_colours: int) -> None:
        """Add to ``h`` the log likelihood of ``step`` seen at its last pose, given all it saw before."""
        pose = h.poses[-1]
        record, beliefs = self.record, self.beliefs
        h.colours = dict(h.colours)
        window_counts = dict(h.colours.get(pose, {}))
        counts = dict(record.colours.get(pose, {}))
        for colour, n in window_counts.items():
            counts[colour] = counts.get(colour, 0) + n
        before = _colour_term(counts, n_colours, beliefs.colour_noise)
        counts[step.colour] = counts.get(step.colour, 0) + 1
        h.score += _colour_term(counts, n_colours, beliefs.colour_noise) - before
        window_counts[step.colour] = window_counts.get(step.colour, 0) + 1
        h.colours[pose] = window_counts
        readings = {}
        if step.doors is not None:
            for move, is_open in zip(MOVES, step.doors):
                readings[edge(pose, move)] = (1, 0) if is_open else (0, 1)
        crossed = _between(previous, pose) if previous != pose else None
        if crossed is not None:
            readings.setdefault(crossed, (0, 0))
        if not readings:
            return
        h.doors = dict(h.doors)
        walked = h.walked | {crossed} if crossed is not None else h.walked
        for key, (n_open, n_shut) in readings.items():
            before = record.doors.get(key, (0, 0))
            mine = h.doors.get(key, (0, 0))
            total = (before[0] + mine[0], before[1] + mine[1])
            was = key in record.traversed or key in h.walked
            now = key in record.traversed or key in walked
            h.score += (_door_term((total[0] + n_open, total[1] + n_shut), now, beliefs)
                        - _door_term(total, was, beliefs))
            h.doors[key] = (mine[0] + n_open, mine[1] + n_shut)
        h.walked = walked

    @staticmethod
    def _forget(h: _Hypothesis, pose: Pose, step: WindowStep) -> None:
        """Take the committed ``step`` (at ``pose``) out of ``h``'s window counts (it is in the record now)."""
        h.colours = dict(h.colours)
        counts = dict(h.colours[pose])
        counts[step.colour] -= 1
        h.colours[pose] = {c: n for c, n in counts.items() if n}
        if step.doors is not None:
            h.doors = dict(h.doors)
            for move, is_open in zip(MOVES, step.doors):
                key = edge(pose, move)
                n_open, n_shut = h.doors[key]
                h.doors[key] = (n_open - is_open, n_shut - (not is_open))

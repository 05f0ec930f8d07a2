"""Where am I: what one observation says about every state, and the hypothesis that the agent was displaced.

Beyond the authors' code (docs/paper_agent.md section 6, `kidnap_detection`). Every array here is over
the model's states, ``(num_states,)``, in linear space.

Evidence of an observation, :func:`evidence`: ``E(s) = P(colour | s) P(doors | s)``.

- colour: ``A_o[colour, s]`` (`PoseStateModel.likelihood_of_colour`, also for a colour never seen); with an
  assumed ``colour_noise`` ``eps``, ``(1 - eps) A_o[colour, s] + eps / C`` (``C`` colours known);
- doors (with the door sense): ``prod_m P(doors[m] | s)`` over LEFT, RIGHT, UP, DOWN. At a visited state
  the door ``m`` is open with probability ``1 - B[s, s, m]`` (a move the model expects to leave it where it
  is, is a wall), read wrongly with probability ``door_noise``; at an unvisited state nothing is known of its
  doors, each is open or shut with probability 1/2.

Prior of the state at step ``t``, with ``kappa = displacement_weight`` and ``u`` uniform over the visited
states ("carried to a room it knows"):

- tracking (the agent has a pose ``p``): :func:`tracking_prior`,
  ``(1 - kappa) B[:, :, a] q(s_t-1) A_p[p, :] + kappa u``: either where dead reckoning puts it, or
  displaced, in which case its pose says nothing;
- lost (no pose): :func:`lost_prior`, ``(1 - kappa) P(s_t | s_t-1, a, moved) q(s_t-1) + kappa u``, the
  prediction by the learnt ``B`` given what proprioception felt (`PoseStateModel.predict_felt`).

Posterior, :func:`posterior`: ``q(s) = softmax(ln E + ln prior)`` (one fixed-point update, the POMDP's,
with pymdp legacy's log floor), entries below ``support_floor`` set to 0.

With ``kappa = 0`` and ``certain_pose`` a tracking posterior is the paper's step: the pose leaves one state and
the evidence cannot move the belief off it, unless the evidence there is exactly 0 (a colour never seen in
that visited room), when only the log floors remain and the evidence decides.

What can and cannot be noticed: being carried while the dead-reckoned room is a visited one contradicts what
the agent expects to see there (its colour, its doors) and is noticed. Being carried while walking into a
room never visited is not, at first: the agent expects nothing of that room, and seeing there the colour and
doors of a room it knows is also what a world with repeated colours shows. It is noticed once the
dead-reckoned path enters a visited room (by then it has learnt the wrong room for one or more steps).
``config.displacement_filter`` (`models.navigation.displacement`) keeps that hypothesis over the steps: carried
into rooms it knows, the agent notices within a few steps, and what it learnt since is undone.
Between two visited rooms of the same colour whose doors differ by one, the evidence (one misread door,
``door_noise``) may not outweigh the displacement prior: in worlds with repeated colours such a kidnapping can
go unnoticed.
"""

from __future__ import annotations

import numpy as np

from aifgraph.models.pomdp.conventions import PYMDP_LEGACY
from aifgraph.models.pomdp.inference import fixed_point_iteration

from .config import NavigationConfig
from .model import PoseStateModel, Pose, one_hot

LOG = PYMDP_LEGACY.log
"""Log floor of inference: pymdp legacy's ``log(x + 1e-16)``."""

UNKNOWN_DOOR = 0.5
"""Probability that a door of an unvisited room is open."""


def evidence(model: PoseStateModel, colour: int, doors: np.ndarray | None, config: NavigationConfig) -> np.ndarray:
    """``E(s) = P(colour | s) P(doors | s)``; ``doors`` ``(4,)`` bools, or None without the door sense."""
    likelihood = _misread(model.likelihood_of_colour(colour).copy(), model, config)
    if doors is None:
        return likelihood
    # only the visited states' doors are known (read from B); every unvisited state has the same factor
    seen = np.flatnonzero(model.visited)
    unseen = np.ones(likelihood.size, dtype=bool)
    unseen[seen] = False
    likelihood[unseen] *= _doors_likelihood(np.full((1, doors.size), UNKNOWN_DOOR), doors, config)[0]
    likelihood[seen] *= _doors_likelihood(1.0 - model.blocked_probabilities(seen), doors, config)
    return likelihood


def evidence_at(model: PoseStateModel, state: int, colour: int, doors: np.ndarray | None,
                config: NavigationConfig) -> float:
    """``E(state)`` of :func:`evidence`, for one state (the same arithmetic)."""
    likelihood = _misread(float(model.likelihood_of_colour(colour)[state]), model, config)
    if doors is None:
        return likelihood
    if model.visited[state]:
        open_probability = 1.0 - model.blocked_probabilities(np.array([state]))
    else:
        open_probability = np.full((1, doors.size), UNKNOWN_DOOR)
    return likelihood * float(_doors_likelihood(open_probability, doors, config)[0])


def confidently_at_pose(model: PoseStateModel, previous: np.ndarray, colour: int, doors: np.ndarray | None,
                        action: int, pose: Pose, config: NavigationConfig) -> bool:
    """Whether the tracking posterior ``posterior(evidence(...), tracking_prior(...))`` is provably confident
    (margin at least ``confidence_margin``) with its largest entry on the state at ``pose``, from that state's
    evidence and prior and the colour likelihoods of the visited states; False when it cannot tell (the dense
    computation then decides).

    With ``certain_pose`` the prior off the pose's state ``k`` is the displacement prior's alone, ``kappa /
    n_v`` on each of the ``n_v`` visited states, and a state's evidence is at most its colour likelihood
    ``c_s`` (the doors' factor is at most 1). With pymdp legacy's log floor ``f``, the softmax gives ``q_k >= a /
    (a + b)``, ``a = (E_k + f)(prior_k + f)``, ``b = (sum_{visited s != k} c_s + n_v f)(kappa / n_v + f) + n (1 +
    f) f``; pruning only raises it, and the margin is at least ``2 q_k - 1``.
    """
    state = model.state_at(pose) if config.certain_pose else None
    if state is None:
        return False
    kappa, floor = config.displacement_weight, LOG.value
    visited = model.visited
    count = max(1, int(np.count_nonzero(visited)))
    colours = model.likelihood_of_colour(colour)
    seen = float(colours[visited].sum()) - (float(colours[state]) if visited[state] else 0.0)
    if config.colour_noise:
        seen = (1.0 - config.colour_noise) * seen + config.colour_noise / max(2, model.num_colours) * count
    share = kappa / count
    prior = (1.0 - kappa) * float(model.predict(previous, action)[state]) + (share if visited[state] else 0.0)
    at_state = (evidence_at(model, state, colour, doors, config) + floor) * (prior + floor)
    others = (seen + count * floor) * (share + floor) + model.num_states * (1.0 + floor) * floor
    lowest = at_state / (at_state + others)
    return 2.0 * lowest - 1.0 >= config.confidence_margin + _MARGIN_SAFETY


_MARGIN_SAFETY = 1e-9
"""How far above ``confidence_margin`` the bound of :func:`confidently_at_pose` must be: far more than the
rounding of the dense computation."""


def _misread(likelihood, model: PoseStateModel, config: NavigationConfig):
    """The colour likelihood with the assumed ``colour_noise`` ``eps``: ``(1 - eps) A_o[colour, s] + eps / C``
    (unchanged without noise)."""
    if not config.colour_noise:
        return likelihood
    return (1.0 - config.colour_noise) * likelihood + config.colour_noise / max(2, model.num_colours)


def _doors_likelihood(open_probability: np.ndarray, doors: np.ndarray, config: NavigationConfig) -> np.ndarray:
    """``prod_m P(doors[m] | s)``, ``(k,)``, from ``open_probability`` ``(k, 4)``, the probability that each door
    is open, read wrongly with probability ``door_noise``."""
    noise = config.door_noise
    read_open = noise + (1.0 - 2.0 * noise) * open_probability
    return np.where(doors[None, :], read_open, 1.0 - read_open).prod(axis=1)


def displacement_prior(model: PoseStateModel) -> np.ndarray:
    """``u``: uniform over the visited states."""
    visited = model.visited.astype(np.float64)
    return visited / visited.sum()


def tracking_prior(model: PoseStateModel, previous: np.ndarray, action: int, pose: Pose,
                   config: NavigationConfig) -> np.ndarray:
    """``(1 - kappa) B[:, :, action] q(s_t-1) A_p[pose, :] + kappa u``."""
    predicted = model.predict(previous, action) * model.pose_likelihood(pose)
    kappa = config.displacement_weight
    return (1.0 - kappa) * predicted + kappa * displacement_prior(model)


def lost_prior(model: PoseStateModel, previous: np.ndarray, action: int, did_move: bool,
               config: NavigationConfig) -> np.ndarray:
    """``(1 - kappa) P(s_t | s_t-1, action, did_move) q(s_t-1) + kappa u``."""
    kappa = config.displacement_weight
    return (1.0 - kappa) * model.predict_felt(previous, action, did_move) + kappa * displacement_prior(model)


def one_state_posterior(model: PoseStateModel, colour_likelihood: np.ndarray, prior: np.ndarray, pose: Pose,
                        config: NavigationConfig) -> np.ndarray | None:
    """The tracking posterior ``softmax(ln A_o[o] + ln A_p[pose] + ln prior)``, pruned below ``support_floor`` and
    renormalised, without its ``O(num_states)`` logs and exponentials when it is provably one state; else None.

    With ``certain_pose``, ``A_p[pose, :]`` is 1 at the state created at ``pose`` (``k``) and 0 elsewhere, so every
    other state's log posterior is at most ``ln(0 + floor) + ln(max A_o[o] + floor) + ln(max prior + floor)``
    (pymdp legacy's log floor, :data:`LOG`). When that bound is below ``k``'s by more than ``-ln support_floor``,
    ``k`` is the maximum, its exponential is exactly 1 and every other entry of the softmax is below the floor:
    the pruned and renormalised posterior is exactly ``one_hot(k)``, as the dense computation gives it.

    Args:
        colour_likelihood: ``A_o[o, :]``, ``(num_states,)``.
        prior: the prediction ``B[:, :, a] q(s_t-1)``, ``(num_states,)``.
    """
    floor = config.support_floor
    state = model.state_at(pose) if config.certain_pose and floor > 0 else None
    if state is None:
        return None
    log = LOG.log
    at_state = (log(prior[state:state + 1]) + log(colour_likelihood[state:state + 1]) + log(np.ones(1)))[0]
    others = (log(np.zeros(1)) + log(colour_likelihood.max(keepdims=True)) + log(prior.max(keepdims=True)))[0]
    if not others - at_state < np.log(floor) - _LOG_SAFETY:
        return None
    return one_hot(state, model.num_states)


_LOG_SAFETY = 1e-6
"""How far (in log space) below the floor the bound of :func:`one_state_posterior` must be: far more than the
rounding of the few operations between the bound and the dense computation."""


def posterior(evidence_: np.ndarray, prior: np.ndarray, config: NavigationConfig) -> np.ndarray:
    """``softmax(ln E + ln prior)``, pruned below ``support_floor`` and renormalised."""
    belief = fixed_point_iteration([LOG.log(evidence_)[None, :]], [[0]], [LOG.log(prior)], 1)[0]
    belief = np.where(belief >= config.support_floor, belief, 0.0)
    return belief / belief.sum()


def belief_margin(belief: np.ndarray) -> float:
    """Largest minus second-largest entry (1 for a one-state belief)."""
    if belief.size < 2:
        return 1.0
    best = int(np.argmax(belief))
    second = max(belief[:best].max(initial=-np.inf), belief[best + 1:].max(initial=-np.inf))
    return float(belief[best] - second)

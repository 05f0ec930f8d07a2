"""A POMDP as the planners see it: :class:`POMDPPlanningModel` implements :class:`planners.protocol.PlanningModel`.

Planners hold a batch of beliefs ``(N, num_states)`` (linear space) and one action per row. With one state
factor a row is that factor's belief and an action is its control. With several factors nothing is
flattened: a row is the factors' beliefs side by side (``factor_sizes``, each block normalised; the
mean-field belief the POMDP itself predicts, factor by factor, as pymdp does) and an action is a joint
index over the factors' controls (:meth:`POMDPPlanningModel.action_index`, the last factor fastest, as
pymdp orders its policies; :meth:`POMDPPlanningModel.factor_actions` converts back). Each protocol call
is one of the POMDP's own:

- ``predict_states(beliefs, actions)``: :meth:`POMDP.predict_states` (``q'_f = B_f[a_f] prod q(parents)``);
- ``predict_outcomes(beliefs)``: None (the POMDP's scoring predicts the outcomes itself);
- ``score(beliefs, None)``: :meth:`POMDP.score_beliefs` with the adapter's flags, so that a policy's
  ``neg_efe`` summed by a planner is :meth:`POMDP.neg_efe`'s.

For the sophisticated-inference planner (:class:`planners.sophisticated.ObservationModel`), also:

- ``predict_observations(beliefs)``: :meth:`POMDP.predict_obs`, ``q(o_m)`` per modality;
- ``infer_states(beliefs, observations)``: :meth:`POMDP.infer_states_batch`, fixed-point iteration
  (``num_iter`` iterations) with each row as the prior, one posterior per row.

The protocol scores a step from its predicted beliefs alone, at no particular step of the policy, so two
things :meth:`POMDP.neg_efe` can score are refused: a ``C`` that varies over the policy's steps, and the
``pB`` novelty (it needs the beliefs before the step too).

It is also a :class:`planners.protocol.TransitionGraph` for the max-product planner: with one factor
``transition_graph()`` is ``B`` as ``T[a, prev, next]``; with several it is the graph over joint states
(``prod(factor_sizes)``, the last factor fastest) under joint actions, ``T[a, s, s'] = prod_f
B_f[s'_f, s_{B_dependencies[f]}, a_f]``, exact because each factor's next state depends on the previous
joint state only through its parents (refused when it would hold more than :data:`MAX_GRAPH_ENTRIES`
entries). It is the same with or without ``pseudocount_free`` (a POMDP's ``B`` carries no prior mass that
could be told apart from what was learnt).

``stay_action`` is the first (joint) action under which every factor's ``B`` is the identity over its own
state, whatever its other parents (None if there is none); ``reverse_actions`` are all -1 (a POMDP does
not say which action undoes which).
"""

from __future__ import annotations

import numpy as np

from .model import POMDP, _positive_int

MAX_GRAPH_ENTRIES = 2**24
"""The largest joint transition graph (``num_actions * num_joint_states ** 2`` entries, 128 MiB in float64)."""


class POMDPPlanningModel:
    """The ``pomdp`` behind the planners' protocol, scored with pymdp's flags (module docstring).

    Args:
        pomdp: a :class:`~models.pomdp.model.POMDP`.
        use_utility, use_states_info_gain, use_param_info_gain, states_info_gain: as
            :meth:`POMDP.neg_efe`.
        num_iter: fixed-point iterations of :meth:`infer_states`.

    Attributes:
        factor_sizes: ``num_states`` of each factor, the blocks of a belief row.
        num_states: the length of a belief row, ``sum(factor_sizes)``.
        num_actions: ``prod(num_controls)``, the joint actions.
        num_obs: outcomes per modality.
        dtype: what the POMDP computes in (beliefs come back in it).
    """

    def __init__(self, pomdp: POMDP, *, use_utility: bool = True, use_states_info_gain: bool = True,
                 use_param_info_gain: bool = False, states_info_gain: str = "per_modality", num_iter: int = 16):
        if not isinstance(pomdp, POMDP):
            raise TypeError(f"pomdp must be a POMDP, got {type(pomdp).__name__}")
        if use_utility and any(np.ndim(c) != 1 for c in pomdp.C):
            raise ValueError("C varies over the policy's steps; the planners' protocol scores a step without "
                             "its index, so C must be (num_obs[m],) per modality")
        if use_param_info_gain and pomdp.pB is not None:
            raise ValueError("the pB novelty needs the belief before each step, which the planners' protocol "
                             "does not pass; score with use_param_info_gain=False or a POMDP without pB")
        self.pomdp = pomdp
        self.num_iter = _positive_int(num_iter, "num_iter")
        self.num_obs = tuple(pomdp.num_obs)
        self.dtype = pomdp.dtype
        self.flags = {"use_utility": use_utility, "use_states_info_gain": use_states_info_gain,
                      "use_param_info_gain": use_param_info_gain, "states_info_gain": states_info_gain}
        self.factor_sizes = tuple(pomdp.num_states)
        self.num_controls = tuple(pomdp.num_controls)
        self.num_states = int(sum(self.factor_sizes))
        self.num_actions = int(np.prod(self.num_controls))
        self._offsets = np.cumsum((0,) + self.factor_sizes)
        stays = [_identity_actions(b, deps, f) for f, (b, deps) in enumerate(zip(pomdp.B, pomdp.B_dependencies))]
        self.stay_action = None if not all(stays) else self.action_index([s[0] for s in stays])
        self.reverse_actions = (-1,) * self.num_actions

    def action_index(self, actions) -> np.ndarray | int:
        """Joint action indices of per-factor actions ``(..., num_factors)`` (an int for one ``(num_factors,)``)."""
        actions = np.asarray(actions, dtype=np.int64)
        if actions.shape[-1:] != (len(self.num_controls),):
            raise ValueError(f"actions must end in an axis of {len(self.num_controls)} factors, got {actions.shape}")
        index = np.ravel_multi_index(tuple(np.moveaxis(actions, -1, 0)), self.num_controls)
        return int(index) if actions.ndim == 1 else index

    def factor_actions(self, index) -> np.ndarray:
        """Per-factor actions ``(..., num_factors)`` of joint action indices."""
        return np.stack(np.unravel_index(np.asarray(index, dtype=np.int64), self.num_controls), axis=-1)

    def transition_graph(self, pseudocount_free: bool = True) -> np.ndarray:
        """``T[a, prev, next]`` ``(num_actions, S, S)`` over the joint states, ``S = prod(factor_sizes)``
        (module docstring); with one factor ``B[next, prev, a]`` transposed."""
        if len(self.factor_sizes) == 1:
            return np.transpose(self.pomdp.B[0], (2, 1, 0)).copy()
        joint = int(np.prod(self.factor_sizes))
        if self.num_actions * joint**2 > MAX_GRAPH_ENTRIES:
            raise ValueError(f"the joint transition graph would hold {self.num_actions} x {joint}^2 entries, over "
                             f"MAX_GRAPH_ENTRIES = {MAX_GRAPH_ENTRIES}; plan with the policy-set, tree or "
                             f"sophisticated planner")
        F = len(self.factor_sizes)
        actions, prev, nxt = list(range(F)), list(range(F, 2 * F)), list(range(2 * F, 3 * F))
        operands = []
        for f, (b, deps) in enumerate(zip(self.pomdp.B, self.pomdp.B_dependencies)):
            operands += [b, [nxt[f]] + [prev[d] for d in deps] + [actions[f]]]
        for f, n in enumerate(self.factor_sizes):  # every previous factor appears, read or not
            operands += [np.ones(n), [prev[f]]]
        graph = np.einsum(*operands, actions + prev + nxt)
        return graph.reshape(self.num_actions, joint, joint)

    def predict_states(self, beliefs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """``(N, num_states)`` beliefs and ``(N,)`` joint actions -> ``(N, num_states)``."""
        predicted = self.pomdp.predict_states(self._split(beliefs), self.factor_actions(actions))
        return predicted[0] if len(predicted) == 1 else np.concatenate(predicted, axis=1)

    def predict_outcomes(self, beliefs: np.ndarray) -> None:
        """None: :meth:`score` predicts the outcomes through the POMDP."""
        return None

    def score(self, beliefs: np.ndarray, outcomes=None) -> np.ndarray:
        """``neg_efe`` of one step for each belief, ``(N,)``."""
        return self.pomdp.score_beliefs(self._split(beliefs), **self.flags)

    def predict_observations(self, beliefs: np.ndarray) -> list[np.ndarray]:
        """``q(o_m)`` of ``(N, num_states)`` beliefs, one ``(N, num_obs[m])`` array per modality."""
        return self.pomdp.predict_obs(self._split(beliefs))

    def infer_states(self, beliefs: np.ndarray, observations: np.ndarray) -> np.ndarray:
        """Posteriors ``(N, num_states)``: row ``i`` from prior ``beliefs[i]`` and outcomes ``observations[i]``
        ``(num_modalities,)``."""
        observations = np.asarray(observations)
        if observations.shape != (beliefs.shape[0], len(self.num_obs)):
            raise ValueError(f"observations must have shape ({beliefs.shape[0]}, {len(self.num_obs)}), "
                             f"got {observations.shape}")
        if observations.shape[0] == 0:
            return np.zeros((0, self.num_states), dtype=self.pomdp.dtype)
        posteriors = self.pomdp.infer_states_batch(observations, self._split(beliefs), num_iter=self.num_iter)
        return np.concatenate(posteriors, axis=1)

    def _split(self, beliefs: np.ndarray) -> list[np.ndarray]:
        return [beliefs[:, a:b] for a, b in zip(self._offsets[:-1], self._offsets[1:])]


def _identity_actions(B: np.ndarray, deps: list[int], f: int) -> list[int]:
    """The actions under which ``B[f]`` leaves factor ``f``'s state as it is, whatever its other parents."""
    if f not in deps:
        return []
    n = B.shape[0]
    own = np.moveaxis(B, 1 + deps.index(f), 1)  # (next, own previous, other parents..., action)
    identity = np.eye(n).reshape((n, n) + (1,) * (own.ndim - 3))
    return [a for a in range(B.shape[-1]) if np.array_equal(own[..., a], np.broadcast_to(identity, own.shape[:-1]))]

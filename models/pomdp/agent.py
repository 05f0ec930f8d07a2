"""The perception-action loop of a :class:`~models.pomdp.model.POMDP`: beliefs, history, window, learning.

An :class:`Agent` holds a POMDP and what a run of it accumulates: the posterior ``qs`` (one
``(num_states[f],)`` array per factor), the last policy posterior, the actions taken and, for MMP, the
window of observations and actions. One :meth:`Agent.step` is pymdp JAX's ``infer_and_plan``:

1. prior: ``D`` at the first step of a trial, else ``B[a_{t-1}] q(s_{t-1})`` (:meth:`POMDP.predict_states`);
   with MMP the prior of the window's first step (``D`` until the window is full, then the window's first
   marginal propagated under the action that leaves it, as pymdp JAX's ``rollout``);
2. :meth:`Agent.infer_states`: fixed-point iteration at this step, or MMP over the window;
3. :meth:`Agent.infer_policies`: ``neg_efe`` of every policy and ``q(pi) = softmax(gamma neg_efe + ln E)``,
   or, with a ``planner``, the planner's :class:`~planners.protocol.Plan`;
4. online learning, as pymdp JAX with fixed-point iteration: ``pA`` from this step's outcome and belief,
   ``pB`` from the previous and this step's beliefs under the action between them (not at a trial's first
   step); with MMP too (pymdp JAX then learns from the whole window, which is not reproduced);
5. :meth:`Agent.sample_action`: the action of each factor, ``(num_factors,)`` int64.

``pD`` is learnt at :meth:`Agent.reset`, from the belief about the trial's first step (legacy pymdp's
``update_D`` at the end of a trial); the JAX Agent learns no ``D`` online.

Defaults are pymdp JAX's ``Agent`` (``gamma = alpha = 1``, deterministic choice of the first action of
the most probable policy, fixed-point iteration with 16 iterations, one-step policies);
:meth:`Agent.like_pymdp_jax` and :meth:`Agent.like_pymdp_legacy` take the keyword arguments of either
pymdp Agent and give that Agent's defaults, including its numerical conventions
(:mod:`models.pomdp.conventions`).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from aifgraph.planners.random import RandomPlanner

from .conventions import PYMDP_JAX, PYMDP_LEGACY, Conventions
from .model import POMDP, _positive_int
from .planning_model import POMDPPlanningModel
from .policies import MODES, SELECTIONS, check_policies, construct_policies

INFERENCE = ("fpi", "mmp")

JAX_DEFAULTS = dict(
    policy_len=1, gamma=1.0, alpha=1.0, action_selection="deterministic", sampling_mode="full",
    inference_algo="fpi", num_iter=16, inference_horizon=None,
)
"""pymdp 1.0 ``pymdp.agent.Agent``'s defaults for the options an :class:`Agent` shares."""

LEGACY_DEFAULTS = dict(
    policy_len=1, gamma=16.0, alpha=16.0, action_selection="deterministic", sampling_mode="marginal",
    inference_algo="fpi", num_iter=10, inference_horizon=1,
)
"""``pymdp.legacy.agent.Agent``'s defaults (its ``"VANILLA"`` inference is fixed-point iteration)."""

JAX_MODEL_KEYS = ("A", "B", "C", "D", "E", "pA", "pB", "A_dependencies", "B_dependencies")
LEGACY_MODEL_KEYS = ("A", "B", "C", "D", "E", "pA", "pB", "pD", "A_factor_list", "B_factor_list")


class Agent:
    """An active-inference agent around a POMDP (see the module docstring for one step).

    Args:
        model: the :class:`~models.pomdp.model.POMDP` (its matrices are learnt in place).
        policies: ``(num_policies, policy_len, num_factors)`` actions (pymdp's layout); default every
            combination over ``policy_len`` steps (:func:`~models.pomdp.policies.construct_policies`).
        policy_len: steps per policy when ``policies`` is None.
        gamma: policy precision. alpha: action precision of stochastic selection.
        action_selection: ``"deterministic"`` or ``"stochastic"``. With a planner, deterministic takes
            the most probable action of the plan's ``action_probabilities`` (the lowest index on a tie),
            stochastic the planner's own draw (sharpened by the planner's ``alpha``, not this one); a
            :class:`~planners.random.RandomPlanner` has no most probable action and needs stochastic.
        sampling_mode: ``"full"`` (first action of the chosen policy) or ``"marginal"`` (per factor,
            from the marginal over first actions).
        inference_algo: ``"fpi"`` (one step) or ``"mmp"`` (marginal message passing over a window).
        num_iter: iterations of either; tau, tolerance: MMP's step size and stopping tolerance.
        inference_horizon: MMP's window, in observations (None: the whole trial; pymdp JAX's ``rollout``
            caps a missing horizon at 32 steps).
        use_utility, use_states_info_gain, use_param_info_gain: the terms of ``neg_efe``.
        learn_A: learn ``pA``: False, True (every modality) or the list of modalities to learn.
        learn_B, learn_D: learn ``pB`` / ``pD``: False, True (every factor) or the list of factors.
        lr_pA, lr_pB, lr_pD: learning rates.
        planner: a planner of :mod:`planners` (``plan(model, belief, allowed, rng) -> Plan``) that
            chooses the action instead of the policy set; it sees the model through
            :class:`~models.pomdp.planning_model.POMDPPlanningModel` (several factors: their beliefs side
            by side and joint actions; the max-product planner searches their joint states).
        rng: a ``numpy.random.Generator`` or a seed; needed for stochastic selection and planners.
    """

    def __init__(
        self,
        model: POMDP,
        policies=None,
        *,
        policy_len: int = JAX_DEFAULTS["policy_len"],
        gamma: float = JAX_DEFAULTS["gamma"],
        alpha: float = JAX_DEFAULTS["alpha"],
        action_selection: str = JAX_DEFAULTS["action_selection"],
        sampling_mode: str = JAX_DEFAULTS["sampling_mode"],
        inference_algo: str = JAX_DEFAULTS["inference_algo"],
        num_iter: int = JAX_DEFAULTS["num_iter"],
        inference_horizon: int | None = JAX_DEFAULTS["inference_horizon"],
        tau: float = 1.0,
        tolerance: float = 0.0,
        use_utility: bool = True,
        use_states_info_gain: bool = True,
        use_param_info_gain: bool = False,
        learn_A=False,
        learn_B=False,
        learn_D=False,
        lr_pA: float = 1.0,
        lr_pB: float = 1.0,
        lr_pD: float = 1.0,
        planner=None,
        rng: np.random.Generator | int | None = None,
    ):
        if not isinstance(model, POMDP):
            raise TypeError(f"model must be a POMDP, got {type(model).__name__}")
        self.model = model
        if policies is None:
            policies = construct_policies(model.num_controls, _positive_int(policy_len, "policy_len"))
        self.policies = check_policies(policies, model.num_controls)
        self.gamma = _finite(gamma, "gamma")
        self.alpha = _finite(alpha, "alpha")
        self.action_selection = _choice(action_selection, SELECTIONS, "action_selection")
        self.sampling_mode = _choice(sampling_mode, MODES, "sampling_mode")
        self.inference_algo = _choice(inference_algo, INFERENCE, "inference_algo")
        self.num_iter = _positive_int(num_iter, "num_iter")
        self.inference_horizon = None if inference_horizon is None else _positive_int(inference_horizon, "inference_horizon")
        self.tau = float(tau)
        self.tolerance = float(tolerance)
        self.terms = {"use_utility": bool(use_utility), "use_states_info_gain": bool(use_states_info_gain),
                      "use_param_info_gain": bool(use_param_info_gain)}
        self.learn_A = _learnt(learn_A, model.num_modalities, "learn_A", model.pA, "pA")
        self.learn_B = _learnt(learn_B, model.num_factors, "learn_B", model.pB, "pB")
        self.learn_D = _learnt(learn_D, model.num_factors, "learn_D", model.pD, "pD")
        self.lr_pA, self.lr_pB, self.lr_pD = float(lr_pA), float(lr_pB), float(lr_pD)
        if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
            rng = np.random.default_rng(int(rng))
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator or an int seed, got {type(rng).__name__}")
        if rng is None and (action_selection == "stochastic" or planner is not None):
            raise ValueError("stochastic action selection and planners draw actions: give rng (a Generator or a seed)")
        self.rng = rng
        self.planner = planner
        if isinstance(planner, RandomPlanner) and action_selection == "deterministic":
            raise ValueError("a RandomPlanner draws uniformly, so deterministic selection would always take the "
                             "lowest action: pass action_selection='stochastic'")
        if planner is not None:
            POMDPPlanningModel(model, **self.terms, num_iter=self.num_iter)  # refuses a model the planners cannot see
        self.reset()

    # ------------------------------------------------------------------ presets

    @classmethod
    def like_pymdp_jax(cls, model: POMDP | None = None, **kwargs) -> "Agent":
        """An agent whose defaults are pymdp JAX's ``Agent`` (:data:`JAX_DEFAULTS`, :data:`PYMDP_JAX`).

        Args:
            model: a POMDP with the JAX conventions; or None, and the model's arrays among ``kwargs``
                as ``pymdp.agent.Agent`` takes them (``A, B, C, D, E, pA, pB, A_dependencies,
                B_dependencies``; without ``C``, JAX's default ``C[m] = 1 / num_obs[m]``), and optionally
                ``dtype`` (what the model computes in, :class:`~models.pomdp.model.POMDP`; float64 by default).
            kwargs: :class:`Agent`'s options, overriding the defaults; also ``batch_size=1`` (pymdp's
                default: one agent, its arrays without a batch axis); a batch of several agents is not
                supported yet and is refused.
        """
        batch_size = kwargs.pop("batch_size", 1)
        if isinstance(batch_size, (bool, np.bool_)) or batch_size != 1:
            raise ValueError(f"batch_size={batch_size!r} is not supported yet: an Agent is one agent (batch_size=1, "
                             f"its arrays without pymdp's batch axis); for several, build one Agent each")
        return cls._preset(model, kwargs, JAX_DEFAULTS, JAX_MODEL_KEYS, PYMDP_JAX, "jax")

    @classmethod
    def like_pymdp_legacy(cls, model: POMDP | None = None, **kwargs) -> "Agent":
        """An agent whose defaults are ``pymdp.legacy.agent.Agent``'s (:data:`LEGACY_DEFAULTS`, :data:`PYMDP_LEGACY`).

        Args:
            model: a POMDP with the legacy conventions; or None, and the model's arrays among ``kwargs``
                as the legacy Agent takes them (``A, B, C, D, E, pA, pB, pD, A_factor_list,
                B_factor_list``; ``C`` time-varying as ``(num_obs, T)``), and optionally ``dtype``.
            kwargs: :class:`Agent`'s options; also the legacy names ``inference_algo="VANILLA"``,
                ``modalities_to_learn`` and ``factors_to_learn`` (``"all"`` or a list: which modalities
                ``learn_A=True`` learns, which factors ``learn_B=True`` and ``learn_D=True`` learn; as in
                legacy pymdp, they turn no learning on by themselves).

        As the legacy Agent does, given ``pA`` (``pB``) it starts from ``A`` (``B``) = the counts normalised
        over their first axis, in place of the ``A`` (``B``) it was given.

        The legacy Agent's fixed-point iteration stops once the free energy changes by less than
        ``dF_tol``; this one runs ``num_iter`` iterations (equal with one factor, where one is exact).
        Its MMP (``run_mmp_factorized``, per policy) is not reproduced: ``"MMP"`` is refused.
        """
        algo = kwargs.get("inference_algo")
        if algo == "VANILLA":
            kwargs["inference_algo"] = "fpi"
        elif algo == "MMP":
            raise ValueError("the legacy Agent's MMP (run_mmp_factorized, one solution per policy) is not reproduced; "
                             "inference_algo='mmp' is pymdp JAX's and SPM's fixed point")
        for legacy_name, names in (("modalities_to_learn", ("learn_A",)), ("factors_to_learn", ("learn_B", "learn_D"))):
            if legacy_name in kwargs:
                chosen = kwargs.pop(legacy_name)
                for name in names:
                    if kwargs.get(name):
                        kwargs[name] = True if chosen == "all" else list(chosen)
        return cls._preset(model, kwargs, LEGACY_DEFAULTS, LEGACY_MODEL_KEYS, PYMDP_LEGACY, "legacy")

    @classmethod
    def _preset(cls, model, kwargs, defaults, model_keys, conventions: Conventions, api: str) -> "Agent":
        arrays = {key: kwargs.pop(key) for key in model_keys if key in kwargs}
        dtype = kwargs.pop("dtype", None)
        if dtype is not None and model is not None:
            raise ValueError("dtype is the POMDP's: build the POMDP with dtype=, or give its arrays instead")
        if model is None:
            if "A" not in arrays or "B" not in arrays:
                raise ValueError(f"give a POMDP or the pymdp {api} Agent's arrays (at least A and B)")
            if api == "legacy":
                arrays.setdefault("A_factor_list", None)  # marks the arrays as legacy's for from_pymdp
                # the legacy Agent starts from A = pA and B = pB normalised over their first axis,
                # whatever A and B it was given (its reset())
                for table, counts in (("A", "pA"), ("B", "pB")):
                    if arrays.get(counts) is not None:
                        arrays[table] = [_normalised_counts(p, counts, i) for i, p in enumerate(arrays[counts])]
            elif arrays.get("C") is None:
                arrays["C"] = [np.full(np.shape(a)[0], 1.0 / np.shape(a)[0]) for a in arrays["A"]]
            model = POMDP.from_pymdp(arrays, conventions=conventions, dtype=np.float64 if dtype is None else dtype)
        elif arrays:
            raise ValueError(f"give either a POMDP or its arrays, not both (got {sorted(arrays)})")
        elif not isinstance(model, POMDP):
            raise TypeError(f"model must be a POMDP, got {type(model).__name__}")
        elif model.conventions != conventions:
            raise ValueError(f"the model's conventions are not pymdp {api}'s: build it with "
                             f"conventions={'PYMDP_JAX' if api == 'jax' else 'PYMDP_LEGACY'}")
        return cls(model, **{**defaults, **kwargs})

    # ------------------------------------------------------------------ the loop

    def reset(self) -> None:
        """Start a new trial: forget the beliefs, actions and window (after learning ``pD`` if asked)."""
        if self.learn_D and getattr(self, "_initial_belief", None) is not None:
            self.model.update_D(self._initial_belief, lr=self.lr_pD, factors=self.learn_D)
        self.qs: list[np.ndarray] | None = None
        self.prior: list[np.ndarray] = [d.copy() for d in self.model.D]
        self.q_pi: np.ndarray | None = None
        self.neg_efe: np.ndarray | None = None
        self.plan = None
        self._planned_action: np.ndarray | None = None
        self.action: np.ndarray | None = None
        self.actions: list[np.ndarray] = []
        self.t = 0
        self._initial_belief: list[np.ndarray] | None = None
        horizon = self.inference_horizon
        self._window_obs: deque = deque(maxlen=horizon)
        self._window_actions: deque = deque(maxlen=None if horizon is None else horizon - 1)
        self._window_qs: list[np.ndarray] | None = None
        self._pending_obs: list[int] | None = None

    def step(self, observation) -> np.ndarray:
        """One perception-action step: infer the states, score the policies, learn, choose (learning
        happens here, not in the three methods called on their own).

        Args:
            observation: one outcome index per modality.

        Returns:
            The action of each factor, ``(num_factors,)`` int64 (also in :attr:`action`).
        """
        previous = self.qs
        self.infer_states(observation)
        self.infer_policies()
        self._learn(observation, previous)
        return self.sample_action()

    def infer_states(self, observation) -> list[np.ndarray]:
        """The posterior over the current state, one ``(num_states[f],)`` array per factor (:attr:`qs`).

        Fixed-point iteration from :attr:`prior`, the prior of this step; or MMP over the window, where
        :attr:`prior` is the prior of the window's first step (the window's marginals are in
        :attr:`window_qs`).
        """
        obs = self.model._outcome_indices(observation)
        if self.inference_algo == "fpi":
            self.qs = self.model.infer_states(obs, prior=self.prior, num_iter=self.num_iter)
            if self.t == 0:
                self._initial_belief = self.qs
            return self.qs
        window = list(self._window_obs) + [obs]
        window = window[-self.inference_horizon:] if self.inference_horizon else window
        sequences = [np.array(column, dtype=np.int64) for column in zip(*window)]
        past = np.array(self._window_actions, dtype=np.int64).reshape(len(self._window_actions), self.model.num_factors)
        self._window_qs = self.model.infer_states(
            sequences, prior=self.prior, method="mmp", num_iter=self.num_iter, past_actions=past,
            tau=self.tau, tolerance=self.tolerance,
        )
        self._pending_obs = obs
        self.qs = [q[-1] for q in self._window_qs]
        if len(window) == self.t + 1:  # the window still starts at the trial's first step
            self._initial_belief = [q[0] for q in self._window_qs]
        return self.qs

    def infer_policies(self):
        """Score the policies from :attr:`qs`: ``(q_pi, neg_efe)``, each ``(num_policies,)`` (pymdp's).

        With a planner, the planner's :class:`~planners.protocol.Plan` instead (also in :attr:`plan`), its
        action the most probable one under deterministic selection (``action_selection``).
        """
        if self.qs is None:
            raise ValueError("infer_policies needs beliefs: call infer_states (or step) first")
        if self.planner is not None:
            view = POMDPPlanningModel(self.model, **self.terms, num_iter=self.num_iter)  # built per plan: the model may have learnt
            allowed = np.ones(view.num_actions, dtype=bool)
            self.plan = self.planner.plan(view, np.concatenate(self.qs), allowed, self.rng)
            if self.action_selection == "deterministic":
                self.plan = replace(self.plan, action=int(np.argmax(self.plan.action_probabilities)))
            self._planned_action = view.factor_actions(self.plan.action)
            return self.plan
        self.q_pi, self.neg_efe = self.model.infer_policies(self.qs, self.policies, gamma=self.gamma, **self.terms)
        return self.q_pi, self.neg_efe

    def sample_action(self) -> np.ndarray:
        """The action of each factor from the last :meth:`infer_policies`, ``(num_factors,)``; advances time."""
        if self.planner is not None:
            if self.plan is None:
                raise ValueError("sample_action needs a plan: call infer_policies (or step) first")
            action = self._planned_action
        else:
            if self.q_pi is None:
                raise ValueError("sample_action needs q_pi: call infer_policies (or step) first")
            action = self.model.sample_action(self.q_pi, self.policies, mode=self.sampling_mode,
                                              selection=self.action_selection, alpha=self.alpha, rng=self.rng)
        self._advance(action)
        return action

    @property
    def window_qs(self) -> list[np.ndarray] | None:
        """MMP: the marginals over the window, one ``(T, num_states[f])`` array per factor; else None."""
        return self._window_qs

    # ------------------------------------------------------------------ internals

    def _learn(self, observation, previous: list[np.ndarray] | None) -> None:
        if self.learn_A:
            self.model.update_A(observation, self.qs, lr=self.lr_pA, modalities=self.learn_A)
        if self.learn_B and previous is not None and self.action is not None:
            self.model.update_B(self.qs, previous, self.action, lr=self.lr_pB, factors=self.learn_B)

    def _advance(self, action: np.ndarray) -> None:
        """Record ``action`` and set the next step's :attr:`prior` (with MMP: of the next window's first step)."""
        if self.inference_algo == "fpi":
            self.prior = self.model.predict_states(self.qs, action)
        else:
            self._window_obs.append(self._pending_obs)
            if len(self._window_obs) == self._window_obs.maxlen:
                # the next window drops its first step: its prior moves on by the action that leaves it
                leaving = self._window_actions[0] if self._window_actions else action
                self.prior = self.model.predict_states([q[0] for q in self._window_qs], leaving)
            self._window_actions.append(action)
        self.action = action
        self.actions.append(action)
        self.t += 1


def _learnt(value, count: int, name: str, counts, counts_name: str) -> list[int] | None:
    """A learning switch as the list of modalities / factors to learn, or None (no learning)."""
    if value is False or value is None:
        return None
    if value is True:
        chosen = list(range(count))
    elif isinstance(value, (Sequence, np.ndarray)) and not isinstance(value, str):
        chosen = [int(i) for i in value]
        bad = [i for i in chosen if not 0 <= i < count]
        if bad or len(set(chosen)) != len(chosen) or not chosen:
            raise ValueError(f"{name} must be True, False or distinct indices in 0..{count - 1}, got {value!r}")
    else:
        raise TypeError(f"{name} must be True, False or a list of indices, got {value!r}")
    if counts is None:
        raise ValueError(f"{name} needs Dirichlet counts: build the model with {counts_name}=")
    return chosen


def _choice(value: str, options: tuple[str, ...], name: str) -> str:
    if value not in options:
        raise ValueError(f"{name} must be one of {options}, got {value!r}")
    return value


def _finite(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or not np.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)



def _normalised_counts(counts, name: str, index: int) -> np.ndarray:
    """``counts / counts.sum(axis=0)``: legacy pymdp's ``norm_dist`` of Dirichlet counts ``name[index]``."""
    counts = np.asarray(counts, dtype=np.float64)
    totals = counts.sum(axis=0, keepdims=True)
    if not np.all(np.isfinite(counts)) or np.any(counts < 0) or np.any(totals <= 0):
        raise ValueError(f"{name}[{index}] must be finite, non-negative counts with a positive sum over "
                         f"its first axis")
    return counts / totals

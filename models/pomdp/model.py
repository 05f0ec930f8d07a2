"""The discrete POMDP in pymdp's vocabulary, stored as factors of a growable factor graph.

Matrices (plain numpy arrays in lists, linear space unless said otherwise):

- ``A[m]``: ``(num_obs[m], *[num_states[f] for f in A_dependencies[m]])``, ``P(o_m | s)``; columns
  (axis 0) sum to 1.
- ``B[f]``: ``(num_states[f], *[num_states[d] for d in B_dependencies[f]], num_controls[f])``,
  ``P(s_f,t+1 | s_t, a_f)``, pymdp's ``B[next, prev, *parents, action]``; columns sum to 1.
- ``C[m]``: ``(num_obs[m],)`` log-preferences, or ``(T, num_obs[m])`` with row ``t`` for policy step
  ``t`` (pymdp JAX's layout; legacy pymdp's is the transpose, read with ``C_layout="legacy"``).
- ``D[f]``: ``(num_states[f],)`` prior over the initial state.
- ``E``: ``(num_policies,)`` prior over policies (uniform when None).
- ``pA``, ``pB``, ``pD``: Dirichlet counts shaped like ``A``, ``B``, ``D``.
- ``A_dependencies[m]``: the state factors modality ``m`` reads (default: all);
  ``B_dependencies[f]``: the state factors factor ``f``'s next state depends on (default ``[f]``).

Graph: one variable per state factor (``s[f]``), modality (``o[m]``) and control factor (``u[f]``);
``A[m]`` is the conditional factor ``P(o[m] | s[deps])``, ``B[f]`` is ``P(s[f] | s[deps], u[f])`` (the
state variable appears both as child and parent, so growing it pads both axes), ``D[f]`` is
``P(s[f])``. Dirichlet counts live in the factors; growth goes through :meth:`FactorGraph.grow`.

Planner protocol (what a tree-search planner needs, each for a batch of beliefs ``(N, num_states[f])``
per factor): :meth:`POMDP.predict_states` (a belief under an action), :meth:`POMDP.predict_obs`
(its outcomes), :meth:`POMDP.score_beliefs` (the step's ``neg_efe`` from the predicted beliefs),
:meth:`POMDP.step_neg_efe` (predict and score in one call, ``pB`` novelty included) and
:meth:`POMDP.infer_states` with ``prior=`` (the belief after an outcome). :meth:`POMDP.neg_efe` of a
policy is the sum of its steps.

The arrays the hot path multiplies with are derived from the factors and cached
(:mod:`models.pomdp.tables`); every method that changes a matrix drops the caches it invalidates.
Change the matrices through the model's methods, not through the graph directly.
"""

from __future__ import annotations

import functools
import operator

import numpy as np

from aifgraph.factorgraph import FactorGraph, normalise_columns
from aifgraph.planners.prefix_tree import PrefixTree

from . import efe, inference, policies as policy_lib, prediction
from .conventions import PYMDP_JAX, PYMDP_LEGACY, Conventions
from .efe import EFETerms
from .tables import ObservationTables, TransitionTables
from .pymdp_convert import arrays_from_pymdp
from .validation import (
    SUM_TOLERANCE,
    as_array_list,
    as_real_array,
    check_counts,
    check_dependencies,
    check_likelihoods,
    check_policy_prior,
    check_preferences,
    check_priors,
    check_transitions,
    sum_tolerance,
)

POLICY_TREE_CACHE_SIZE = 16
"""How many distinct policy arrays keep their prefix tree cached."""


class POMDP:
    """A discrete POMDP with pymdp's matrices, on a :class:`~factorgraph.graph.FactorGraph`.

    Args:
        A, B: the likelihoods and transitions (see the module docstring for shapes).
        C: log-preferences per modality; default zeros.
        C_layout: the layout of a time-varying ``C[m]``: ``"jax"`` ``(T, num_obs[m])``, ``"legacy"``
            ``(num_obs[m], T)``; None (default): ``(T, num_obs[m])``, and a square ``C[m]`` (``T ==
            num_obs[m]``), which would read either way, is refused until the layout is said.
        D: initial-state priors; default uniform (or the normalised ``pD`` when given).
        E: policy prior, ``(num_policies,)``; default uniform.
        pA, pB, pD: Dirichlet counts (all modalities / factors, or None).
        A_dependencies, B_dependencies: dependency lists (pymdp's; defaults as in pymdp).
        normalise: if False (default), ``A``, ``B``, ``D`` and ``E`` must be normalised (within
            :func:`~models.pomdp.validation.sum_tolerance` of their values' float type: 1e-8 in
            float64, the column's length times 1.2e-7 in float32, also for a float64 array whose entries
            are all float32 values, such as pymdp's float32 arrays cast to float64); if True they are
            normalised. The matrices and counts are stored (and learnt) in float64; input of float32
            values is renormalised in float64.
        conventions: numerical conventions (:mod:`models.pomdp.conventions`); default pymdp JAX's.
        dtype: what the model computes in, ``numpy.float64`` (default) or ``numpy.float32``: the tables
            that inference, prediction and scoring multiply with are this dtype's copies of the stored
            matrices, beliefs are taken and returned in it, and accepted within
            :func:`~models.pomdp.validation.sum_tolerance` of it.
    """

    def __init__(
        self,
        A,
        B,
        C=None,
        D=None,
        E=None,
        pA=None,
        pB=None,
        pD=None,
        A_dependencies=None,
        B_dependencies=None,
        *,
        C_layout: str | None = None,
        normalise: bool = False,
        conventions: Conventions = PYMDP_JAX,
        dtype=np.float64,
    ):
        self._dtype = _compute_dtype(dtype)
        if not isinstance(conventions, Conventions):
            raise TypeError(f"conventions must be a Conventions, got {type(conventions).__name__}")
        B = as_array_list(B, "B", "state factor", keep_precision=True)
        B_dependencies = check_dependencies(
            [[f] for f in range(len(B))] if B_dependencies is None else B_dependencies,
            "B_dependencies", len(B), len(B), "factor",
        )
        B = check_transitions(B, B_dependencies, normalise)
        num_states = [b.shape[0] for b in B]
        A = as_array_list(A, "A", "modality", keep_precision=True)
        A_dependencies = check_dependencies(
            [list(range(len(B))) for _ in A] if A_dependencies is None else A_dependencies,
            "A_dependencies", len(A), len(B), "modality",
        )
        A = check_likelihoods(A, A_dependencies, num_states, normalise)
        num_obs = [a.shape[0] for a in A]
        pA = None if pA is None else check_counts(pA, "pA", A)
        pB = None if pB is None else check_counts(pB, "pB", B)
        pD = None if pD is None else check_counts(pD, "pD", [np.zeros(n) for n in num_states])
        if D is None:
            D = [np.full(n, 1.0 / n) for n in num_states] if pD is None else [normalise_columns(p) for p in pD]
        else:
            D = check_priors(D, num_states, normalise)
        self._C = [np.zeros(o) for o in num_obs] if C is None else check_preferences(C, num_obs, C_layout)
        self._E = None if E is None else check_policy_prior(E, normalise)

        self._build_graph(A, B, D, pA, pB, pD, A_dependencies, B_dependencies)
        self._A_dependencies = A_dependencies
        self._B_dependencies = B_dependencies
        # Factors whose table is not the normalised counts get their whole table renormalised at the
        # first update, as pymdp replaces A (B, D) by the expected counts after every update.
        self._pending_full_renormalisation = {
            factor.name
            for factor in self._A + self._B + self._D
            if factor.counts is not None and not np.allclose(factor.table, normalise_columns(factor.counts), atol=SUM_TOLERANCE)
        }
        self._conventions = conventions
        self._observation_tables: ObservationTables | None = None
        self._transition_tables: TransitionTables | None = None
        self._log_D: list[np.ndarray] | None = None
        self._trees: dict[tuple, PrefixTree] = {}

    def _build_graph(self, A, B, D, pA, pB, pD, A_dependencies, B_dependencies) -> None:
        """Variables ``s[f]``, ``u[f]``, ``o[m]`` and the conditional factors ``A[m]``, ``B[f]``, ``D[f]``."""
        self.graph = FactorGraph()
        self._states = [self.graph.add_variable(f"s[{f}]", b.shape[0]) for f, b in enumerate(B)]
        self._controls = [self.graph.add_variable(f"u[{f}]", b.shape[-1]) for f, b in enumerate(B)]
        self._outcomes = [self.graph.add_variable(f"o[{m}]", a.shape[0]) for m, a in enumerate(A)]
        counts = lambda values, i: None if values is None else values[i]  # noqa: E731
        self._A = [
            self.graph.add_conditional(
                self._outcomes[m], [self._states[d] for d in deps], a, counts(pA, m), name=f"A[{m}]"
            )
            for m, (a, deps) in enumerate(zip(A, A_dependencies))
        ]
        self._B = [
            self.graph.add_conditional(
                self._states[f],
                [self._states[d] for d in deps] + [self._controls[f]],
                b,
                counts(pB, f),
                name=f"B[{f}]",
            )
            for f, (b, deps) in enumerate(zip(B, B_dependencies))
        ]
        self._D = [
            self.graph.add_conditional(self._states[f], [], d, counts(pD, f), name=f"D[{f}]") for f, d in enumerate(D)
        ]

    # ------------------------------------------------------------------ dimensions and matrices

    @property
    def num_factors(self) -> int:
        return len(self._states)

    @property
    def num_modalities(self) -> int:
        return len(self._outcomes)

    @property
    def num_states(self) -> list[int]:
        return [v.num_states for v in self._states]

    @property
    def num_obs(self) -> list[int]:
        return [v.num_states for v in self._outcomes]

    @property
    def num_controls(self) -> list[int]:
        return [v.num_states for v in self._controls]

    @property
    def A_dependencies(self) -> list[list[int]]:
        return [list(d) for d in self._A_dependencies]

    @property
    def B_dependencies(self) -> list[list[int]]:
        return [list(d) for d in self._B_dependencies]

    @property
    def A(self) -> list[np.ndarray]:
        """Read-only views of ``A[m]``."""
        return [_read_only(f.table) for f in self._A]

    @property
    def B(self) -> list[np.ndarray]:
        """Read-only views of ``B[f]``."""
        return [_read_only(f.table) for f in self._B]

    @property
    def D(self) -> list[np.ndarray]:
        """Read-only views of ``D[f]``."""
        return [_read_only(f.table) for f in self._D]

    @property
    def C(self) -> list[np.ndarray]:
        """Read-only views of ``C[m]``."""
        return [_read_only(c) for c in self._C]

    @property
    def E(self) -> np.ndarray | None:
        """Read-only view of ``E``, or None (uniform)."""
        return None if self._E is None else _read_only(self._E)

    @property
    def pA(self) -> list[np.ndarray] | None:
        return _counts_of(self._A)

    @property
    def pB(self) -> list[np.ndarray] | None:
        return _counts_of(self._B)

    @property
    def pD(self) -> list[np.ndarray] | None:
        return _counts_of(self._D)

    @property
    def dtype(self) -> np.dtype:
        """What the model computes in (``float64`` or ``float32``)."""
        return self._dtype

    @property
    def conventions(self) -> Conventions:
        """The numerical conventions; setting them drops every cached table."""
        return self._conventions

    @conventions.setter
    def conventions(self, value: Conventions) -> None:
        if not isinstance(value, Conventions):
            raise TypeError(f"conventions must be a Conventions, got {type(value).__name__}")
        self._conventions = value
        self._invalidate(observations=True, transitions=True, priors=True)

    def __repr__(self) -> str:
        return (
            f"POMDP(num_states={self.num_states}, num_obs={self.num_obs}, num_controls={self.num_controls}, "
            f"A_dependencies={self._A_dependencies}, B_dependencies={self._B_dependencies})"
        )

    # ------------------------------------------------------------------ state inference

    def infer_states(
        self,
        obs,
        prior=None,
        method: str = "fpi",
        num_iter: int = 16,
        *,
        past_actions=None,
        tau: float = 1.0,
        tolerance: float = 0.0,
    ) -> list[np.ndarray]:
        """Posterior over hidden states (:mod:`models.pomdp.inference`).

        Args:
            obs: ``"fpi"``: one outcome index per modality. ``"mmp"``: one sequence of ``T`` outcome
                indices per modality (the window, oldest first).
            prior: prior over the states (``"fpi"``) or over the first state of the window
                (``"mmp"``), one ``(num_states[f],)`` array per factor; default ``D``.
            method: ``"fpi"`` (one step, fixed-point iteration) or ``"mmp"`` (marginal message
                passing over the window).
            num_iter: iterations (``"fpi"`` with one factor is exact and ignores it).
            past_actions: ``"mmp"``: ``(T - 1, num_factors)`` actions between the window's steps.
            tau: ``"mmp"`` step size in log space (1: plain fixed-point iteration, as pymdp JAX).
            tolerance: ``"mmp"`` stops once no marginal entry changes by more than this.

        Returns:
            One array per factor: ``(num_states[f],)`` for ``"fpi"``, ``(T, num_states[f])`` for
            ``"mmp"``.
        """
        num_iter = _positive_int(num_iter, "num_iter")
        if not (np.isfinite(tau) and tau > 0):
            raise ValueError(f"tau must be finite and > 0, got {tau!r}")
        if not (np.isfinite(tolerance) and tolerance >= 0):
            raise ValueError(f"tolerance must be finite and >= 0, got {tolerance!r}")
        if method == "fpi":
            log_A = self._observations().log_A
            log_likelihood = [log_A[m][o : o + 1] for m, o in enumerate(self._outcome_indices(obs))]
            return inference.fixed_point_iteration(
                log_likelihood, self._A_dependencies, self._log_prior(prior), num_iter
            )
        if method == "mmp":
            outcomes = self._outcome_sequences(obs)
            actions = self._action_sequence(past_actions, outcomes.shape[1] - 1)
            tables = self._transitions()
            transitions = [tables.action_major[f][actions[:, f]] for f in range(self.num_factors)]
            return inference.marginal_message_passing(
                self._log_likelihood(outcomes),
                transitions,
                self._A_dependencies,
                self._B_dependencies,
                self._log_prior(prior),
                num_iter,
                float(tau),
                float(tolerance),
                self._conventions.log,
                self._conventions.mmp_likelihood,
            )
        raise ValueError(f"method must be 'fpi' or 'mmp', got {method!r}")

    def infer_states_batch(self, obs, prior, num_iter: int = 16) -> list[np.ndarray]:
        """Fixed-point iteration for ``N`` independent steps at once (as :meth:`infer_states` with ``"fpi"``).

        Args:
            obs: ``(N, num_modalities)`` outcome indices, row ``i`` the outcomes of step ``i``.
            prior: one ``(N, num_states[f])`` array per factor, row ``i`` the prior of step ``i``.
            num_iter: iterations (one factor is exact and ignores it).

        Returns:
            One ``(N, num_states[f])`` array of posteriors per factor.
        """
        num_iter = _positive_int(num_iter, "num_iter")
        priors = self._check_beliefs(prior, "prior", batched=True)
        outcomes = np.asarray(obs)
        if outcomes.shape != (priors[0].shape[0], self.num_modalities) or outcomes.dtype.kind not in "iu":
            raise ValueError(f"obs must be ({priors[0].shape[0]}, {self.num_modalities}) integer outcome indices, "
                             f"got {outcomes.dtype} {outcomes.shape}")
        if outcomes.size and ((outcomes < 0) | (outcomes >= np.array(self.num_obs))).any():
            raise ValueError(f"obs has an outcome out of range (num_obs = {self.num_obs})")
        log_prior = [self._conventions.log.log(p) for p in priors]
        return inference.fixed_point_iteration(self._log_likelihood(outcomes.T), self._A_dependencies, log_prior,
                                               num_iter)

    def vfe(self, qs, obs, prior=None, past_actions=None) -> float:
        """Variational free energy of beliefs given observations (pymdp's ``calc_vfe``).

        Args:
            qs: one step: one ``(num_states[f],)`` belief per factor, ``obs`` one index per modality;
                a window: one ``(T, num_states[f])`` array per factor, ``obs`` one sequence of ``T``
                indices per modality and ``past_actions`` ``(T - 1, num_factors)``.
            prior: prior over the (first) state, default ``D``.
        """
        if not self._is_batch(qs):
            outcomes = np.array(self._outcome_indices(obs))[:, None]
            beliefs = [q[None] for q in self._check_beliefs(qs, "qs", batched=False)]
        else:
            outcomes = self._outcome_sequences(obs)
            beliefs = self._check_beliefs(qs, "qs", batched=True)
            if beliefs[0].shape[0] != outcomes.shape[1]:
                raise ValueError(f"qs covers {beliefs[0].shape[0]} steps but obs has {outcomes.shape[1]}")
        num_steps = outcomes.shape[1]
        log_transitions = None
        if num_steps > 1:
            actions = self._action_sequence(past_actions, num_steps - 1)
            tables = self._transitions()
            log_transitions = [tables.log_action_major[f][actions[:, f]] for f in range(self.num_factors)]
        return inference.free_energy(
            beliefs,
            self._log_prior(prior),
            self._log_likelihood(outcomes),
            self._A_dependencies,
            self._conventions.log,
            log_transitions,
            self._B_dependencies,
        )

    # ------------------------------------------------------------------ prediction and scoring

    def predict_states(self, qs, action) -> list[np.ndarray]:
        """``q(s_t+1) = B[a] q(s_t)`` through ``B_dependencies``.

        Args:
            qs: one ``(num_states[f],)`` belief per factor, or a batch ``(N, num_states[f])``.
            action: ``(num_factors,)`` (or ``(N, num_factors)``) action indices.

        Returns:
            Predicted beliefs, batched like ``qs``.
        """
        beliefs, batched = self._as_batch(qs)
        actions = self._check_actions(action, beliefs[0].shape[0] if batched else None)
        predicted = prediction.predict_states(self._transitions(), beliefs, actions)
        return predicted if batched else [p[0] for p in predicted]

    def predict_obs(self, qs) -> list[np.ndarray]:
        """``q(o_m) = A[m] q(s)`` for every modality, batched like ``qs``."""
        beliefs, batched = self._as_batch(qs)
        predicted = prediction.predict_obs(self._observations(), beliefs)
        return predicted if batched else [p[0] for p in predicted]

    def step_neg_efe(
        self,
        qs,
        action,
        t: int = 0,
        *,
        use_utility: bool = True,
        use_states_info_gain: bool = True,
        use_param_info_gain: bool = False,
        states_info_gain: str = "per_modality",
    ) -> tuple[list[np.ndarray], np.ndarray]:
        """One policy step for a batch: predict under ``action``, then score (:mod:`models.pomdp.efe`).

        The planner protocol: a policy's ``neg_efe`` is the sum of its steps, each scored from the
        previous step's predicted beliefs.

        Args:
            qs: ``(N, num_states[f])`` beliefs before the step (or one unbatched belief).
            action: ``(N, num_factors)`` actions (or ``(num_factors,)``).
            t: the policy step (row of a time-varying ``C``).

        Returns:
            The predicted beliefs (batched like ``qs``) and ``neg_efe`` of the step, ``(N,)`` (a float
            for one unbatched belief).
        """
        terms = self._terms(use_utility, use_states_info_gain, use_param_info_gain, states_info_gain)
        beliefs, batched = self._as_batch(qs)
        actions = self._check_actions(action, beliefs[0].shape[0] if batched else None)
        parents = np.arange(actions.shape[0])
        predicted, score = efe.step(
            self._observations(), self._transitions(), beliefs, parents, actions, _step_index(t), terms
        )
        if batched:
            return predicted, score
        return [p[0] for p in predicted], float(score[0])

    def score_beliefs(
        self,
        qs,
        t: int = 0,
        *,
        use_utility: bool = True,
        use_states_info_gain: bool = True,
        use_param_info_gain: bool = False,
        states_info_gain: str = "per_modality",
    ):
        """The part of a step's ``neg_efe`` that predicted beliefs alone determine, for a batch.

        Utility, state information gain and the ``pA`` novelty of ``q(s_t)`` (the ``pB`` novelty also
        needs the previous beliefs and the action: :meth:`step_neg_efe` adds it).

        Args:
            qs: predicted beliefs, ``(N, num_states[f])`` per factor (or one unbatched belief).
            t: the policy step (row of a time-varying ``C``).

        Returns:
            ``(N,)`` (a float for one unbatched belief).
        """
        terms = self._terms(use_utility, use_states_info_gain, use_param_info_gain, states_info_gain)
        beliefs, batched = self._as_batch(qs)
        score = efe.score_beliefs(self._observations(), beliefs, _step_index(t), terms)
        return score if batched else float(score[0])

    def neg_efe(
        self,
        qs,
        policies,
        use_utility: bool = True,
        use_states_info_gain: bool = True,
        use_param_info_gain: bool = False,
        states_info_gain: str = "per_modality",
    ) -> np.ndarray:
        """Negative expected free energy of every policy, ``(num_policies,)``.

        Args:
            qs: current beliefs, one ``(num_states[f],)`` array per factor.
            policies: ``(num_policies, policy_len, num_factors)`` actions (pymdp's layout).
            use_utility, use_states_info_gain, use_param_info_gain: pymdp's flags.
            states_info_gain: ``"per_modality"`` (pymdp) or ``"joint"`` (mutual information over the
                joint outcome).
        """
        terms = self._terms(use_utility, use_states_info_gain, use_param_info_gain, states_info_gain)
        beliefs = self._check_beliefs(qs, "qs", batched=False)
        tree = self._policy_tree(policies)
        return efe.policy_neg_efe(self._observations(), self._transitions(), beliefs, tree, terms)

    def policy_posterior(self, neg_efe, gamma: float = 16.0) -> np.ndarray:
        """``q(pi) = softmax(gamma * neg_efe + ln E)``, ``(num_policies,)``."""
        neg_efe = as_real_array(neg_efe, "neg_efe")
        if neg_efe.ndim != 1:
            raise ValueError(f"neg_efe must have shape (num_policies,), got {neg_efe.shape}")
        return self._posterior(neg_efe, gamma)

    def infer_policies(self, qs, policies, gamma: float = 16.0, **terms) -> tuple[np.ndarray, np.ndarray]:
        """``(q_pi, neg_efe)`` as pymdp's ``infer_policies``; ``terms`` are :meth:`neg_efe`'s flags."""
        neg_efe = self.neg_efe(qs, policies, **terms)
        return self._posterior(neg_efe, gamma), neg_efe

    def _posterior(self, neg_efe: np.ndarray, gamma: float) -> np.ndarray:
        if self._E is not None and self._E.shape != neg_efe.shape:
            raise ValueError(f"E has {self._E.size} entries but neg_efe scores {neg_efe.size} policies")
        if not np.isfinite(gamma):
            raise ValueError(f"gamma must be finite, got {gamma}")
        return policy_lib.policy_posterior(neg_efe, float(gamma), self._E, self._conventions.log)

    def action_probabilities(self, q_pi, policies, mode: str = "marginal", alpha: float = 16.0) -> list[np.ndarray]:
        """The distributions a stochastic choice samples from (:func:`models.pomdp.policies.action_probabilities`)."""
        q_pi, array = self._check_posterior(q_pi, policies, mode)
        return policy_lib.action_probabilities(q_pi, array, self.num_controls, mode, float(alpha), self._conventions.log)

    def sample_action(
        self,
        q_pi,
        policies,
        mode: str = "marginal",
        selection: str = "deterministic",
        alpha: float = 16.0,
        rng: np.random.Generator | None = None,
    ) -> np.ndarray:
        """The action of each factor, ``(num_factors,)`` int64.

        Args:
            q_pi: posterior over ``policies``.
            policies: the policies ``q_pi`` is over.
            mode: ``"marginal"`` (most probable / sampled first action per factor, pymdp's
                ``sampling_mode="marginal"``) or ``"full"`` (first action of the chosen policy).
            selection: ``"deterministic"`` (argmax, lowest index on ties) or ``"stochastic"`` (sampled
                from ``softmax(alpha * ln p)`` with ``rng``), pymdp's ``action_selection``.
            alpha: action precision of stochastic selection.
            rng: a seeded ``numpy.random.Generator``; needed for ``"stochastic"``.
        """
        if selection not in policy_lib.SELECTIONS:
            raise ValueError(f"selection must be one of {policy_lib.SELECTIONS}, got {selection!r}")
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        q_pi, array = self._check_posterior(q_pi, policies, mode)
        return policy_lib.select_action(
            q_pi, array, self.num_controls, mode, selection, float(alpha), rng, self._conventions.log
        )

    # ------------------------------------------------------------------ learning

    def update_A(self, obs, qs, lr: float = 1.0, modalities=None) -> None:
        """``pA[m] += lr * onehot(o_m) (x) q(s_deps)`` for each modality learnt, then ``A[m] = normalised pA[m]``.

        Args:
            obs: one outcome index per modality.
            qs: one ``(num_states[f],)`` belief per factor.
            lr: learning rate.
            modalities: the modalities to learn (pymdp's ``modalities``); default all. The others keep
                ``pA[m]`` and ``A[m]``.

        With ``conventions.mask_learning`` the entries where ``A[m]`` is 0 are not updated (legacy).
        """
        self._require_counts(self._A, "update_A", "pA")
        outcomes = self._outcome_indices(obs)
        beliefs = self._check_beliefs(qs, "qs", batched=False)
        for m in _subset(modalities, self.num_modalities, "modalities"):
            factor = self._A[m]
            child = np.zeros(self.num_obs[m])
            child[outcomes[m]] = 1.0
            self._learn(factor, child, [beliefs[d] for d in self._A_dependencies[m]], lr, factor.table)
        self._invalidate(observations=True)

    def update_B(self, qs, qs_prev, action, lr: float = 1.0, factors=None) -> None:
        """``pB[f][..., a_f] += lr * q(s_f,t+1) (x) q(s_deps,t)`` for each factor learnt, then ``B[f] = normalised pB[f]``.

        Args:
            qs: beliefs after the transition; qs_prev: before it; action: ``(num_factors,)`` taken.
            lr: learning rate.
            factors: the factors to learn (pymdp's ``factors``); default all.
        """
        self._require_counts(self._B, "update_B", "pB")
        beliefs = self._check_beliefs(qs, "qs", batched=False)
        previous = self._check_beliefs(qs_prev, "qs_prev", batched=False)
        actions = self._check_actions(action, None)[0]
        for f in _subset(factors, self.num_factors, "factors"):
            factor = self._B[f]
            taken = np.zeros(self.num_controls[f])
            taken[actions[f]] = 1.0
            self._learn(factor, beliefs[f], [previous[d] for d in self._B_dependencies[f]] + [taken], lr, factor.table)
        self._invalidate(transitions=True)

    def update_D(self, qs, lr: float = 1.0, factors=None) -> None:
        """``pD[f] += lr * q(s_f,0)``, then ``D[f] = normalised pD[f]`` (legacy masks where ``pD`` is 0).

        ``factors``: the factors to learn (pymdp's ``factors``); default all.
        """
        self._require_counts(self._D, "update_D", "pD")
        beliefs = self._check_beliefs(qs, "qs", batched=False)
        for f in _subset(factors, self.num_factors, "factors"):
            factor = self._D[f]
            self._learn(factor, beliefs[f], [], lr, factor.counts)
        self._invalidate(priors=True)

    # ------------------------------------------------------------------ growth

    def grow_states(self, factor: int, k: int = 1, fill="zero") -> None:
        """Give state factor ``factor`` ``k`` more states, through :meth:`FactorGraph.grow`.

        Every matrix over the factor is padded: ``A[m]`` for the modalities that read it, ``B[factor]``
        (next and previous state), ``B[g]`` for the factors whose transitions depend on it, ``D[factor]``,
        and their counts.

        Args:
            factor: the state factor.
            k: number of new states.
            fill: ``"zero"`` (new states carry no mass: nothing predicts or emits them, and every
                belief over the old states is unchanged), ``"uniform"``, an array broadcastable to
                every new slab, or a dict by matrix name (``{"A[0]": "uniform", "B[0]": "zero"}``,
                missing names ``"zero"``); see :mod:`factorgraph.factor`. ``B[factor]`` holds the
                state on two axes and takes one fill for both.
        """
        f = _index(factor, self.num_factors, "factor")
        self.graph.grow(self._states[f], k, fill)
        self._invalidate(observations=True, transitions=True, priors=True)

    def grow_outcomes(self, modality: int, k: int = 1, fill="zero", preference=0.0) -> None:
        """Give modality ``modality`` ``k`` more outcomes: ``A[modality]`` (and ``pA``) and ``C[modality]`` grow.

        Args:
            modality: the modality.
            k: number of new outcomes.
            fill: the new rows of ``A[modality]`` (``"zero"``: no state emits them yet; ``"uniform"``;
                an array ``(k, *state dims)`` whose columns are renormalised with the old ones).
            preference: log-preference of the new outcomes in ``C`` (scalar or ``(k,)``).
        """
        m = _index(modality, self.num_modalities, "modality")
        k = _positive_int(k, "k")
        preference = as_real_array(preference, "preference")
        c = self._C[m]
        if preference.shape not in ((), (k,)):
            raise ValueError(f"preference must be a scalar or shape ({k},), got shape {preference.shape}")
        new = np.broadcast_to(preference, c.shape[:-1] + (k,))
        self.graph.grow(self._outcomes[m], k, fill)
        self._C[m] = np.concatenate([c, new], axis=-1)
        self._invalidate(observations=True)

    # ------------------------------------------------------------------ pymdp conversion

    def to_pymdp(self, api: str = "jax") -> dict:
        """Keyword arguments for a pymdp ``Agent``: ``pymdp.agent.Agent(**m.to_pymdp())``.

        Args:
            api: ``"jax"`` (``pymdp.agent.Agent``: lists of arrays, ``A_dependencies``,
                ``B_dependencies``, time-varying ``C`` as ``(T, num_obs)``) or ``"legacy"``
                (``pymdp.legacy.agent.Agent``: numpy object arrays, ``A_factor_list``,
                ``B_factor_list``, ``C`` as ``(num_obs, T)``, ``pD``).

        The arrays are copies. Policy-level options (``policy_len``, ``gamma``, ...) are the caller's.
        """
        A, B, D = [a.copy() for a in self.A], [b.copy() for b in self.B], [d.copy() for d in self.D]
        pA, pB, pD = self.pA, self.pB, self.pD
        copy = lambda xs: None if xs is None else [x.copy() for x in xs]  # noqa: E731
        if api == "jax":
            kwargs = dict(
                A=A, B=B, C=[c.copy() for c in self._C], D=D, pA=copy(pA), pB=copy(pB),
                A_dependencies=self.A_dependencies, B_dependencies=self.B_dependencies,
            )
        elif api == "legacy":
            kwargs = dict(
                A=_object_array(A), B=_object_array(B), C=_object_array([c.T.copy() for c in self._C]),
                D=_object_array(D), pA=_object_array(copy(pA)), pB=_object_array(copy(pB)),
                pD=_object_array(copy(pD)), A_factor_list=self.A_dependencies, B_factor_list=self.B_dependencies,
            )
        else:
            raise ValueError(f"api must be 'jax' or 'legacy', got {api!r}")
        if self._E is not None:
            kwargs["E"] = self._E.copy()
        return kwargs

    @classmethod
    def from_pymdp(cls, source, conventions: Conventions | None = None, *, normalise: bool = False,
                   dtype=np.float64) -> "POMDP":
        """A model from a pymdp ``Agent`` (JAX with ``batch_size == 1``, or legacy) or from keyword arguments.

        Args:
            source: ``pymdp.agent.Agent``, ``pymdp.legacy.agent.Agent``, or a dict such as
                :meth:`to_pymdp` returns (legacy when it has ``A_factor_list``). Arrays keep their
                dtype until they are checked (float32, JAX's default, with float32's tolerance).
            conventions: default: :data:`PYMDP_LEGACY` for a legacy source, :data:`PYMDP_JAX` otherwise.
            normalise: normalise ``A``, ``B``, ``D`` and ``E`` instead of requiring them normalised.
            dtype: what the model computes in (:class:`POMDP`), float64 by default whatever the source's.
        """
        arrays, legacy = arrays_from_pymdp(source)
        if conventions is None:
            conventions = PYMDP_LEGACY if legacy else PYMDP_JAX
        return cls(**arrays, normalise=normalise, conventions=conventions, dtype=dtype)

    # ------------------------------------------------------------------ internals

    def _observations(self) -> ObservationTables:
        if self._observation_tables is None:
            self._observation_tables = ObservationTables(
                self._computing([f.table for f in self._A]), self._computing(self._C),
                self._computing(_counts_of(self._A)), self._A_dependencies, self._conventions
            )
        return self._observation_tables

    def _transitions(self) -> TransitionTables:
        if self._transition_tables is None:
            self._transition_tables = TransitionTables(
                self._computing([f.table for f in self._B]), self._computing(_counts_of(self._B)),
                self._B_dependencies, self._conventions
            )
        return self._transition_tables

    def _invalidate(self, observations: bool = False, transitions: bool = False, priors: bool = False) -> None:
        if observations:
            self._observation_tables = None
        if transitions:
            self._transition_tables = None
        if priors:
            self._log_D = None

    def _log_prior(self, prior) -> list[np.ndarray]:
        if prior is None:
            if self._log_D is None:
                self._log_D = [self._conventions.log.log(d) for d in self._computing([f.table for f in self._D])]
            return self._log_D
        return [self._conventions.log.log(p) for p in self._check_beliefs(prior, "prior", batched=False)]

    def _computing(self, arrays: list[np.ndarray] | None) -> list[np.ndarray] | None:
        """``arrays`` in the dtype the model computes in (the arrays themselves in float64)."""
        return None if arrays is None else [a.astype(self._dtype, copy=False) for a in arrays]

    def _log_likelihood(self, outcomes: np.ndarray) -> list[np.ndarray]:
        """``ln A[m][o_m,t]`` per modality, ``(T, *deps)``, for outcome indices ``(M, T)``."""
        log_A = self._observations().log_A
        return [log_A[m][outcomes[m]] for m in range(self.num_modalities)]

    def _outcome_indices(self, obs) -> list[int]:
        """One outcome index per modality, checked; a boolean is not an outcome index (``True`` is not outcome 1)."""
        if isinstance(obs, (list, tuple, np.ndarray)) and any(isinstance(o, (bool, np.bool_)) for o in obs):
            raise TypeError(f"obs must be {self.num_modalities} integer outcome indices (one per modality), "
                            f"got booleans {obs!r}: give the outcome's index, e.g. int(flag)")
        try:
            values = [operator.index(o) for o in obs]
        except TypeError:
            raise ValueError(f"obs must be {self.num_modalities} integer outcome indices (one per modality), got {obs!r}") from None
        if len(values) != len(self._outcomes):
            raise ValueError(f"obs must be {self.num_modalities} outcome indices (one per modality), got {len(values)}")
        for m, (o, variable) in enumerate(zip(values, self._outcomes)):
            if not 0 <= o < variable.num_states:
                raise ValueError(f"obs[{m}] = {o} is out of range for modality {m} ({variable.num_states} outcomes)")
        return values

    def _outcome_sequences(self, obs) -> np.ndarray:
        """One sequence of ``T`` outcome indices per modality, checked, as ``(M, T)`` int64."""
        if not isinstance(obs, (list, tuple, np.ndarray)) or len(obs) != self.num_modalities:
            raise ValueError(f"obs must hold one sequence of outcomes per modality ({self.num_modalities})")
        sequences = [np.asarray(o) for o in obs]
        lengths = {s.shape for s in sequences}
        if len(lengths) != 1 or sequences[0].ndim != 1 or sequences[0].size == 0:
            raise ValueError(f"obs must hold equally long 1-d sequences of outcomes, got shapes {sorted(lengths)}")
        for m, s in enumerate(sequences):
            if not np.issubdtype(s.dtype, np.integer):
                raise ValueError(f"obs[{m}] must hold integer outcome indices, got dtype {s.dtype}")
            if s.min() < 0 or s.max() >= self.num_obs[m]:
                raise ValueError(f"obs[{m}] has an outcome out of range for modality {m} ({self.num_obs[m]} outcomes)")
        return np.stack(sequences).astype(np.int64, copy=False)

    def _action_sequence(self, past_actions, length: int) -> np.ndarray:
        """``(length, num_factors)`` checked actions; None is allowed when every factor has one action."""
        if past_actions is None:
            if length > 0 and any(u > 1 for u in self.num_controls):
                raise ValueError(f"past_actions is needed: the window has {length} transitions")
            return np.zeros((length, self.num_factors), dtype=np.int64)
        actions = np.asarray(past_actions)
        if actions.shape != (length, self.num_factors):
            raise ValueError(f"past_actions must have shape ({length}, {self.num_factors}), got {actions.shape}")
        return self._check_actions(actions, length) if length else actions.astype(np.int64)

    def _check_actions(self, action, batch: int | None) -> np.ndarray:
        """Actions as ``(N, num_factors)`` int64 (``N = 1`` for an unbatched action ``(num_factors,)``)."""
        array = np.asarray(action)
        if array.dtype.kind not in "iu":
            raise TypeError(f"action must hold integer action indices, got dtype {array.dtype}")
        expected = (len(self._controls),) if batch is None else (batch, len(self._controls))
        if array.shape != expected:
            raise ValueError(f"action must have shape {expected}, got {array.shape}")
        limits = self.num_controls
        if batch is None:
            for f, (a, u) in enumerate(zip(array.tolist(), limits)):
                if not 0 <= a < u:
                    raise ValueError(f"action for factor {f} must be in 0..{u - 1}, got {a}")
            return array.astype(np.int64, copy=False)[None]
        bad = (array < 0) | (array >= np.array(limits))
        if bad.any():
            f = int(np.nonzero(bad.any(axis=0))[0][0])
            raise ValueError(f"action for factor {f} must be in 0..{limits[f] - 1}, got {array[:, f].tolist()}")
        return array.astype(np.int64, copy=False)

    def _is_batch(self, qs) -> bool:
        return isinstance(qs, (list, tuple)) and len(qs) > 0 and np.ndim(qs[0]) == 2

    def _as_batch(self, qs) -> tuple[list[np.ndarray], bool]:
        """Checked beliefs as a batch, ``(N, num_states[f])`` per factor, and whether they came batched."""
        batched = self._is_batch(qs)
        beliefs = self._check_beliefs(qs, "qs", batched)
        return (beliefs if batched else [q[None] for q in beliefs]), batched

    def _check_beliefs(self, qs, name: str, batched: bool) -> list[np.ndarray]:
        """Beliefs: one array per factor, ``(num_states[f],)`` or ``(N, num_states[f])``, rows normalised."""
        if not isinstance(qs, (list, tuple)) or len(qs) != len(self._states):
            raise ValueError(f"{name} must be a list of {self.num_factors} arrays (one per state factor)")
        out = []
        for f, (q, variable) in enumerate(zip(qs, self._states)):
            q = np.asarray(q, dtype=self._dtype)
            n = variable.num_states
            rows_differ = batched and bool(out) and q.shape[0] != out[0].shape[0]
            if q.ndim != (2 if batched else 1) or q.shape[-1] != n or rows_differ:
                expected = f"(N, {n}) with N as in {name}[0]" if batched else f"({n},)"
                raise ValueError(f"{name}[{f}] must have shape {expected}, got {q.shape}")
            if not q.min() >= 0.0:
                raise ValueError(f"{name}[{f}] must be non-negative and not NaN")
            error = np.abs(q.sum(axis=1) - 1.0).max() if batched else abs(float(q.sum()) - 1.0)
            if error > sum_tolerance(self._dtype, n):
                raise ValueError(f"{name}[{f}] must sum to 1 over states (each row)")
            out.append(q)
        return out

    def _check_posterior(self, q_pi, policies, mode: str) -> tuple[np.ndarray, np.ndarray]:
        if mode not in policy_lib.MODES:
            raise ValueError(f"mode must be one of {policy_lib.MODES}, got {mode!r}")
        array = policy_lib.check_policies(np.asarray(policies), self.num_controls)
        q_pi = np.asarray(q_pi, dtype=np.float64)
        if q_pi.shape != (array.shape[0],):
            raise ValueError(f"q_pi must have shape ({array.shape[0]},) (one entry per policy), got {q_pi.shape}")
        if not q_pi.min() >= 0.0:
            raise ValueError("q_pi must be non-negative and not NaN")
        return q_pi, array

    def _policy_tree(self, policies) -> PrefixTree:
        if isinstance(policies, PrefixTree):
            return policies
        array = np.asarray(policies)
        key = (array.shape, array.dtype.str, array.tobytes())
        tree = self._trees.get(key)
        if tree is None:
            tree = PrefixTree.from_policies(policy_lib.check_policies(array, self.num_controls))
            if len(self._trees) >= POLICY_TREE_CACHE_SIZE:
                self._trees.pop(next(iter(self._trees)))
            self._trees[key] = tree
        return tree

    def _terms(self, use_utility, use_states_info_gain, use_param_info_gain, states_info_gain) -> EFETerms:
        if not isinstance(states_info_gain, str):
            raise TypeError(f"states_info_gain must be a string, got {type(states_info_gain).__name__}")
        terms = _efe_terms(bool(use_utility), bool(use_states_info_gain), bool(use_param_info_gain), states_info_gain)
        if terms.use_param_info_gain and self._A[0].counts is None and self._B[0].counts is None:
            raise ValueError("use_param_info_gain=True needs Dirichlet counts pA, pB or both")
        return terms

    def _require_counts(self, factors, method: str, counts: str) -> None:
        if factors[0].counts is None:
            raise ValueError(f"{method} needs Dirichlet counts: create the model with {counts}=")

    def _learn(self, factor, child: np.ndarray, parents: list[np.ndarray], lr: float, support: np.ndarray) -> None:
        """Add ``lr * child (x) parents`` to the factor's counts and renormalise.

        With ``conventions.mask_learning`` only the entries where ``support`` is non-zero are updated
        (legacy pymdp masks with ``A``, ``B`` and ``pD``).
        """
        if not np.isfinite(lr) or lr < 0:
            raise ValueError(f"lr must be finite and >= 0, got {lr}")
        if self._conventions.mask_learning:
            statistics = child
            for p in parents:
                statistics = np.multiply.outer(statistics, p)
            factor.learn(statistics * (support > 0), lr)
        else:
            factor.learn_outer(child, *parents, lr=lr)
        if factor.name in self._pending_full_renormalisation:
            factor.table[...] = normalise_columns(factor.counts)
            self._pending_full_renormalisation.discard(factor.name)


@functools.lru_cache(maxsize=None)
def _efe_terms(use_utility: bool, use_states_info_gain: bool, use_param_info_gain: bool, states_info_gain) -> EFETerms:
    """The (immutable) :class:`EFETerms` of a flag combination, built once."""
    return EFETerms(use_utility, use_states_info_gain, use_param_info_gain, states_info_gain)


COMPUTE_DTYPES = (np.dtype(np.float64), np.dtype(np.float32))
"""The dtypes a POMDP computes in."""


def _compute_dtype(dtype) -> np.dtype:
    try:
        value = np.dtype(dtype)
    except TypeError:
        raise TypeError(f"dtype must be numpy.float64 or numpy.float32, got {dtype!r}") from None
    if value not in COMPUTE_DTYPES:
        raise ValueError(f"dtype must be numpy.float64 or numpy.float32, got {value}")
    return value


def _read_only(array: np.ndarray) -> np.ndarray:
    view = array.view()
    view.flags.writeable = False
    return view


def _counts_of(factors) -> list[np.ndarray] | None:
    if factors[0].counts is None:
        return None
    return [_read_only(f.counts) for f in factors]


def _object_array(arrays):
    if arrays is None:
        return None
    out = np.empty(len(arrays), dtype=object)
    for i, a in enumerate(arrays):
        out[i] = a
    return out


def _index(value, count: int, what: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{what} must be an integer index, got {value!r}")
    if not 0 <= value < count:
        raise ValueError(f"{what} must be in 0..{count - 1}, got {value}")
    return int(value)


def _subset(indices, count: int, name: str) -> list[int]:
    """``indices`` (None: all of ``0..count - 1``) as a list of distinct valid indices."""
    if indices is None:
        return list(range(count))
    if isinstance(indices, (str, bytes)) or not isinstance(indices, (list, tuple, np.ndarray, range)):
        raise TypeError(f"{name} must be a list of indices or None (all), got {indices!r}")
    values = [_index(i, count, f"each entry of {name}") for i in indices]
    if len(set(values)) != len(values):
        raise ValueError(f"{name} repeats an index: {values}")
    return values


def _positive_int(value, name: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def _step_index(t) -> int:
    if isinstance(t, (bool, np.bool_)) or not isinstance(t, (int, np.integer)) or t < 0:
        raise ValueError(f"t must be an integer >= 0 (policy step), got {t!r}")
    return int(t)

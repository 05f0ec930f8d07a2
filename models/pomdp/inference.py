"""State inference: fixed-point iteration (one step) and marginal message passing (a window), and the
variational free energy of the result.

Conventions: beliefs are linear-space distributions, one array per state factor; a window of ``T``
steps is ``(T, num_states[f])``. Log-likelihoods are ``ln A[m][o_m]`` for the observed outcome,
``(T, *[num_states[d] for d in A_dependencies[m]])``. Every expectation of a log table under beliefs
goes through :func:`factorgraph.kernel.contract` with time (or the batch) as the leading axis.

Fixed-point iteration (pymdp's ``fpi``): the mean-field posterior at one time step,
``ln q(s_f) = ln prior_f + sum_m E_q(other factors)[ln A_m(o_m | s)]``, all factors updated together from
the previous iterate, starting uniform, for a fixed number of iterations; with one factor the
posterior is exact after one update (closed form).

Marginal message passing (pymdp's ``mmp``, SPM's ``spm_MDP_VB_X`` scheme): over a window of
observations and the actions between them, every marginal ``q(s_f,t)`` is driven to

    ln q(s_f,t) = E[ln A(o_t|s)] + w_t ln(B[f][a_{t-1}] q(s_{t-1}))  (w_t ln D_f at t = 0)
                  + sum_{children i} 1/2 ln(B~[i][a_t]^T q(s_i,t+1))  (t < T - 1)

with ``w_t = 1/2`` when a transition leaves ``t`` and 1 at the last step, ``B~`` the transition
marginalised over the child's other parents and normalised over the parent ``f``. All marginals are
updated together, ``ln q <- ln q + tau (target - ln q)``, until no entry moves by more than ``tolerance``
or ``num_iter`` iterations. The likelihood term ``E[ln A(o_t|s)]`` (the other factors averaged in log
space) is pymdp JAX's; SPM's ``spm_MDP_VB_X`` and legacy pymdp's ``run_mmp`` send ``ln E[prod_m A_m(o_m,t|s)]``
instead (``likelihood="log_expected"``, :data:`Conventions.mmp_likelihood`). With one factor, or when
no modality reads a factor together with another, the two are equal up to a constant and give the same
marginals; otherwise the fixed points differ.

Sequential message passing (pymdp legacy's ``run_mmp``, one factor; the scheme the paper's authors run,
:func:`sequential_message_passing`): a different fixed point and schedule. Over a window of ``T`` steps of
which the first ``T_obs`` are observed, each iteration sweeps ``t = 0 .. T - 1`` in order, each marginal
updated from its neighbours' current values:

    err_t = c_t ln(lik_t) + ln(B[a_t] q_{t-1}) + ln(B~[a_{t+1}] q_{t+1}) - c_t ln q_t
    ln q_t <- ln q_t + tau (err_t - mean(err_t))

with ``ln lik_t = 0`` for the unobserved steps, ``ln prior`` for the past message at ``t = 0``, no future
message and ``c_t = 1`` at the last two steps (``c_t = 2`` elsewhere), ``B~`` the transition transposed and
normalised over the previous state (with ``1e-16`` added), and every log ``ln(x + 1e-16)``. Its free
energy is ``F = sum_t q_t . err_t / 2`` over the last sweep (``q_t`` before its update).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from aifgraph.factorgraph.kernel import bind_contract, contract

from .conventions import EPS, MMP_LIKELIHOODS, PYMDP_LEGACY, LogFloor
from .maths import softmax

MMP_HALF_WEIGHT = 0.5
"""Weight of each transition's forward and backward message in MMP, so that each is counted once."""


def expected_log_likelihood(
    log_likelihood: Sequence[np.ndarray],
    A_dependencies: Sequence[Sequence[int]],
    qs: Sequence[np.ndarray],
    f: int,
) -> np.ndarray:
    """``sum_m E_q(other factors of m)[ln A_m(o_m | s)]`` as a function of ``s_f``, ``(T, num_states[f])``.

    Args:
        log_likelihood: ``ln A[m][o_m]`` per modality, ``(T, *deps of m)``.
        A_dependencies: the state factors of each modality.
        qs: beliefs, one ``(T, num_states[d])`` array per factor.
        f: the factor kept.
    """
    total = np.zeros_like(qs[f])
    for ll, deps in zip(log_likelihood, A_dependencies):
        if len(deps) == 1 and deps[0] == f:
            total += ll  # nothing to average over
        elif f in deps:
            keep = deps.index(f)
            total += contract(ll, [None if i == keep else qs[d] for i, d in enumerate(deps)], keep=keep)
    return total


def fixed_point_iteration(
    log_likelihood: Sequence[np.ndarray],
    A_dependencies: Sequence[Sequence[int]],
    log_prior: Sequence[np.ndarray],
    num_iter: int,
) -> list[np.ndarray]:
    """Mean-field posterior over the state factors at one time step (pymdp's ``run_factorized_fpi``), for
    one outcome or a batch of ``N`` independent ones.

    Args:
        log_likelihood: ``ln A[m][o_m]`` per modality, ``(1, *deps of m)``; a batch: ``(N, *deps of m)``.
        A_dependencies: the state factors of each modality.
        log_prior: ``ln`` prior per factor, ``(num_states[f],)``; a batch: ``(N, num_states[f])``.
        num_iter: number of iterations with several factors (ignored with one: closed form).

    Returns:
        One ``(num_states[f],)`` posterior per factor; a batch: ``(N, num_states[f])``.
    """
    num_factors = len(log_prior)
    batched = log_prior[0].ndim == 2
    if num_factors == 1:
        # every modality reads factor 0 (or nothing): the log posterior is a sum, no expectation
        if not batched:
            return [softmax(sum((ll[0] for ll in log_likelihood), log_prior[0]))]
        return [softmax(sum((ll.reshape(ll.shape[0], -1) for ll in log_likelihood), log_prior[0]))]
    rows = log_prior[0].shape[0] if batched else 1
    qs = [np.full((rows, p.shape[-1]), 1.0 / p.shape[-1], dtype=p.dtype) for p in log_prior]
    # The iterates keep their shapes and dtypes, so each contraction's route is chosen once, here.
    terms = [_likelihood_terms(log_likelihood, A_dependencies, qs, f) for f in range(num_factors)]
    for _ in range(num_iter):
        qs = [softmax(log_prior[f] + _sum_terms(terms[f], qs[f], qs)) for f in range(num_factors)]
    return qs if batched else [q[0] for q in qs]


def _likelihood_terms(log_likelihood, A_dependencies, qs, f: int) -> list[tuple]:
    """:func:`expected_log_likelihood`'s terms for factor ``f``, prepared for repeated calls with beliefs
    shaped like ``qs``: per modality reading ``f``, ``(ll, None, None)`` when it reads ``f`` alone (added
    as it is), else ``(None, contraction, deps)``, the contraction bound by
    :func:`factorgraph.kernel.bind_contract`."""
    terms = []
    for ll, deps in zip(log_likelihood, A_dependencies):
        if len(deps) == 1 and deps[0] == f:
            terms.append((ll, None, None))
        elif f in deps:
            keep = deps.index(f)
            mask = [None if i == keep else d for i, d in enumerate(deps)]
            bound = bind_contract(ll, [None if d is None else qs[d] for d in mask], keep=keep)
            terms.append((None, bound, mask))
    return terms


def _sum_terms(terms: list[tuple], like: np.ndarray, qs: Sequence[np.ndarray]) -> np.ndarray:
    """:func:`expected_log_likelihood` from :func:`_likelihood_terms`, the same numbers in the same order."""
    total = np.zeros(like.shape, dtype=like.dtype)
    for ll, bound, mask in terms:
        if ll is not None:
            total += ll
        else:
            total += bound([None if d is None else qs[d] for d in mask])
    return total


def log_expected_joint_likelihood(
    log_likelihood: Sequence[np.ndarray],
    A_dependencies: Sequence[Sequence[int]],
    qs: Sequence[np.ndarray],
    f: int,
    log: LogFloor,
) -> np.ndarray:
    """``ln E_q(other factors)[prod_m A_m(o_m | s)]`` as a function of ``s_f``, ``(T, num_states[f])``.

    SPM's (``spm_MDP_VB_X``) and legacy pymdp ``run_mmp``'s likelihood message: the joint likelihood of
    every modality over every factor, averaged under the other factors' beliefs, then the log (floored
    by ``log``). It equals :func:`expected_log_likelihood` up to a constant in ``s_f`` when the joint
    likelihood factorises into a function of ``s_f`` times one of the other factors (one factor, or no
    modality reading ``f`` with another factor); else the two fixed points differ.

    Args:
        log_likelihood: ``ln A[m][o_m]`` per modality, ``(T, *deps of m)``.
        A_dependencies: the state factors of each modality.
        qs: beliefs, one ``(T, num_states[d])`` array per factor.
        f: the factor kept.
        log: the floor of the log.
    """
    num_steps = qs[0].shape[0]
    num_factors = len(qs)
    joint = np.zeros((num_steps, *[q.shape[1] for q in qs]), dtype=qs[0].dtype)
    for ll, deps in zip(log_likelihood, A_dependencies):
        order = np.argsort(deps)
        shape = [num_steps] + [1] * num_factors
        for d in deps:
            shape[1 + d] = qs[d].shape[1]
        joint = joint + np.transpose(ll, [0] + [1 + int(i) for i in order]).reshape(shape)
    messages = [None if d == f else qs[d] for d in range(num_factors)]
    return log.log(contract(np.exp(joint), messages, keep=f))


def marginal_message_passing(
    log_likelihood: Sequence[np.ndarray],
    transitions: Sequence[np.ndarray],
    A_dependencies: Sequence[Sequence[int]],
    B_dependencies: Sequence[Sequence[int]],
    log_prior: Sequence[np.ndarray],
    num_iter: int,
    tau: float,
    tolerance: float,
    log: LogFloor,
    likelihood: str = "expected_log",
) -> list[np.ndarray]:
    """Marginals over a window of ``T`` steps (see the module docstring for the fixed point).

    Args:
        log_likelihood: ``ln A[m][o_m,t]`` per modality, ``(T, *deps of m)``.
        transitions: ``B[f][..., a_f,t]`` per factor for the ``T - 1`` transitions,
            ``(T - 1, num_states[f], *parents)``, linear space.
        A_dependencies, B_dependencies: the dependency lists.
        log_prior: ``ln`` prior over the states at the first step, per factor.
        num_iter: maximum number of iterations.
        tau: step size in log space (1 = plain fixed-point iteration).
        tolerance: stop when no marginal entry changes by more than this.
        log: floor of the logs of messages and marginals.
        likelihood: the likelihood message, ``"expected_log"`` (``E_q[ln A]``, pymdp JAX's,
            :func:`expected_log_likelihood`) or ``"log_expected"`` (``ln E_q[prod_m A_m]``, SPM's and
            legacy ``run_mmp``'s, :func:`log_expected_joint_likelihood`).

    Returns:
        One ``(T, num_states[f])`` array of marginals per factor.
    """
    if likelihood not in MMP_LIKELIHOODS:
        raise ValueError(f"likelihood must be one of {MMP_LIKELIHOODS}, got {likelihood!r}")
    num_steps = log_likelihood[0].shape[0]
    num_factors = len(log_prior)
    children = [[i for i, deps in enumerate(B_dependencies) if f in deps] for f in range(num_factors)]
    dtype = log_prior[0].dtype
    forward_weight = np.where(np.arange(num_steps) < num_steps - 1, MMP_HALF_WEIGHT, 1.0).astype(dtype)[:, None]
    qs = [np.full((num_steps, p.size), 1.0 / p.size, dtype=dtype) for p in log_prior]
    for _ in range(num_iter):
        updated = []
        for f in range(num_factors):
            if likelihood == "log_expected" and num_factors > 1:
                target = log_expected_joint_likelihood(log_likelihood, A_dependencies, qs, f, log)
            else:
                target = expected_log_likelihood(log_likelihood, A_dependencies, qs, f)
            forward = np.empty_like(target)
            forward[0] = log_prior[f]
            if num_steps > 1:
                parents = [qs[d][:-1] for d in B_dependencies[f]]
                forward[1:] = log.log(contract(transitions[f], [None] + parents, keep=0))
                for i in children[f]:
                    target[:-1] += MMP_HALF_WEIGHT * log.log(_backward_message(transitions[i], B_dependencies[i], qs, f, i))
            target += forward_weight * forward
            log_q = log.log(qs[f])
            updated.append(softmax(log_q + tau * (target - log_q)))
        change = max(float(np.abs(u - q).max()) for u, q in zip(updated, qs))
        qs = updated
        if change <= tolerance:
            break
    return qs


def sequential_message_passing(
    likelihood: np.ndarray,
    transitions: np.ndarray,
    actions: np.ndarray,
    prior: np.ndarray,
    num_iter: int,
    tau: float,
) -> tuple[np.ndarray, np.ndarray]:
    """pymdp legacy's ``run_mmp`` (one factor, gradient descent) for a batch of action sequences at once.

    Args:
        likelihood: ``(T_obs, n)`` ``P(o_t | s)`` of the observed steps, linear (the joint of every
            modality).
        transitions: ``(n, n, num_actions)`` ``B[next, prev, action]``, linear (not necessarily normalised).
        actions: ``(P, T - 1)`` per sequence, the action from step ``t`` to ``t + 1``; ``T >= T_obs``, the
            steps after ``T_obs`` are unobserved (a policy's future).
        prior: ``(n,)`` linear prior over the first step.
        num_iter: sweeps over the window.
        tau: gradient step in log space.

    Returns:
        ``(P, T, n)`` marginals and ``(P,)`` free energies (see the module docstring).
    """
    likelihood = np.asarray(likelihood, dtype=np.float64)
    actions = np.asarray(actions, dtype=np.int64)
    num_sequences, num_steps = actions.shape[0], actions.shape[1] + 1
    n = likelihood.shape[1]
    log = PYMDP_LEGACY.log  # spm_log_single's ln(x + 1e-16); its spm_norm adds the same 1e-16
    log_likelihood = np.zeros((num_steps, n))
    log_likelihood[:likelihood.shape[0]] = log.log(likelihood)
    forward = np.moveaxis(np.asarray(transitions, dtype=np.float64), 2, 0)  # [a, next, prev]
    backward = log.floor(np.swapaxes(forward, 1, 2))  # [a, prev, next]
    backward = backward / backward.sum(axis=1, keepdims=True)
    log_prior = log.log(np.asarray(prior, dtype=np.float64))
    qs = np.full((num_sequences, num_steps, n), 1.0 / n)
    cutoff = num_steps - 2
    free_energy = np.zeros(num_sequences)
    for _ in range(num_iter):
        free_energy = np.zeros(num_sequences)
        for t in range(num_steps):
            if t == 0:
                past = np.broadcast_to(log_prior, (num_sequences, n))
            else:
                past = log.log(np.einsum("pij,pj->pi", forward[actions[:, t - 1]], qs[:, t - 1]))
            if t >= cutoff:
                future, weight = 0.0, 1.0
            else:
                future = log.log(np.einsum("pij,pj->pi", backward[actions[:, t]], qs[:, t + 1]))
                weight = 2.0
            before = qs[:, t]
            log_q = log.log(before)
            error = weight * log_likelihood[t] + past + future - weight * log_q
            log_q = log_q + tau * (error - error.mean(axis=1, keepdims=True))
            free_energy += (before * 0.5 * error).sum(axis=1)
            log_q -= log_q.max(axis=1, keepdims=True)
            q = np.exp(log_q)
            qs[:, t] = q / q.sum(axis=1, keepdims=True)
    return qs, free_energy


def _backward_message(transition: np.ndarray, deps: Sequence[int], qs, f: int, child: int) -> np.ndarray:
    """``sum_{s'} q(s_child,t+1 = s') B~(s' | s_f,t)``, ``(T - 1, num_states[f])``.

    ``B~`` is the child's transition with its other parents averaged under their beliefs at ``t`` and
    normalised over ``s_f`` (pymdp's ``get_mmp_messages``).
    """
    axis = 1 + deps.index(f)
    messages = [None] + [None if d == f else qs[d][:-1] for d in deps]
    marginal = contract(transition, messages, keep=(0, axis))
    normalised = marginal / np.maximum(marginal.sum(axis=2, keepdims=True), EPS)
    return contract(normalised, [qs[child][1:], None], keep=1)


def free_energy(
    qs: Sequence[np.ndarray],
    log_prior: Sequence[np.ndarray],
    log_likelihood: Sequence[np.ndarray],
    A_dependencies: Sequence[Sequence[int]],
    log: LogFloor,
    log_transitions: Sequence[np.ndarray] | None = None,
    B_dependencies: Sequence[Sequence[int]] | None = None,
) -> float:
    """Variational free energy of mean-field beliefs over a window of ``T`` steps (``T = 1``: one step).

    ``F = sum_t sum_f E[ln q(s_f,t)] - sum_f E[ln D_f(s_f,0)] - sum_t>0 sum_f E[ln B[f](s_f,t | s_t-1, a)]
    - sum_t sum_m E[ln A_m(o_m,t | s_t)]``, expectations under the product of the marginals (pymdp's
    ``calc_vfe``).

    Args:
        qs: one ``(T, num_states[f])`` array per factor.
        log_prior: ``ln`` prior over the first step, per factor.
        log_likelihood: ``ln A[m][o_m,t]``, ``(T, *deps of m)``.
        A_dependencies: the state factors of each modality.
        log: floor of ``ln q``.
        log_transitions: ``ln B[f][..., a_f,t]`` for the ``T - 1`` transitions, ``(T - 1, num_states[f],
            *parents)``; needed when ``T > 1``.
        B_dependencies: the state factors of each factor's transition.
    """
    value = 0.0
    for q, lp in zip(qs, log_prior):
        value += float((q * log.log(q)).sum() - q[0] @ lp)
    for ll, deps in zip(log_likelihood, A_dependencies):
        value -= float(contract(ll, [qs[d] for d in deps], keep=None).sum())
    if qs[0].shape[0] > 1:
        for f, lb in enumerate(log_transitions):
            messages = [qs[f][1:]] + [qs[d][:-1] for d in B_dependencies[f]]
            value -= float(contract(lb, messages, keep=None).sum())
    return value

"""Inference and learning of a CSCG's transitions, as functions of the arrays they need, on the engine's chain kernel.

Every pass goes through :mod:`factorgraph.chain` with the transitions as
:class:`~factorgraph.transition_blocks.TransitionBlocks` whose groups are the observations (the clones of
observation ``o`` are group ``o``) and ``groups = x``: at step ``t`` only the clones of ``x[t]`` are
allowed, a step costs ``M_{x_t} * M_{x_{t+1}}``, and only the blocks of the observation pairs that follow
each other in ``x`` are read or written (nothing of size ``N x N``). :class:`~models.cscg.model.CSCG`
builds those blocks (:meth:`~models.cscg.model.CSCG.transition_blocks`) and calls these functions; this
module knows nothing of the class.

Conventions (those of the reference implementation, ``chmm_actions.py`` of George et al.):

- The initial distribution is uniform over all ``N`` clones, so step 0 contributes
  ``-log2(M_{x_0} / N)`` bits.
- Bits per step: ``-log2 p(x_t | x_{<t}, a_{<t})`` at each step; "bits per step" of a sequence is
  their mean.
- EM: the E-step *replaces* the counts by the expected transition counts of the whole sequence, the
  M-step sets ``T = normalise_j(counts + pseudocount)``. With ``early_stop``, training stops after the
  first iteration whose likelihood (of the model before its update) is not higher than the previous
  iteration's (:func:`stop`); that update has still been applied.
- Viterbi training: the counts become the hard counts of the decoded clone path; stops the same way,
  on the max-product likelihood.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from aifgraph.factorgraph import chain
from aifgraph.factorgraph.semiring import SUM
from aifgraph.factorgraph.transition_blocks import TransitionBlocks

LOG2 = np.log(2.0)


def used_pairs(x: np.ndarray, n_observations: int) -> np.ndarray:
    """``(P, 2)`` the distinct ``(x[t], x[t + 1])`` observation pairs, sorted: found by the 1-D key
    ``x[t] * n_observations + x[t + 1]``."""
    keys = np.unique(x[:-1] * n_observations + x[1:])
    return np.stack((keys // n_observations, keys % n_observations), axis=1)


def bits(log_normalisers: np.ndarray) -> np.ndarray:
    """Natural-log normalisers to bits of surprise."""
    return -log_normalisers / LOG2


def forward(transitions: TransitionBlocks, x: np.ndarray, a: np.ndarray, semiring=SUM,
            checkpoint_every: int = 1) -> chain.ForwardResult:
    """The chain's forward pass from the uniform start over all clones (sum-product or max-product),
    keeping the message of every ``checkpoint_every``-th step (:func:`factorgraph.chain.forward`)."""
    n = transitions.num_states
    initial = np.full(n, 1.0 / n, dtype=transitions.dtype)
    return chain.forward(transitions, a, initial, groups=x, semiring=semiring, checkpoint_every=checkpoint_every)


def step_bits(transitions: TransitionBlocks, x: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``(T,)``: ``-log2 p(x_t | x_{<t}, a_{<t})`` (the reference's ``bps``)."""
    return bits(forward(transitions, x, a).log_normalisers)


def filtered_belief(transitions: TransitionBlocks, x: np.ndarray, a: np.ndarray) -> np.ndarray:
    """``(N,)`` float64: ``p(z_{T-1} | x, a)``, the belief over clones after the last observation."""
    fw = forward(transitions, x, a)
    belief = np.zeros(transitions.num_states)
    start, stop = fw.messages.blocks[-1]
    belief[start:stop] = fw.messages.at(x.size - 1)
    return belief


def expected_counts(fw: chain.ForwardResult) -> TransitionBlocks:
    """E-step from a sum-product forward pass: ``counts[a, i, j] = sum_{t: a_t = a} q(z_t = i, z_{t+1} = j)``
    over the pass's blocks; they sum to ``T - 1``."""
    return chain.expected_transition_counts(fw)


def viterbi_path(transitions: TransitionBlocks, x: np.ndarray, a: np.ndarray, rng) -> chain.ViterbiPath:
    """The most probable clone path, exact ties broken by ``rng``."""
    n = transitions.num_states
    initial = np.full(n, 1.0 / n, dtype=transitions.dtype)
    return chain.viterbi(transitions, a, initial, groups=x, rng=rng)


def path_counts(layout: TransitionBlocks, x: np.ndarray, a: np.ndarray, path: np.ndarray) -> TransitionBlocks:
    """Hard counts of a clone ``path``: one unit at ``[a_t, path_t, path_{t+1}]`` for every step, in the
    blocks of ``layout`` (which must hold every pair ``(x_t, x_{t+1})``)."""
    offsets, groups = layout.group_offsets, layout.num_groups
    sizes = np.diff(offsets)
    pair = np.searchsorted(layout.keys, x[:-1] * groups + x[1:])
    rows, cols = sizes[x[:-1]], sizes[x[1:]]
    within = (a[:-1] * rows + path[:-1] - offsets[x[:-1]]) * cols + path[1:] - offsets[x[1:]]
    values = np.zeros(layout.values.size, dtype=layout.dtype)
    np.add.at(values, layout.starts[pair] + within, 1.0)
    return layout.with_values(values)


def max_product_bits(path: chain.ViterbiPath, length: int) -> float:
    """Bits per step of the best path: ``-log2 max_z p(z, x | a) / T``."""
    return float(-path.log_max / LOG2 / length)


def stop(history: list[float], early_stop: bool) -> bool:
    """The early-stopping rule of both trainings: the last iteration did not improve on the one before."""
    return early_stop and len(history) > 1 and history[-1] >= history[-2]


def emission_matrix(counts: np.ndarray, pseudocount: float) -> np.ndarray:
    """``E[clone, observation] = normalise over observations (counts + pseudocount)``; zero rows stay zero."""
    values = counts + pseudocount
    totals = values.sum(axis=1, keepdims=True)
    return values / np.where(totals > 0, totals, 1.0)


class SparseTransitions(NamedTuple):
    """Transitions ``T[a, i, j] = matrices[a][i, j] + leak[a, i]``: the counts' part as sparse matrices, the
    pseudocount's share of each row apart (it is the same for every ``j``).

    Attributes:
        matrices: ``num_actions`` ``scipy.sparse`` CSR ``(N, N)`` float64 matrices, ``[prev, next]``.
        leak: ``(num_actions, N)`` float64.
    """

    matrices: list
    leak: np.ndarray


def learn_emissions(transitions: SparseTransitions, x: np.ndarray, a: np.ndarray, n_observations: int,
                    pseudocount: float, n_iter: int, floor: float = 1e-20) -> tuple[list[float], np.ndarray]:
    """Re-learn the emissions by soft EM with the transitions fixed.

    The clones are no longer tied to their observation: every clone may emit every observation, with
    ``E[clone, observation]`` (rows normalised over observations) starting uniform. Each iteration runs
    forward-backward over all ``N`` clones (:func:`_smoothed`, one sparse product and one dot with the leak
    per step) with per-step likelihoods ``E[:, x_t]``, and sets
    ``E = normalise(sum_t q(z_t) onehot(x_t) + floor + pseudocount)``. Stops on no improvement, as EM.

    Args:
        floor: a tiny count added to every entry so that no emission becomes exactly impossible.

    Returns:
        ``(history, E)``: bits per step before each update, and ``E`` of shape ``(N, n_observations)``.
    """
    n = transitions.leak.shape[1]
    E = emission_matrix(np.ones((n, n_observations)) + floor, pseudocount)
    history: list[float] = []
    for _ in range(n_iter):
        marginals, log_normalisers = _smoothed(transitions, x, a, E)
        counts = np.zeros((n, n_observations))
        np.add.at(counts.T, x, marginals)
        E = emission_matrix(counts + floor, pseudocount)
        history.append(float(bits(log_normalisers).mean()))
        if stop(history, True):
            break
    return history, E


def _smoothed(transitions: SparseTransitions, x: np.ndarray, a: np.ndarray, E: np.ndarray):
    """``((T, N) posterior marginals q(z_t), (T,) natural-log normalisers)`` of the chain with emissions ``E``,
    from the uniform start; forward messages normalised to sum 1, backward ones scaled by the same constants."""
    matrices, leak = transitions
    forward_matrices = [matrix.T for matrix in matrices]  # CSC views of the transposes: no copies
    steps, n = x.size, leak.shape[1]
    alpha, log_normalisers = np.empty((steps, n)), np.empty(steps)
    message = E[:, x[0]] / n
    for t in range(steps):
        if t:
            previous = alpha[t - 1]
            message = (forward_matrices[a[t - 1]] @ previous + previous @ leak[a[t - 1]]) * E[:, x[t]]
        total = message.sum()
        if total <= 0:
            raise ValueError(f"step t={t} is impossible under the transitions and emissions")
        alpha[t] = message / total
        log_normalisers[t] = np.log(total)
    beta = np.ones(n)
    marginals = np.empty((steps, n))
    for t in range(steps - 1, -1, -1):
        if t < steps - 1:
            weighted = E[:, x[t + 1]] * beta
            beta = (matrices[a[t]] @ weighted + leak[a[t]] * weighted.sum()) / np.exp(log_normalisers[t + 1])
        joint = alpha[t] * beta
        marginals[t] = joint / joint.sum()
    return marginals, log_normalisers

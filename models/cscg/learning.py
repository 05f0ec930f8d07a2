"""Inference and learning for a :class:`~models.cscg.model.CSCG`, all on the engine's chain kernel.

Every pass goes through :mod:`factorgraph.chain` with the CSCG's clones as **blocks**: at step ``t``
only the clones of ``x[t]`` are allowed, so a step costs ``M_{x_t} * M_{x_{t+1}}``, not ``N^2``.
The chain kernel takes the dense transitions ``T[a, prev, next]`` (rows normalised over ``next``) and
reads only the blocks of consecutive observations.

Conventions (those of the reference implementation, ``chmm_actions.py`` of George et al.):

- The initial distribution is uniform over all ``N`` clones, so step 0 contributes
  ``-log2(M_{x_0} / N)`` bits.
- Bits per step: ``-log2 p(x_t | x_{<t}, a_{<t})`` at each step; "bits per step" of a sequence is
  their mean.
- EM: the E-step *replaces* the counts by the expected transition counts of the whole sequence, the
  M-step sets ``T = normalise_j(counts + pseudocount)``. With ``early_stop``, training stops after the
  first iteration whose likelihood (of the model before its update) is not higher than the previous
  iteration's; that update has still been applied.
- Viterbi training: the counts become the hard counts of the decoded clone path; stops the same way,
  on the max-product likelihood.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from factorgraph import chain

if TYPE_CHECKING:
    from .model import CSCG

LOG2 = np.log(2.0)


def _chain_inputs(model: CSCG, x, a):
    x, a = model.check_sequence(x, a)
    n = model.n_states
    return x, a, model.dense_transitions(), np.full(n, 1.0 / n), model.state_blocks(x)


def _bits(log_normalisers: np.ndarray) -> np.ndarray:
    return -log_normalisers / LOG2


def step_bits(model: CSCG, x, a) -> np.ndarray:
    """``(T,)``: ``-log2 p(x_t | x_{<t}, a_{<t})`` under the model (the reference's ``bps``)."""
    x, a, transitions, initial, blocks = _chain_inputs(model, x, a)
    return _bits(chain.forward(transitions, a, initial, blocks=blocks).log_normalisers)


def log_likelihood(model: CSCG, x, a) -> float:
    """``log p(x | a)``, natural log."""
    x, a, transitions, initial, blocks = _chain_inputs(model, x, a)
    return chain.forward(transitions, a, initial, blocks=blocks).log_likelihood


def filtered_belief(model: CSCG, x, a) -> np.ndarray:
    """``(N,)``: ``p(z_{T-1} | x, a)``, the belief over clones after the last observation."""
    x, a, transitions, initial, blocks = _chain_inputs(model, x, a)
    forward = chain.forward(transitions, a, initial, blocks=blocks)
    belief = np.zeros(model.n_states)
    start, stop = blocks[-1]
    belief[start:stop] = forward.messages.at(x.size - 1)
    return belief


def _used_pairs(model: CSCG, x: np.ndarray) -> list[tuple[int, int]]:
    pairs = np.unique(np.stack((x[:-1], x[1:]), axis=1), axis=0) if x.size > 1 else np.zeros((0, 2), int)
    return [(int(i), int(j)) for i, j in pairs]


def _split_blocks(model: CSCG, dense: np.ndarray, pairs) -> dict[tuple[int, int], np.ndarray]:
    """The blocks ``pairs`` of a dense ``(A, N, N)`` array of counts (copies)."""
    offsets = model.offsets
    return {(i, j): dense[:, offsets[i] : offsets[i + 1], offsets[j] : offsets[j + 1]].copy() for i, j in pairs}


def expected_counts(model: CSCG, x, a) -> tuple[np.ndarray, np.ndarray]:
    """E-step: ``(counts, log_normalisers)``.

    ``counts[a, i, j] = sum_{t: a_t = a} q(z_t = i, z_{t+1} = j)`` (dense ``(A, N, N)``, non-zero only in
    the blocks of consecutive observations; it sums to ``T - 1``); ``log_normalisers[t] = ln p(x_t | past)``.
    """
    x, a, transitions, initial, blocks = _chain_inputs(model, x, a)
    smoothed = chain.smooth(transitions, a, initial, blocks=blocks)
    return chain.expected_transition_counts(smoothed), smoothed.forward.log_normalisers


def em_step(model: CSCG, x, a) -> float:
    """One EM iteration in place; returns the bits per step of the model *before* the update."""
    x, a = model.check_sequence(x, a)
    counts, log_normalisers = expected_counts(model, x, a)
    model.set_block_counts(_split_blocks(model, counts, _used_pairs(model, x)))
    return float(_bits(log_normalisers).mean())


def learn_em(model: CSCG, x, a, n_iter: int = 100, early_stop: bool = True) -> list[float]:
    """Soft EM on the transitions; returns the bits per step before each update (module docstring)."""
    x, a = model.check_sequence(x, a)
    history: list[float] = []
    for _ in range(_check_iterations(n_iter)):
        history.append(em_step(model, x, a))
        if early_stop and len(history) > 1 and history[-1] >= history[-2]:
            break
    return history


def viterbi_path(model: CSCG, x, a) -> chain.ViterbiPath:
    """The most probable clone path, ties broken by ``model.rng``."""
    x, a, transitions, initial, blocks = _chain_inputs(model, x, a)
    return chain.viterbi(transitions, a, initial, blocks=blocks, rng=model.rng)


def decode(model: CSCG, x, a) -> np.ndarray:
    """``(T,)`` the clone index at each step on the most probable clone path."""
    return viterbi_path(model, x, a).path


def learn_viterbi(model: CSCG, x, a, n_iter: int = 100, early_stop: bool = True) -> list[float]:
    """Viterbi (hard) training of the transitions; returns the max-product bits per step before each update."""
    x, a = model.check_sequence(x, a)
    history: list[float] = []
    pairs = _used_pairs(model, x)
    n = model.n_states
    for _ in range(_check_iterations(n_iter)):
        best = viterbi_path(model, x, a)
        counts = np.zeros((model.n_actions, n, n))
        np.add.at(counts, (a[:-1], best.path[:-1], best.path[1:]), 1.0)
        model.set_block_counts(_split_blocks(model, counts, pairs))
        history.append(float(-best.log_max / LOG2 / x.size))
        if early_stop and len(history) > 1 and history[-1] >= history[-2]:
            break
    return history


def emission_matrix(counts: np.ndarray, pseudocount: float) -> np.ndarray:
    """``E[clone, observation] = normalise over observations (counts + pseudocount)``; zero rows stay zero."""
    values = counts + pseudocount
    totals = values.sum(axis=1, keepdims=True)
    return values / np.where(totals > 0, totals, 1.0)


def learn_emissions(model: CSCG, x, a, n_iter: int = 100, floor: float = 1e-20) -> tuple[list[float], np.ndarray]:
    """Re-learn the emissions by soft EM with the transitions fixed.

    The clones are no longer tied to their observation: every clone may emit every observation, with
    ``E[clone, observation]`` (rows normalised over observations) starting uniform. Each iteration runs
    the chain kernel's smoother with per-step likelihoods ``E[:, x_t]`` over all clones, and sets
    ``E = normalise(sum_t q(z_t) onehot(x_t) + floor + pseudocount)``. Stops on no improvement, as EM.

    Args:
        floor: a tiny count added to every entry so that no emission becomes exactly impossible.

    Returns:
        ``(history, E)``: bits per step before each update, and ``E`` of shape ``(N, n_observations)``.
        The model itself is not changed.
    """
    x, a = model.check_sequence(x, a)
    n, n_obs = model.n_states, model.n_observations
    transitions = model.dense_transitions()
    initial = np.full(n, 1.0 / n)
    E = emission_matrix(np.ones((n, n_obs)) + floor, model.pseudocount)
    history: list[float] = []
    for _ in range(_check_iterations(n_iter)):
        smoothed = chain.smooth(transitions, a, initial, likelihoods=E[:, x].T)
        counts = np.zeros((n, n_obs))
        np.add.at(counts.T, x, smoothed.marginals.dense())
        E = emission_matrix(counts + floor, model.pseudocount)
        history.append(float(_bits(smoothed.forward.log_normalisers).mean()))
        if len(history) > 1 and history[-1] >= history[-2]:
            break
    return history, E


def _check_iterations(n_iter) -> int:
    if isinstance(n_iter, (bool, np.bool_)) or not isinstance(n_iter, (int, np.integer)) or n_iter < 1:
        raise ValueError(f"n_iter must be an int >= 1, got {n_iter!r}")
    return int(n_iter)


"""The same-run baseline of ``cscg_em.py``: the CSCG reference implementation's algorithm, reimplemented.

George et al.'s reference (``chmm_actions.py`` of ``vicariousinc/naturecomm_cscg``, MIT) computes with
numba over dense arrays; this module is our own numba code of the algorithm as that implementation and the
paper describe it, not a copy of it. What makes it that algorithm (and what the benchmark measures
against):

- Counts ``C`` and transitions ``T`` are dense ``(A, N, N)`` arrays of the chosen precision (float32 in the
  reference), ``T = normalise_j(C + pseudocount)`` over all ``N`` next clones; the forward pass reads the
  transposed view ``T[a].T``.
- Forward pass: at each step the ``(M_{x_t}, M_{x_{t-1}})`` block of the transposed transitions is copied
  to a contiguous array and multiplied by the message with a BLAS matrix-vector product; the message is
  normalised to sum 1 and ``log2`` of its sum recorded. The start is uniform over all ``N`` clones.
- Backward pass: the same with the ``(M_{x_t}, M_{x_{t+1}})`` block of ``T``, messages normalised to sum 1.
- E-step: for every step the ``M x M`` array ``alpha_t[i] T[a, i, j] beta_{t+1}[j]`` is formed, normalised
  to sum 1 and added to the counts block (the counts are zeroed first: EM replaces them).
- Max-product forward pass: each entry of the new message is the maximum of a row of the transposed block
  times the message; messages normalised to a maximum of 1. Backtrace: the last clone maximises the last
  message, each earlier clone maximises ``message_t * T[a_t, :, z_{t+1}]``; ties among exact maxima are
  broken uniformly (here from seeded uniforms, as our kernel does, instead of the global generator).
- Viterbi training: counts become the hard counts of the decoded path; then ``T`` is renormalised.
- Training stops after the first iteration whose mean log-likelihood is not higher than the previous one.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def _clone_starts(n_clones):
    starts = np.zeros(n_clones.size + 1, dtype=np.int64)
    for o in range(n_clones.size):
        starts[o + 1] = starts[o] + n_clones[o]
    return starts


@njit(cache=True)
def _message_starts(n_clones, x):
    starts = np.zeros(x.size + 1, dtype=np.int64)
    for t in range(x.size):
        starts[t + 1] = starts[t] + n_clones[x[t]]
    return starts


@njit(cache=True)
def forward_sum(transposed, n_clones, x, a):
    """``(log2 p(x_t | past) per step, flat forward messages)``; ``transposed[a] = T[a].T`` (a view)."""
    clones = _clone_starts(n_clones)
    where = _message_starts(n_clones, x)
    n = clones[-1]
    log2_lik = np.zeros(x.size, dtype=np.float64)
    messages = np.empty(where[-1], dtype=transposed.dtype)
    message = np.full(n_clones[x[0]], 1.0 / n, dtype=transposed.dtype)
    total = message.sum()
    message /= total
    log2_lik[0] = np.log2(total)
    messages[where[0]:where[1]] = message
    for t in range(1, x.size):
        i, j = x[t - 1], x[t]
        block = np.ascontiguousarray(transposed[a[t - 1], clones[j]:clones[j + 1], clones[i]:clones[i + 1]])
        message = block.dot(message)
        total = message.sum()
        message /= total
        log2_lik[t] = np.log2(total)
        messages[where[t]:where[t + 1]] = message
    return log2_lik, messages


@njit(cache=True)
def backward_sum(transitions, n_clones, x, a):
    """Flat backward messages, each normalised to sum 1."""
    clones = _clone_starts(n_clones)
    where = _message_starts(n_clones, x)
    messages = np.empty(where[-1], dtype=transitions.dtype)
    last = x.size - 1
    message = np.full(n_clones[x[last]], 1.0 / n_clones[x[last]], dtype=transitions.dtype)
    messages[where[last]:where[last + 1]] = message
    for t in range(x.size - 2, -1, -1):
        i, j = x[t], x[t + 1]
        block = np.ascontiguousarray(transitions[a[t], clones[i]:clones[i + 1], clones[j]:clones[j + 1]])
        message = block.dot(message)
        message /= message.sum()
        messages[where[t]:where[t + 1]] = message
    return messages


@njit(cache=True)
def update_counts(counts, transitions, n_clones, forward, backward, x, a):
    """E-step into the dense ``counts`` (zeroed first): each step's normalised pairwise posterior."""
    clones = _clone_starts(n_clones)
    where = _message_starts(n_clones, x)
    counts[:] = 0
    for t in range(1, x.size):
        i, j = x[t - 1], x[t]
        alpha = forward[where[t - 1]:where[t]]
        beta = backward[where[t]:where[t + 1]]
        q = alpha.reshape(-1, 1) * transitions[a[t - 1], clones[i]:clones[i + 1], clones[j]:clones[j + 1]] \
            * beta.reshape(1, -1)
        q /= q.sum()
        counts[a[t - 1], clones[i]:clones[i + 1], clones[j]:clones[j + 1]] += q


@njit(cache=True)
def forward_max(transposed, n_clones, x, a):
    """Max-product forward pass: ``(log2 of each step's max, flat messages scaled to a maximum of 1)``."""
    clones = _clone_starts(n_clones)
    where = _message_starts(n_clones, x)
    n = clones[-1]
    log2_lik = np.zeros(x.size, dtype=np.float64)
    messages = np.empty(where[-1], dtype=transposed.dtype)
    message = np.full(n_clones[x[0]], 1.0 / n, dtype=transposed.dtype)
    best = message.max()
    message /= best
    log2_lik[0] = np.log2(best)
    messages[where[0]:where[1]] = message
    for t in range(1, x.size):
        i, j = x[t - 1], x[t]
        new = np.zeros(n_clones[j], dtype=transposed.dtype)
        for d in range(n_clones[j]):
            new[d] = (transposed[a[t - 1], clones[j] + d, clones[i]:clones[i + 1]] * message).max()
        message = new
        best = message.max()
        message /= best
        log2_lik[t] = np.log2(best)
        messages[where[t]:where[t + 1]] = message
    return log2_lik, messages


@njit(cache=True)
def _argmax_among_ties(values, uniform):
    ties = np.flatnonzero(values == values.max())
    return ties[min(int(uniform * ties.size), ties.size - 1)]


@njit(cache=True)
def backtrace(transitions, n_clones, x, a, messages, uniforms):
    """The decoded clone path (global clone indices) from the max-product messages."""
    clones = _clone_starts(n_clones)
    where = _message_starts(n_clones, x)
    code = np.zeros(x.size, dtype=np.int64)
    last = x.size - 1
    code[last] = _argmax_among_ties(messages[where[last]:where[last + 1]], uniforms[last])
    for t in range(x.size - 2, -1, -1):
        i, j = x[t], x[t + 1]
        belief = messages[where[t]:where[t + 1]] * transitions[a[t], clones[i]:clones[i + 1], clones[j] + code[t + 1]]
        code[t] = _argmax_among_ties(belief, uniforms[t])
    states = np.empty(x.size, dtype=np.int64)
    for t in range(x.size):
        states[t] = clones[x[t]] + code[t]
    return states


class ReferenceCSCG:
    """The baseline model (module docstring).

    Args:
        n_clones: ``(n_observations,)`` int64 clones per observation.
        counts: ``(A, N, N)`` initial counts (copied, in ``dtype``).
        pseudocount: added to every count before normalising.
        dtype: ``np.float32`` (the reference's) or ``np.float64``.
    """

    def __init__(self, n_clones, counts, pseudocount: float, dtype=np.float32):
        self.n_clones = np.asarray(n_clones, dtype=np.int64)
        self.pseudocount = float(pseudocount)
        self.C = np.array(counts, dtype=dtype)
        self.update_transitions()

    def update_transitions(self) -> None:
        self.T = self.C + self.C.dtype.type(self.pseudocount)
        norm = self.T.sum(axis=2, keepdims=True)
        norm[norm == 0] = 1
        self.T /= norm

    def bits_per_step(self, x, a) -> float:
        return float(-forward_sum(self.T.transpose(0, 2, 1), self.n_clones, x, a)[0].mean())

    def em_iteration(self, x, a) -> float:
        """One EM iteration; returns the bits per step before the update."""
        log2_lik, forward = forward_sum(self.T.transpose(0, 2, 1), self.n_clones, x, a)
        backward = backward_sum(self.T, self.n_clones, x, a)
        update_counts(self.C, self.T, self.n_clones, forward, backward, x, a)
        self.update_transitions()
        return float(-log2_lik.mean())

    def learn_em(self, x, a, n_iter: int) -> list[float]:
        history: list[float] = []
        for _ in range(n_iter):
            history.append(self.em_iteration(x, a))
            if len(history) > 1 and history[-1] >= history[-2]:
                break
        return history

    def decode(self, x, a, rng: np.random.Generator) -> tuple[float, np.ndarray]:
        """``(max-product bits per step, decoded clone path)``."""
        log2_lik, messages = forward_max(self.T.transpose(0, 2, 1), self.n_clones, x, a)
        return float(-log2_lik.mean()), backtrace(self.T, self.n_clones, x, a, messages, rng.random(x.size))

    def viterbi_iteration(self, x, a, rng: np.random.Generator) -> float:
        """One Viterbi-training iteration; returns the max-product bits per step before the update."""
        bits, states = self.decode(x, a, rng)
        self.C[:] = 0
        np.add.at(self.C, (a[:-1], states[:-1], states[1:]), 1.0)
        self.update_transitions()
        return bits

"""Compiled (numba) loops of the chain algorithms in :mod:`factorgraph.chain`.

These functions trust their inputs: :mod:`factorgraph.chain` validates everything before calling
them. Conventions (shared with :mod:`factorgraph.chain`):

- Linear space, float64 throughout, every array C-contiguous.
- A sequence of ``T`` steps; at step ``t`` only the states ``blocks[t, 0] <= z < blocks[t, 1]`` are
  allowed. Per-step vectors live in one flat array, the vector of step ``t`` in
  ``values[offsets[t]:offsets[t + 1]]`` (``offsets[t + 1] - offsets[t]`` is the size of block ``t``).
  The dense case is the case where every block is ``[0, N)``.
- ``likelihoods`` is ``(T, N)``, or ``(0, N)`` meaning "1 on every allowed state".
- ``semiring_code`` is :attr:`factorgraph.semiring.Semiring.code`: 0 sums, 1 maximises.

:func:`contract_step` is the one contraction of the chain: the forward recursion, the backward
recursion and the max-product (Viterbi) pass all go through it. :func:`pairwise_pass` is the case
that keeps both axes (pairwise marginals, expected transition counts).
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

from .semiring import SUM

SUM_CODE = SUM.code

FASTMATH = {"reassoc", "contract", "nsz", "arcp"}
"""LLVM fast-math flags: reassociation (vectorised sums), fused multiply-add, no signed zeros,
reciprocal multiplication. Not ``nnan``/``ninf``/``afn``: the tests for a zero normaliser stay exact,
and maximisation (Viterbi) is exact whatever the order."""

ROW_UNROLL = 4
"""Rows of the transition block combined per sweep over the output in :func:`contract_step` (its loop
body is written out for four): each sweep reads and writes ``out`` once for four rows, so the loop is
bound by the reads of the transitions (measured: 4 beats 1, 2 and 8 rows)."""

STEP_UNROLL = 4
"""Steps added per sweep over a block of counts in :func:`pairwise_pass` (written out for four): the
same idea over time, halving the time of the expected counts on the CSCG benchmark."""


@njit(cache=True, fastmath=FASTMATH)
def contract_step(table, rows_start, rows_stop, cols_start, cols_stop, vector, semiring_code, out):
    """Contract ``vector`` with the first axis of ``table[rows_start:rows_stop, cols_start:cols_stop]``.

    The chain specialisation of :func:`factorgraph.kernel.contract` for one pairwise table with a
    message on its first axis and the second axis kept:
    ``out[k] (+)= (+)_r vector[r - rows_start] * table[r, cols_start + k]``, where ``(+)`` is ``+``
    (``semiring_code`` 0) or ``max`` (1). ``out`` (length ``cols_stop - cols_start``) is accumulated
    into, so the caller sets it to 0 (the identity of both semirings on non-negative numbers) first.

    The forward step uses ``table = transitions[a]`` (prev, next); the backward step uses the
    transposed ``(next, prev)`` copy, so that both sweep contiguous rows of the table.
    """
    # The table is read through flat unsigned indices: numba tests every signed index for
    # wrap-around (negative indices), which keeps the inner loops from being vectorised.
    flat = table.ravel()
    width = uint64(table.shape[1])
    first = uint64(cols_start)
    n = uint64(cols_stop - cols_start)
    if semiring_code == SUM_CODE:
        r = rows_start
        while r + ROW_UNROLL <= rows_stop:
            v0 = vector[r - rows_start]
            v1 = vector[r + 1 - rows_start]
            v2 = vector[r + 2 - rows_start]
            v3 = vector[r + 3 - rows_start]
            row0 = uint64(r) * width + first
            row1 = row0 + width
            row2 = row1 + width
            row3 = row2 + width
            for k in range(n):
                out[k] += v0 * flat[row0 + k] + v1 * flat[row1 + k] + v2 * flat[row2 + k] + v3 * flat[row3 + k]
            r += ROW_UNROLL
        for rest in range(r, rows_stop):
            v = vector[rest - rows_start]
            row = uint64(rest) * width + first
            for k in range(n):
                out[k] += v * flat[row + k]
    else:
        for r in range(rows_start, rows_stop):
            v = vector[r - rows_start]
            row = uint64(r) * width + first
            for k in range(n):
                out[k] = max(out[k], v * flat[row + k])


@njit(cache=True, fastmath=FASTMATH)
def _fill(values, value):
    """``values[:] = value``."""
    for k in range(values.size):
        values[k] = value


@njit(cache=True, fastmath=FASTMATH)
def _multiply(values, factors):
    """``values *= factors`` elementwise, in place."""
    for k in range(values.size):
        values[k] *= factors[k]


@njit(cache=True, fastmath=FASTMATH)
def _scale(values, factor):
    """``values *= factor``, in place."""
    for k in range(values.size):
        values[k] *= factor


@njit(cache=True, fastmath=FASTMATH)
def _eliminate(values, semiring_code):
    """Sum (code 0) or maximum (code 1) of ``values``; 0 for an empty vector."""
    total = 0.0
    if semiring_code == SUM_CODE:
        for k in range(values.size):
            total += values[k]
    else:
        for k in range(values.size):
            total = max(total, values[k])
    return total


@njit(cache=True, fastmath=FASTMATH)
def forward_pass(transitions, actions, initial, likelihoods, blocks, offsets, semiring_code,
                 messages, normalisers):
    """Normalised forward messages; returns -1, or the first step whose normaliser is 0.

    ``messages`` (flat, ``offsets[-1]``) receives ``alpha_t / c_t`` with ``c_t`` the sum (or max) of
    the unnormalised ``alpha_t``, and ``normalisers[t] = c_t`` (linear: there is no library call in
    the loops, which would spill the vector registers at every step).
    """
    has_likelihoods = likelihoods.shape[0] > 0
    for t in range(blocks.shape[0]):
        start = blocks[t, 0]
        stop = blocks[t, 1]
        out = messages[offsets[t]:offsets[t + 1]]
        if t == 0:
            for k in range(stop - start):
                out[k] = initial[start + k]
        else:
            _fill(out, 0.0)
            contract_step(transitions[actions[t - 1]], blocks[t - 1, 0], blocks[t - 1, 1], start, stop,
                          messages[offsets[t - 1]:offsets[t]], semiring_code, out)
        if has_likelihoods:
            _multiply(out, likelihoods[t, start:stop])
        normaliser = _eliminate(out, semiring_code)
        if not normaliser > 0.0:
            return t
        _scale(out, 1.0 / normaliser)
        normalisers[t] = normaliser
    return -1


@njit(cache=True, fastmath=FASTMATH)
def _weighted_next(likelihoods, blocks, t, inverse_normalisers, next_messages, weighted):
    """``weighted = likelihoods[t] * next_messages / c_t`` over block ``t`` (the message that flows
    back from step ``t`` to step ``t - 1``); returns the filled part of ``weighted``."""
    start = blocks[t, 0]
    stop = blocks[t, 1]
    scale = inverse_normalisers[t]
    w = weighted[:stop - start]
    if likelihoods.shape[0] > 0:
        lik = likelihoods[t, start:stop]
        for k in range(stop - start):
            w[k] = lik[k] * next_messages[k] * scale
    else:
        for k in range(stop - start):
            w[k] = next_messages[k] * scale
    return w


@njit(cache=True, fastmath=FASTMATH)
def backward_pass(transposed, actions, likelihoods, blocks, offsets, inverse_normalisers, semiring_code,
                  messages):
    """Backward messages scaled by the forward normalisers (``beta_{T-1} = 1``).

    ``transposed[a, next, prev] = transitions[a, prev, next]``, C-contiguous;
    ``inverse_normalisers[t] = 1 / c_t``, from the forward pass. ``messages[t]`` gets
    ``(+)_next transitions[a_t, prev, next] * likelihoods[t + 1, next] * beta_{t+1}[next] / c_{t+1}``.
    """
    num_steps = blocks.shape[0]
    _fill(messages[offsets[num_steps - 1]:offsets[num_steps]], 1.0)
    weighted = np.empty(transposed.shape[1])
    for t in range(num_steps - 2, -1, -1):
        w = _weighted_next(likelihoods, blocks, t + 1, inverse_normalisers,
                           messages[offsets[t + 1]:offsets[t + 2]], weighted)
        out = messages[offsets[t]:offsets[t + 1]]
        _fill(out, 0.0)
        contract_step(transposed[actions[t]], blocks[t + 1, 0], blocks[t + 1, 1], blocks[t, 0], blocks[t, 1],
                      w, semiring_code, out)


@njit(cache=True, fastmath=FASTMATH)
def _same_slab(targets, blocks, t, u):
    """Whether steps ``t`` and ``u`` add into the same block of the same slab."""
    return (targets[u] == targets[t] and blocks[u, 0] == blocks[t, 0] and blocks[u, 1] == blocks[t, 1]
            and blocks[u + 1, 0] == blocks[t + 1, 0] and blocks[u + 1, 1] == blocks[t + 1, 1])


@njit(cache=True, fastmath=FASTMATH)
def pairwise_pass(transitions, likelihoods, blocks, offsets, inverse_normalisers, forward, backward, order, targets,
                  target_actions, out):
    """Add each pairwise marginal ``q(z_t, z_{t+1})`` into the ``(N, N)`` slab ``out[targets[t]]``.

    ``q(z_t = i, z_{t+1} = j) = alpha_t[i] * transitions[a_t, i, j] * w_{t+1}[j]`` with
    ``w_{t+1} = likelihoods[t + 1] * beta_{t+1} / c_{t+1}``, over the block of step ``t`` times the
    block of step ``t + 1``: :func:`factorgraph.kernel.contract` with both axes kept (nothing is
    eliminated, so it is the same under either semiring).

    The transition factor is common to all the steps that share a slab, so the outer products
    ``alpha_t w_{t+1}`` are summed first and each slab ``k`` is multiplied by
    ``transitions[target_actions[k]]`` once at the end. Steps are taken in ``order``, which groups
    the steps of one slab and block pair so that the block being summed stays in cache; up to
    ``STEP_UNROLL`` consecutive steps of a group are added in one sweep over the block (a shorter
    run is padded with zero weights).

    ``targets = arange(T - 1)`` (with ``target_actions = actions[:T - 1]``) gives the per-step
    marginals; ``targets = actions[:T - 1]`` (with ``target_actions = arange(A)``) the expected
    transition counts per action. Only the blocks of consecutive steps receive anything; the final
    multiplication sweeps each slab once.
    """
    weighted = np.zeros((STEP_UNROLL, transitions.shape[2]))
    alpha_at = np.empty(STEP_UNROLL, dtype=np.int64)
    i = 0
    while i < order.size:
        t = order[i]
        run = 1
        while run < STEP_UNROLL and i + run < order.size and _same_slab(targets, blocks, t, order[i + run]):
            run += 1
        rows_start = blocks[t, 0]
        cols_start = blocks[t + 1, 0]
        cols_stop = blocks[t + 1, 1]
        for m in range(STEP_UNROLL):
            if m < run:
                u = order[i + m]
                _weighted_next(likelihoods, blocks, u + 1, inverse_normalisers,
                               backward[offsets[u + 1]:offsets[u + 2]], weighted[m])
                alpha_at[m] = offsets[u]
            else:
                _fill(weighted[m], 0.0)
                alpha_at[m] = offsets[t]
        w0 = weighted[0, :cols_stop - cols_start]
        w1 = weighted[1, :cols_stop - cols_start]
        w2 = weighted[2, :cols_stop - cols_start]
        w3 = weighted[3, :cols_stop - cols_start]
        slab = out[targets[t]]
        for r in range(rows_start, blocks[t, 1]):
            a0 = forward[alpha_at[0] + r - rows_start]
            a1 = forward[alpha_at[1] + r - rows_start]
            a2 = forward[alpha_at[2] + r - rows_start]
            a3 = forward[alpha_at[3] + r - rows_start]
            target = slab[r, cols_start:cols_stop]
            for k in range(cols_stop - cols_start):
                target[k] += a0 * w0[k] + a1 * w1[k] + a2 * w2[k] + a3 * w3[k]
        i += run
    for k in range(out.shape[0]):
        slab = out[k].ravel()
        _multiply(slab, transitions[target_actions[k]].ravel())


@njit(cache=True, fastmath=FASTMATH)
def _pick_among_best(values, uniform):
    """Index of the maximum of ``values``; among exact ties, the ``floor(uniform * n_ties)``-th."""
    best = values[0]
    for k in range(1, values.size):
        best = max(best, values[k])
    ties = 0
    for k in range(values.size):
        if values[k] == best:
            ties += 1
    chosen = min(int(uniform * ties), ties - 1)
    pick = 0
    for k in range(values.size):
        if values[k] == best:
            if chosen == 0:
                pick = k
                break
            chosen -= 1
    return pick


@njit(cache=True, fastmath=FASTMATH)
def viterbi_backtrace(transitions, actions, blocks, offsets, max_messages, uniforms, path):
    """Backtrace of the max-product forward messages into ``path`` (state indices, length ``T``).

    ``z_{T-1}`` maximises the last message; ``z_t`` maximises
    ``max_messages_t[z] * transitions[a_t, z, z_{t+1}]`` over block ``t``. Exact ties are broken by
    ``uniforms[t]`` in ``[0, 1)`` (all zeros: the lowest index).
    """
    num_steps = blocks.shape[0]
    scores = np.empty(transitions.shape[1])
    last = max_messages[offsets[num_steps - 1]:offsets[num_steps]]
    path[num_steps - 1] = blocks[num_steps - 1, 0] + _pick_among_best(last, uniforms[num_steps - 1])
    for t in range(num_steps - 2, -1, -1):
        start = blocks[t, 0]
        size = blocks[t, 1] - start
        delta = max_messages[offsets[t]:offsets[t + 1]]
        column = path[t + 1]
        table = transitions[actions[t]]
        s = scores[:size]
        for k in range(size):
            s[k] = delta[k] * table[start + k, column]
        path[t] = start + _pick_among_best(s, uniforms[t])

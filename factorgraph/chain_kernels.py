"""Compiled (numba) loops of the chain algorithms in :mod:`aifgraph.factorgraph.chain`.

These functions trust their inputs: :mod:`aifgraph.factorgraph.chain` validates everything before calling
them. Conventions (shared with :mod:`aifgraph.factorgraph.chain`):

- Linear space. Tables, messages and counts share one floating type, float64 or float32 (numba
  compiles each function once per type); normalisers are float64.
- A sequence of ``T`` steps; at step ``t`` only the states ``blocks[t, 0] <= z < blocks[t, 1]`` are
  allowed. Per-step vectors live in one flat array, the vector of step ``t`` in
  ``values[offsets[t]:offsets[t + 1]]`` (``offsets[t + 1] - offsets[t]`` is the size of block ``t``).
- The transitions of step ``t`` to ``t + 1`` restricted to those blocks are a row-major table in the
  flat array ``values``: entry ``(r, k)`` (row ``r`` of block ``t``, column ``k`` of block ``t + 1``)
  is ``values[bases[t] + r * strides[t] + k]``. A dense ``(A, N, N)`` array and the block storage of
  :class:`aifgraph.factorgraph.transition_blocks.TransitionBlocks` are both this layout, with different
  ``bases`` and ``strides``: one code path for both.
- ``likelihoods`` is ``(T, N)``, or ``(0, N)`` meaning "1 on every allowed state".
- ``semiring_code`` is :attr:`aifgraph.factorgraph.semiring.Semiring.code`: 0 sums, 1 maximises.

:func:`contract_step` is the one contraction of the chain: the forward recursion (message on the rows,
columns kept), the backward recursion (message on the columns, rows kept) and the max-product (Viterbi)
pass all go through it; :func:`backward_pass` also adds the outer products of the two messages of each
step (the case that keeps both axes: pairwise marginals, expected transition counts).

Why not :func:`aifgraph.factorgraph.kernel.contract`'s loop: that routine takes a batch of separate ``(B, d0,
d1)`` tables and allocates its result, and has no notion of a table inside a flat array at an offset
with a row stride, nor of an output accumulated in place. Sharing its inner loop would mean changing its
signature (``kernel.py`` belongs to the loopy-BP engine, being changed under another issue); the chain's
step is therefore the same contraction (same conventions, checked against ``kernel.contract`` in
``tests/factorgraph/test_chain.py``) specialised to this layout.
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
"""Rows of a table combined per sweep in :func:`contract_step` (its loop bodies are written out for
four), under both semirings: each sweep reads and writes the output once for four rows, so the loop is
bound by the reads of the table."""


@njit(cache=True, fastmath=FASTMATH)
def _max(a, b):
    """``max(a, b)`` as a compare and select (vectorises)."""
    return a if a > b else b


@njit(cache=True, fastmath=FASTMATH)
def contract_step(values, base, stride, rows, cols, vector, semiring_code, keep, out):
    """Contract the table ``values[base + r * stride + k]`` (``r < rows``, ``k < cols``) with ``vector``.

    The chain specialisation of :func:`aifgraph.factorgraph.kernel.contract` for one pairwise table and one
    message, ``(+)`` being ``+`` (``semiring_code`` 0) or ``max`` (1):

    - ``keep == 1`` (forward): ``out[k] (+)= (+)_r vector[r] * table[r, k]``, ``out`` of length ``cols``;
    - ``keep == 0`` (backward): ``out[r] (+)= (+)_k table[r, k] * vector[k]``, ``out`` of length ``rows``.

    ``out`` is accumulated into, so the caller sets it to 0 (the identity of both semirings on
    non-negative numbers) first. With ``keep == 1`` it may be of a wider type than the table (the
    forward pass accumulates float32 tables in float64): the products are formed in its type. Both
    orders sweep contiguous rows of the table, four at a time.
    """
    # The table is read through flat unsigned indices: numba tests every signed index for
    # wrap-around (negative indices), which keeps the inner loops from being vectorised.
    width = uint64(stride)
    n = uint64(cols)
    # 1.0, but not known to the compiler: ``out[k] = max(out[k], p)`` alone is compiled to a masked store
    # ("store p where p > out[k]"), which is microcoded and ~4x slower on AMD processors; storing
    # ``max(...) * one`` keeps an unconditional store of a vector maximum (exact: x * 1.0 == x).
    one = out.dtype.type(1.0 if stride > 0 else 0.0)  # in the type of ``out``: no float64 round trip
    r = 0
    while r + ROW_UNROLL <= rows:
        row0 = uint64(base) + uint64(r) * width
        row1 = row0 + width
        row2 = row1 + width
        row3 = row2 + width
        if keep == 1:
            v0 = out.dtype.type(vector[r])
            v1 = out.dtype.type(vector[r + 1])
            v2 = out.dtype.type(vector[r + 2])
            v3 = out.dtype.type(vector[r + 3])
            if semiring_code == SUM_CODE:
                for k in range(n):
                    out[k] += v0 * values[row0 + k] + v1 * values[row1 + k] + v2 * values[row2 + k] \
                        + v3 * values[row3 + k]
            else:
                for k in range(n):
                    best = _max(_max(v0 * values[row0 + k], v1 * values[row1 + k]),
                                _max(v2 * values[row2 + k], v3 * values[row3 + k]))
                    out[k] = _max(out[k], best) * one
        else:
            s0 = out[r]
            s1 = out[r + 1]
            s2 = out[r + 2]
            s3 = out[r + 3]
            if semiring_code == SUM_CODE:
                for k in range(n):
                    w = vector[k]
                    s0 += values[row0 + k] * w
                    s1 += values[row1 + k] * w
                    s2 += values[row2 + k] * w
                    s3 += values[row3 + k] * w
            else:
                for k in range(n):
                    w = vector[k]
                    s0 = _max(s0, values[row0 + k] * w)
                    s1 = _max(s1, values[row1 + k] * w)
                    s2 = _max(s2, values[row2 + k] * w)
                    s3 = _max(s3, values[row3 + k] * w)
            out[r] = s0
            out[r + 1] = s1
            out[r + 2] = s2
            out[r + 3] = s3
        r += ROW_UNROLL
    for rest in range(r, rows):
        row = uint64(base) + uint64(rest) * width
        if keep == 1:
            v = out.dtype.type(vector[rest])
            if semiring_code == SUM_CODE:
                for k in range(n):
                    out[k] += v * values[row + k]
            else:
                for k in range(n):
                    out[k] = _max(out[k], v * values[row + k]) * one
        else:
            s = out[rest]
            if semiring_code == SUM_CODE:
                for k in range(n):
                    s += values[row + k] * vector[k]
            else:
                for k in range(n):
                    s = _max(s, values[row + k] * vector[k])
            out[rest] = s


@njit(cache=True, fastmath=FASTMATH)
def _fill(values, value):
    """``values[:] = value``."""
    for k in range(values.size):
        values[k] = value


@njit(cache=True, fastmath=FASTMATH)
def multiply(values, factors):
    """``values *= factors`` elementwise, in place (same length)."""
    for k in range(values.size):
        values[k] *= factors[k]


@njit(cache=True, fastmath=FASTMATH)
def _eliminate(values, semiring_code):
    """Sum (code 0) or maximum (code 1) of ``values``, in float64; 0 for an empty vector."""
    total = 0.0
    if semiring_code == SUM_CODE:
        for k in range(values.size):
            total += values[k]
    else:
        for k in range(values.size):
            total = _max(total, values[k])
    return total


@njit(cache=True, fastmath=FASTMATH)
def _normalised_into(accumulator, semiring_code, out):
    """``out = accumulator / c`` rounded once to the type of ``out``, ``c`` the sum (or max) of
    ``accumulator`` (float64), which is returned; ``out`` is left alone when ``c`` is 0."""
    normaliser = _eliminate(accumulator, semiring_code)
    if normaliser > 0.0:
        inverse = 1.0 / normaliser
        for k in range(out.size):
            out[k] = accumulator[k] * inverse
    return normaliser


@njit(cache=True, fastmath=FASTMATH)
def _forward_step(values, bases, strides, initial, likelihoods, blocks, t, previous, semiring_code, accumulator, out):
    """The normalised message of step ``t`` into ``out`` (block ``t``), from ``previous`` (that of step
    ``t - 1``; ``initial`` at step 0); returns its normaliser ``c_t``.

    The unnormalised message is accumulated in ``accumulator`` (at least one block long; float64 for
    sums, whatever the messages' type) and rounded once: a float32 sum of terms of very different sizes
    (the mass a few likely states send, and the little all the others do) drops the small ones, and a
    sequence that repeats the same computations does not average those losses out (it biased the
    bits per step of a learnt CSCG by ~1e-5 relative).
    """
    start = blocks[t, 0]
    stop = blocks[t, 1]
    acc = accumulator[:stop - start]
    if t == 0:
        for k in range(stop - start):
            acc[k] = initial[start + k]
    else:
        _fill(acc, 0.0)
        contract_step(values, bases[t - 1], strides[t - 1], previous.size, stop - start, previous, semiring_code, 1,
                      acc)
    if likelihoods.shape[0] > 0:
        multiply(acc, likelihoods[t, start:stop])
    return _normalised_into(acc, semiring_code, out)


@njit(cache=True, fastmath=FASTMATH)
def _width(blocks):
    """The largest block."""
    width = 0
    for t in range(blocks.shape[0]):
        width = max(width, blocks[t, 1] - blocks[t, 0])
    return width


@njit(cache=True, fastmath=FASTMATH)
def forward_pass(values, bases, strides, initial, likelihoods, blocks, every, kept_offsets, semiring_code,
                 accumulator, messages, normalisers):
    """Normalised forward messages; returns -1, or the first step whose normaliser is 0.

    The message of step ``t`` is ``alpha_t / c_t`` with ``c_t`` the sum (or max) of the unnormalised
    ``alpha_t`` (:func:`_forward_step`), and ``normalisers[t] = c_t`` (linear: there is no library call
    in the loops, which would spill the vector registers at every step). Only the messages of the steps
    ``t = 0, every, 2 * every, ...`` are kept: that of step ``j * every`` in
    ``messages[kept_offsets[j]:kept_offsets[j + 1]]`` (``every = 1`` keeps them all, ``kept_offsets``
    being then the chain's offsets); the others pass through two vectors of scratch. ``accumulator`` (one
    block long) holds each unnormalised message: float64 under ``SUM``, whose float32 sums drop small
    terms, and the messages' type under ``MAX`` (a maximum of products is exact either way).
    """
    width = _width(blocks)
    scratch = np.empty(2 * width, dtype=messages.dtype)
    previous = scratch[:0]
    for t in range(blocks.shape[0]):
        size = blocks[t, 1] - blocks[t, 0]
        if t % every == 0:
            out = messages[kept_offsets[t // every]:kept_offsets[t // every + 1]]
        else:
            out = scratch[(t % 2) * width:(t % 2) * width + size]
        normaliser = _forward_step(values, bases, strides, initial, likelihoods, blocks, t, previous, semiring_code,
                                   accumulator, out)
        if not normaliser > 0.0:
            return t
        # previous is normalised up to its rounding: divided by its computed sum (max), the normaliser is
        # that of the exactly normalised message, so a rounding that recurs at every step does not add up
        normalisers[t] = normaliser if t == 0 else normaliser / _eliminate(previous, semiring_code)
        previous = out
    return -1


@njit(cache=True, fastmath=FASTMATH)
def _refill_segment(values, bases, strides, likelihoods, blocks, first, stop, kept, semiring_code, accumulator,
                    segment, segment_offsets):
    """The forward messages of steps ``first + 1 .. stop - 1`` again, from ``kept`` (the kept message of
    step ``first``), into ``segment`` (step ``first + i`` at ``segment_offsets[i]``): the computation of
    :func:`forward_pass`, step for step (``accumulator``: as there)."""
    segment_offsets[0] = 0
    segment_offsets[1] = 0
    previous = kept
    for t in range(first + 1, stop):
        i = t - first
        segment_offsets[i + 1] = segment_offsets[i] + blocks[t, 1] - blocks[t, 0]
        out = segment[segment_offsets[i]:segment_offsets[i + 1]]
        # (kept stands in for the initial distribution, which only step 0 reads)
        _forward_step(values, bases, strides, kept, likelihoods, blocks, t, previous, semiring_code, accumulator, out)
        previous = out


@njit(cache=True, fastmath=FASTMATH)
def _weighted_next(likelihoods, blocks, t, inverse_normalisers, next_messages, weighted):
    """``weighted = likelihoods[t] * next_messages / c_t`` over block ``t`` (the message that flows
    back from step ``t`` to step ``t - 1``); returns the filled part of ``weighted``."""
    start = blocks[t, 0]
    stop = blocks[t, 1]
    scale = weighted.dtype.type(inverse_normalisers[t])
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
def _backward_step_keeping_pairs(values, base, stride, rows, w, alpha, scale, semiring_code, out, out_base,
                                 out_stride, beta):
    """One backward step that also keeps both axes: with ``p[r, k] = table[r, k] * w[k]``,
    ``beta[r] = (+)_k p[r, k]`` and ``out[out_base + r * out_stride + k] += alpha[r] * scale * p[r, k]``.

    The same contraction as :func:`contract_step` with ``keep == 0``, and the pairwise terms from the
    same products, in one sweep over the table.
    """
    width = uint64(stride)
    out_width = uint64(out_stride)
    n = uint64(w.size)
    for r in range(rows):
        row = uint64(base) + uint64(r) * width
        target = uint64(out_base) + uint64(r) * out_width
        v = alpha[r] * scale
        s = beta[r]
        if semiring_code == SUM_CODE:
            for k in range(n):
                product = values[row + k] * w[k]
                s += product
                out[target + k] += v * product
        else:
            for k in range(n):
                product = values[row + k] * w[k]
                s = _max(s, product)
                out[target + k] += v * product
        beta[r] = s


@njit(cache=True, fastmath=FASTMATH)
def _combine(left, right, semiring_code):
    """``(+)_r left[r] * right[r]`` in float64."""
    total = 0.0
    if semiring_code == SUM_CODE:
        for r in range(left.size):
            total += left[r] * right[r]
    else:
        for r in range(left.size):
            total = _max(total, left[r] * right[r])
    return total


@njit(cache=True, fastmath=FASTMATH)
def _forward_message(forward, kept_offsets, every, segment, segment_offsets, first, t):
    """The forward message of step ``t``: kept (``t`` a multiple of ``every``), or computed again into
    ``segment`` by :func:`_refill_segment` from step ``first``."""
    if t % every == 0:
        return forward[kept_offsets[t // every]:kept_offsets[t // every + 1]]
    return segment[segment_offsets[t - first]:segment_offsets[t - first + 1]]


@njit(cache=True, fastmath=FASTMATH)
def backward_pass(values, bases, strides, likelihoods, blocks, inverse_normalisers, semiring_code, messages, offsets,
                  forward, every, kept_offsets, accumulator, pair_out, pair_bases, pair_strides):
    """Backward messages scaled by the forward normalisers (``beta_{T-1} = 1``), and optionally the
    unnormalised pairwise terms.

    ``inverse_normalisers[t] = 1 / c_t``, from the forward pass. With ``w_{t+1} = likelihoods[t + 1]
    * beta_{t+1} / c_{t+1}``, ``beta_t[r] = (+)_k table_t[r, k] * w_{t+1}[k]``.

    ``messages`` is either flat (``offsets[-1]``, every ``beta_t`` is kept) or empty, in which case
    only two vectors are held (``O(max block)`` memory: the pass that only wants counts).
    When ``pair_out`` is not empty, the pairwise term ``alpha_t[r] * table_t[r, k] * w_{t+1}[k] / z_t``
    (``alpha`` the forward messages, ``z_t = (+)_k alpha_{t+1}[k] * beta_{t+1}[k]``, which is the term's
    own total and 1 but for rounding) is added into ``pair_out[pair_bases[t] + r * pair_strides[t] + k]``.
    Nothing is eliminated when both axes are kept, so this is the same under either semiring; each term
    is accumulated whole (not the outer products first, multiplied by the table at the end), so float32
    counts add numbers of their own size. ``forward`` holds the messages :func:`forward_pass` kept
    (``every``, ``kept_offsets``); the others are computed again, one segment of ``every`` steps at a
    time as the pass reaches it, in ``O(every * max block)`` memory: with ``every > 1``, one more
    forward pass for memory ``O(T / every + every)`` messages instead of ``O(T)`` (``accumulator``: that of
    :func:`forward_pass`, needed when ``every > 1``).
    """
    num_steps = blocks.shape[0]
    keep_all = messages.size > 0
    with_pairs = pair_out.size > 0
    width = _width(blocks)
    current = np.empty(width, dtype=forward.dtype)
    weighted = np.empty(width, dtype=forward.dtype)
    segment = np.empty(width * (every - 1) if with_pairs else 0, dtype=forward.dtype)
    segment_offsets = np.zeros(every + 1, dtype=np.int64)
    first = num_steps  # the forward messages of steps first .. first + every - 1 are at hand
    beta = current[:blocks[num_steps - 1, 1] - blocks[num_steps - 1, 0]]
    if keep_all:
        beta = messages[offsets[num_steps - 1]:offsets[num_steps]]
    _fill(beta, 1.0)
    for t in range(num_steps - 2, -1, -1):
        w = _weighted_next(likelihoods, blocks, t + 1, inverse_normalisers, beta, weighted)
        rows = blocks[t, 1] - blocks[t, 0]
        total = 1.0
        if with_pairs:
            if t < first:
                first = t - t % every
                _refill_segment(values, bases, strides, likelihoods, blocks, first, min(first + every, num_steps),
                                _forward_message(forward, kept_offsets, every, segment, segment_offsets, first, first),
                                semiring_code, accumulator, segment, segment_offsets)
            # The pairwise term of step t sums (or maximises) to alpha_{t+1} (+) beta_{t+1}, 1 in exact
            # arithmetic; dividing by its computed value keeps the rounding of earlier backward steps (a
            # drift common to all entries of beta, ~4e-4 after 50,000 float32 steps) out of the counts.
            total = _combine(_forward_message(forward, kept_offsets, every, segment, segment_offsets, first, t + 1),
                             beta, semiring_code)
        beta = messages[offsets[t]:offsets[t + 1]] if keep_all else current[:rows]
        _fill(beta, 0.0)
        if with_pairs:
            _backward_step_keeping_pairs(values, bases[t], strides[t], rows, w,
                                         _forward_message(forward, kept_offsets, every, segment, segment_offsets,
                                                          first, t),
                                         w.dtype.type(1.0 / total), semiring_code, pair_out, pair_bases[t],
                                         pair_strides[t], beta)
        else:
            contract_step(values, bases[t], strides[t], rows, w.size, w, semiring_code, 0, beta)


@njit(cache=True, fastmath=FASTMATH)
def _pick_among_best(values, uniform):
    """Index of the maximum of ``values``; among exact ties, the ``floor(uniform * n_ties)``-th."""
    best = values[0]
    for k in range(1, values.size):
        best = _max(best, values[k])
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
def viterbi_backtrace(values, bases, strides, blocks, offsets, max_messages, uniforms, path):
    """Backtrace of the max-product forward messages into ``path`` (state indices, length ``T``).

    ``z_{T-1}`` maximises the last message; ``z_t`` maximises
    ``max_messages_t[r] * table_t[r, z_{t+1} - blocks[t + 1, 0]]`` over block ``t``. Exact ties are
    broken by ``uniforms[t]`` in ``[0, 1)`` (all zeros: the lowest index).
    """
    num_steps = blocks.shape[0]
    width = _width(blocks)
    scores = np.empty(width, dtype=max_messages.dtype)
    last = max_messages[offsets[num_steps - 1]:offsets[num_steps]]
    path[num_steps - 1] = blocks[num_steps - 1, 0] + _pick_among_best(last, uniforms[num_steps - 1])
    for t in range(num_steps - 2, -1, -1):
        start = blocks[t, 0]
        size = blocks[t, 1] - start
        delta = max_messages[offsets[t]:offsets[t + 1]]
        column = bases[t] + path[t + 1] - blocks[t + 1, 0]
        s = scores[:size]
        for k in range(size):
            s[k] = delta[k] * values[column + k * strides[t]]
        path[t] = start + _pick_among_best(s, uniforms[t])


@njit(cache=True)
def block_row_sums(values, starts, row_starts, row_counts, col_counts, out):
    """Add the row sums (float64) of every stored block into ``out[a, state]``, ``(A, N)``.

    Block ``p`` is ``values[starts[p]:starts[p + 1]]``, an ``(A, row_counts[p], col_counts[p])``
    C-ordered array whose rows are the states ``row_starts[p] .. row_starts[p] + row_counts[p] - 1``.
    """
    for p in range(row_counts.size):
        rows = row_counts[p]
        cols = col_counts[p]
        for a in range(out.shape[0]):
            for r in range(rows):
                base = starts[p] + (a * rows + r) * cols
                total = 0.0
                for k in range(cols):
                    total += values[base + k]
                out[a, row_starts[p] + r] += total

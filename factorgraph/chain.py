"""Exact inference on a chain of hidden states driven by actions: HMMs, POMDP windows, CSCGs.

A chain of ``T`` steps over ``N`` hidden states, with one of ``A`` actions taken at every step.

Conventions (every function here):

- Linear space (probabilities, not logs), in float64, or in float32 when the transitions are float32
  (the caller chooses the precision by the type of ``transitions``; the log normalisers are float64
  either way, and each float32 forward message is accumulated in float64 and rounded once).
- ``transitions[a, prev, next] = p(z_{t+1} = next | z_t = prev, a_t = a)``, given either

  - dense, shape ``(A, N, N)``: every row ``transitions[a, prev, :]`` sums to 1 over ``next``, or is
    all zero (a state the action cannot leave). This is the HMM / CSCG convention; pymdp's
    ``B[next, prev, action]`` is ``transitions = B.transpose(2, 1, 0)``; or
  - as :class:`~factorgraph.transition_blocks.TransitionBlocks`: only the blocks between groups of
    states that are stored (rows sum to at most 1 over the stored blocks: the rest of their mass goes
    to groups the sequence does not visit). Then ``groups`` (``(T,)`` ints) names the group of states
    allowed at each step, and nothing of size ``N x N`` is ever built: memory is ``O(T * M + stored
    blocks)`` with ``M`` the largest group.

- ``actions``: integers, length ``T`` (it fixes the number of steps). ``actions[t]`` is the action
  taken at step ``t``, moving ``z_t`` to ``z_{t+1}``; the last one is not used, so a recorded sequence
  of (observation, action) pairs is passed as it is, but it must still be a valid action.
- ``initial``: ``(N,)``, ``p(z_0)``, sums to 1.
- Evidence, either, both or neither of:

  - ``likelihoods``: ``(T, N)``, non-negative, ``likelihoods[t, z] = p(x_t | z_t = z)`` (not
    normalised over anything).
  - ``blocks`` (dense transitions) or ``groups`` (block transitions): integers ``(T, 2)``, at step
    ``t`` only the states ``blocks[t, 0] <= z < blocks[t, 1]`` are allowed, with likelihood 1 (or
    ``likelihoods[t, z]`` when both are given; entries outside the block are then ignored); ``groups``
    means the blocks ``group_offsets[groups[t]]`` to ``group_offsets[groups[t] + 1]``. This is the
    clone-structured cognitive graph (CSCG), whose clones of each observation are contiguous: a step
    reads only the block of the transitions between the allowed states of consecutive steps.

- Per-step results are :class:`BlockVectors`, a vector over the block of each step. Without
  ``blocks`` every block is ``[0, N)`` and :meth:`BlockVectors.dense` is a ``(T, N)`` view.

Semirings (:mod:`factorgraph.semiring`): under ``SUM`` the forward pass is filtering and
``log_normalisers[t] = log p(x_t | x_{0:t-1})``, whose sum is the log-likelihood
``log p(x_{0:T-1} | a)``; under ``MAX`` it is the max-product (Viterbi) pass and the sum of the log
normalisers is ``log max_z p(z_{0:T-1}, x_{0:T-1} | a)``. Messages are normalised at every step (to
sum 1 under ``SUM``, to a maximum of 1 under ``MAX``), so long chains do not underflow; a step whose
likelihoods are so small that the normaliser underflows to 0 is reported as impossible (rescale each
row of ``likelihoods``: marginals do not change, the log-likelihood shifts by the log of the scale).

All the loops are compiled (:mod:`factorgraph.chain_kernels`) and read the table of each step in place
(an offset and a row stride into the flat transitions, dense or blocks alike). The forward pass, the
backward pass and the max-product (Viterbi) pass share one step routine,
:func:`factorgraph.chain_kernels.contract_step`. Expected transition counts and pairwise marginals are
accumulated during a backward pass that keeps only two messages, from a forward result; a forward pass
with ``checkpoint_every=k`` keeps every ``k``-th message only, and that backward pass computes the others
again, ``k`` steps at a time (one more forward pass, for ``O((T / k + k) * M)`` memory of messages).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from . import chain_kernels
from .semiring import MAX, SUM, Semiring, as_semiring
from .transition_blocks import TransitionBlocks

PROBABILITY_SUM_TOLERANCE = {np.dtype(np.float64): 1e-8, np.dtype(np.float32): 1e-5}
"""How far from 1 the sum of ``initial`` or of a transition row may be (as for conditional factors), by
element type: float32 rounding of a normalised row of a few hundred entries is ~1e-7 per entry."""


@dataclass(frozen=True)
class BlockVectors:
    """One vector per step, each over that step's block of allowed states.

    Attributes:
        values: flat, length ``offsets[-1]``; the vector of step ``t`` is
            ``values[offsets[t]:offsets[t + 1]]`` and its entry ``k`` is state ``blocks[t, 0] + k``.
        blocks: ``(T, 2)`` int64, ``[start, stop)`` of the allowed states of each step.
        offsets: ``(T + 1,)`` int64, ``offsets[0] = 0``, ``offsets[t + 1] - offsets[t]`` the size of block ``t``.
        num_states: ``N``.
    """

    values: np.ndarray
    blocks: np.ndarray
    offsets: np.ndarray
    num_states: int

    @property
    def num_steps(self) -> int:
        return self.blocks.shape[0]

    def at(self, t: int) -> np.ndarray:
        """View of the vector of step ``t``, over states ``blocks[t, 0]`` to ``blocks[t, 1] - 1``."""
        return self.values[self.offsets[t]:self.offsets[t + 1]]

    def dense(self) -> np.ndarray:
        """``(T, N)``, zero outside the blocks: a view of ``values`` when every block is ``[0, N)``."""
        if self.values.size == self.num_steps * self.num_states:
            return self.values.reshape(self.num_steps, self.num_states)
        out = np.zeros((self.num_steps, self.num_states))
        for t, (start, stop) in enumerate(self.blocks):
            out[t, start:stop] = self.at(t)
        return out


@dataclass(frozen=True)
class _Chain:
    """Validated inputs, in the layout the compiled kernels take (see :mod:`factorgraph.chain_kernels`).

    ``values`` is the flat transitions (a dense ``(A, N, N)`` array raveled, or the blocks' values);
    the table of step ``t`` to ``t + 1`` starts at ``bases[t]`` with row stride ``strides[t]``.
    ``layout`` is the :class:`TransitionBlocks` given, or None for dense transitions.
    """

    values: np.ndarray
    bases: np.ndarray
    strides: np.ndarray
    layout: TransitionBlocks | None
    num_actions: int
    num_states: int
    actions: np.ndarray
    initial: np.ndarray | None
    likelihoods: np.ndarray
    blocks: np.ndarray
    offsets: np.ndarray

    @property
    def num_steps(self) -> int:
        return self.actions.shape[0]

    @property
    def dtype(self) -> np.dtype:
        return self.values.dtype

    def vectors(self, values: np.ndarray) -> BlockVectors:
        """Per-step vectors of this chain's blocks held in ``values`` (flat, ``offsets[-1]``)."""
        return BlockVectors(values, self.blocks, self.offsets, self.num_states)

    def empty(self) -> np.ndarray:
        """An uninitialised flat per-step array of the chain's type."""
        return np.empty(self.offsets[-1], dtype=self.dtype)


@dataclass(frozen=True)
class ForwardResult:
    """The forward pass.

    Attributes:
        checkpoints: the messages of the steps ``0, k, 2k, ...`` with ``k = checkpoint_every`` (all of
            them when ``k = 1``; see :attr:`messages`).
        log_normalisers: ``(T,)`` float64, the log of the sum (or max) of each step's message before
            it was normalised.
        semiring: the semiring of the pass.
        checkpoint_every: ``k``, the steps between two kept messages.

    It also keeps the (validated) inputs, without copying them, for :func:`pairwise_marginals` and
    :func:`expected_transition_counts` (which compute the messages that were not kept again): do not
    modify them in place before calling those.
    """

    checkpoints: BlockVectors
    log_normalisers: np.ndarray
    semiring: Semiring
    checkpoint_every: int
    _chain: _Chain = field(repr=False)

    @property
    def messages(self) -> BlockVectors:
        """Every step's message: under ``SUM`` the filtered beliefs ``p(z_t | x_{0:t})`` (each sums to 1
        over its block); under ``MAX`` ``max_{z_{0:t-1}} p(z_{0:t}, x_{0:t})`` scaled to a maximum of 1.

        Raises:
            ValueError: the pass kept only some of them (``checkpoint_every > 1``).
        """
        if self.checkpoint_every != 1:
            raise ValueError(f"this forward pass kept the messages of every {self.checkpoint_every}th step only "
                             "(checkpoint_every); run forward() with checkpoint_every=1 for all of them")
        return self.checkpoints

    @property
    def log_likelihood(self) -> float:
        """Sum of the log normalisers: ``log p(x | a)`` under ``SUM``, the log of the best path's
        ``p(z, x | a)`` under ``MAX``."""
        return float(self.log_normalisers.sum())


@dataclass(frozen=True)
class Smoothed:
    """Forward-backward smoothing.

    Attributes:
        marginals: under ``SUM`` ``q(z_t) = p(z_t | x_{0:T-1}, a)`` (each sums to 1 over its block);
            under ``MAX`` the max-marginals ``max_{z: z_t} p(z, x)`` divided by the best path's value
            (so the maximum of each step is 1).
        forward: the forward pass.
        backward: backward messages scaled by the forward normalisers, so that
            ``marginals = forward.messages * backward`` elementwise.
    """

    marginals: BlockVectors
    forward: ForwardResult
    backward: BlockVectors

    @property
    def log_likelihood(self) -> float:
        return self.forward.log_likelihood


class ViterbiPath(NamedTuple):
    """The most probable state path.

    Attributes:
        path: ``(T,)`` int64 states (each inside its step's block).
        log_max: ``log p(path, x | a)``, the maximum over paths.
    """

    path: np.ndarray
    log_max: float


def forward(transitions, actions, initial, likelihoods=None, blocks=None, semiring=SUM, groups=None,
            checkpoint_every: int = 1) -> ForwardResult:
    """Forward pass (filtering under ``SUM``, max-product under ``MAX``); see the module conventions.

    Args:
        checkpoint_every: keep the message of every ``k``-th step only (``k = 1``: all of them). The
            result then serves :func:`expected_transition_counts` and :func:`pairwise_marginals` in
            ``O((T / k + k) * M)`` memory for the messages instead of ``O(T * M)``, at the price of
            one more forward pass (they compute the other messages again, ``k`` steps at a time);
            ``k`` near ``sqrt(T)`` keeps the least.

    Raises:
        ValueError: on invalid input, or naming the first step ``t`` that the evidence makes
            impossible (normaliser 0).
    """
    chain = _prepare(transitions, actions, initial, likelihoods, blocks, groups)
    every = _check_checkpoint_every(checkpoint_every)
    kept_offsets = _kept_offsets(chain, every)
    return _forward(chain, as_semiring(semiring), np.empty(kept_offsets[-1], dtype=chain.dtype), every, kept_offsets)


def backward(transitions, actions, log_normalisers, likelihoods=None, blocks=None, semiring=SUM,
             groups=None) -> BlockVectors:
    """Backward messages, scaled by the forward pass's normalisers.

    ``beta_{T-1} = 1`` and ``beta_t[prev] = (+)_next transitions[a_t, prev, next]
    * likelihoods[t + 1, next] * beta_{t+1}[next] / c_{t+1}``, so that
    ``forward.messages * beta`` is the smoothed marginal (``SUM``) or the scaled max-marginal (``MAX``).

    Args:
        log_normalisers: ``(T,)``, :attr:`ForwardResult.log_normalisers` of the forward pass with the
            same inputs and semiring.
    """
    chain = _prepare(transitions, actions, None, likelihoods, blocks, groups)
    log_normalisers = _check_log_normalisers(log_normalisers, chain.num_steps)
    values = chain.empty()
    _backward(chain, log_normalisers, as_semiring(semiring), values, np.empty(0, dtype=chain.dtype), None)
    return chain.vectors(values)


def smooth(transitions, actions, initial, likelihoods=None, blocks=None, semiring=SUM, groups=None) -> Smoothed:
    """Forward pass, backward pass and unary marginals (max-marginals under ``MAX``).

    Raises:
        ValueError: as :func:`forward`.
    """
    chain = _prepare(transitions, actions, initial, likelihoods, blocks, groups)
    semiring = as_semiring(semiring)
    # One allocation for the three per-step arrays: large arrays allocated and freed one by one are
    # handed back to the system each time, and faulting their pages in again costs milliseconds.
    storage = np.empty((3, chain.offsets[-1]), dtype=chain.dtype)
    fw = _forward(chain, semiring, storage[0], 1, chain.offsets)
    _backward(chain, fw.log_normalisers, semiring, storage[1], np.empty(0, dtype=chain.dtype), None)
    np.multiply(storage[0], storage[1], out=storage[2])
    return Smoothed(chain.vectors(storage[2]), fw, chain.vectors(storage[1]))


def pairwise_marginals(result: ForwardResult | Smoothed) -> np.ndarray:
    """``xi[t, i, j] = q(z_t = i, z_{t+1} = j)``, shape ``(T - 1, N, N)``, zero outside the blocks.

    ``result`` is a forward pass (or a smoothing, whose forward pass is used). Each ``xi[t]`` sums to
    1 under ``SUM``; under ``MAX`` it is the pairwise max-marginal divided by the best path's value.
    Dense in ``N``: for short sequences and checks; learning wants :func:`expected_transition_counts`.
    """
    fw = _forward_of(result)
    chain = fw._chain
    steps = chain.num_steps - 1
    n = chain.num_states
    out = np.zeros((steps, n, n), dtype=chain.dtype)
    out_bases = (np.arange(steps, dtype=np.int64) * n + chain.blocks[:steps, 0]) * n + chain.blocks[1:, 0]
    out_strides = np.full(steps, n, dtype=np.int64)
    flat = out.reshape(-1)
    _backward(chain, fw.log_normalisers, fw.semiring, np.empty(0, dtype=chain.dtype), flat, fw,
              out_bases, out_strides)
    return out


def expected_transition_counts(result: ForwardResult | Smoothed):
    """``counts[a, i, j] = sum_{t: a_t = a} q(z_t = i, z_{t+1} = j)``, the E-step statistics.

    ``result`` is a sum-product forward pass (or a smoothing, whose forward pass is used); the
    backward pass runs here, holding two messages at a time, and each step adds into the block of
    its two steps' allowed states only. The counts sum to ``T - 1`` and come in the layout of the
    transitions: dense ``(A, N, N)``, or :class:`TransitionBlocks` over the same pairs.
    """
    fw = _forward_of(result)
    chain = fw._chain
    if fw.semiring != SUM:
        raise ValueError(f"expected transition counts need a sum-product forward pass, got {fw.semiring.name!r}")
    out = np.zeros(chain.values.size, dtype=chain.dtype)
    _backward(chain, fw.log_normalisers, SUM, np.empty(0, dtype=chain.dtype), out, fw, chain.bases, chain.strides)
    if chain.layout is None:
        return out.reshape(chain.num_actions, chain.num_states, chain.num_states)
    return chain.layout.with_values(out)


def viterbi(transitions, actions, initial, likelihoods=None, blocks=None, rng=None, groups=None) -> ViterbiPath:
    """The most probable path: max-product forward pass and backtrace.

    Ties: at the last step and at every step of the backtrace, the states whose scores are exactly
    equal to the maximum are the candidates (all lie on a best path). With ``rng`` (a
    ``numpy.random.Generator`` or an int seed) one is drawn uniformly, from one ``rng.random()`` per
    step drawn up front, so the same seed gives the same path; with ``rng=None`` the lowest state
    index is taken. No global random state is used.

    Raises:
        ValueError: as :func:`forward`.
        TypeError: ``rng`` is not a Generator, an int or None.
    """
    chain = _prepare(transitions, actions, initial, likelihoods, blocks, groups)
    uniforms = _tie_breaking_uniforms(rng, chain.num_steps)
    fw = _forward(chain, MAX, chain.empty(), 1, chain.offsets)
    path = np.empty(chain.num_steps, dtype=np.int64)
    chain_kernels.viterbi_backtrace(chain.values, chain.bases, chain.strides, chain.blocks, chain.offsets,
                                    fw.messages.values, uniforms, path)
    return ViterbiPath(path, fw.log_likelihood)


def _forward(chain: _Chain, semiring: Semiring, values: np.ndarray, every: int, kept_offsets: np.ndarray) -> ForwardResult:
    """The forward pass, keeping the messages of every ``every``-th step in ``values`` (flat, at ``kept_offsets``)."""
    normalisers = np.empty(chain.num_steps)
    failed = chain_kernels.forward_pass(chain.values, chain.bases, chain.strides, chain.initial, chain.likelihoods,
                                        chain.blocks, every, kept_offsets, semiring.code, _accumulator(chain, semiring),
                                        values, normalisers)
    if failed >= 0:
        raise ValueError(_impossible_step_message(chain, failed))
    kept = BlockVectors(values, chain.blocks[::every], kept_offsets, chain.num_states)
    return ForwardResult(kept, np.log(normalisers), semiring, every, chain)


def _accumulator(chain: _Chain, semiring: Semiring) -> np.ndarray:
    """Scratch for one unnormalised forward message: float64 for sums (float32 sums drop small terms), the
    messages' type for maxima (exact in either)."""
    return np.empty(int((chain.blocks[:, 1] - chain.blocks[:, 0]).max()), dtype=np.float64 if semiring == SUM
                    else chain.dtype)


def _kept_offsets(chain: _Chain, every: int) -> np.ndarray:
    """Offsets of the messages of steps ``0, every, 2 * every, ...`` in one flat array."""
    if every == 1:
        return chain.offsets
    sizes = chain.blocks[::every, 1] - chain.blocks[::every, 0]
    offsets = np.zeros(sizes.size + 1, dtype=np.int64)
    np.cumsum(sizes, out=offsets[1:])
    return offsets


def _backward(chain: _Chain, log_normalisers: np.ndarray, semiring: Semiring, messages: np.ndarray,
              pair_out: np.ndarray, fw: ForwardResult | None, pair_bases=None, pair_strides=None) -> None:
    """The backward pass: into ``messages`` (flat, or empty to keep none), adding the pairwise terms of
    ``fw``'s messages into ``pair_out`` at ``pair_bases`` / ``pair_strides`` when it is not empty."""
    empty_index = np.empty(0, dtype=np.int64)
    kept = chain.empty()[:0] if fw is None else fw.checkpoints.values
    every, kept_offsets = (1, empty_index) if fw is None else (fw.checkpoint_every, fw.checkpoints.offsets)
    accumulator = _accumulator(chain, semiring)[:0 if every == 1 else None]
    chain_kernels.backward_pass(chain.values, chain.bases, chain.strides, chain.likelihoods, chain.blocks,
                                np.exp(-log_normalisers), semiring.code, messages, chain.offsets, kept, every,
                                kept_offsets, accumulator, pair_out, empty_index if pair_bases is None else pair_bases,
                                empty_index if pair_strides is None else pair_strides)


def _forward_of(result) -> ForwardResult:
    if isinstance(result, Smoothed):
        return result.forward
    if not isinstance(result, ForwardResult):
        raise TypeError(f"expected the result of forward() or smooth(), got {type(result).__name__}")
    return result


def _impossible_step_message(chain: _Chain, t: int) -> str:
    start, stop = chain.blocks[t]
    if t == 0:
        cause = "the initial distribution gives zero probability to the evidence at step 0"
    else:
        cause = (f"no allowed state at step {t} (states {start}..{stop - 1}) with non-zero likelihood is "
                 f"reachable from step {t - 1} under action {chain.actions[t - 1]}")
    return f"step t={t} is impossible: {cause} (the forward normaliser is 0)"


def _tie_breaking_uniforms(rng, num_steps: int) -> np.ndarray:
    if rng is None:
        return np.zeros(num_steps)
    if isinstance(rng, (int, np.integer)) and not isinstance(rng, bool):
        rng = np.random.default_rng(rng)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator, an int seed or None, got {type(rng).__name__}")
    return rng.random(num_steps)


def _prepare(transitions, actions, initial, likelihoods, blocks, groups) -> _Chain:
    """Validate the inputs where they enter; ``initial=None`` is for the backward pass, which has none."""
    if isinstance(transitions, TransitionBlocks):
        if blocks is not None:
            raise ValueError("with TransitionBlocks the allowed states of each step are given by groups, not blocks")
        if groups is None:
            raise ValueError("TransitionBlocks need groups: the group of states allowed at each step, (T,) ints")
        _check_transition_blocks(transitions)
        num_actions, num_states, dtype = transitions.num_actions, transitions.num_states, transitions.dtype
    else:
        if groups is not None:
            raise ValueError("groups go with TransitionBlocks; with dense transitions give blocks")
        transitions = _check_transitions(transitions)
        (num_actions, num_states), dtype = transitions.shape[:2], transitions.dtype
    actions = _integer_array(actions, "actions")
    if actions.ndim != 1 or actions.shape[0] == 0:
        raise ValueError(f"actions must be a non-empty 1-D array (one action per step), got shape {actions.shape}")
    if actions.min() < 0 or actions.max() >= num_actions:
        bad = int(np.flatnonzero((actions < 0) | (actions >= num_actions))[0])
        raise ValueError(f"actions[{bad}] = {actions[bad]} is out of range: transitions has {num_actions} actions")
    num_steps = actions.shape[0]
    if initial is not None:
        initial = _check_distribution(initial, num_states, "initial", dtype)
    if likelihoods is None:
        likelihoods = np.empty((0, num_states), dtype=dtype)
    else:
        likelihoods = _check_likelihoods(likelihoods, num_steps, num_states, dtype)
    if isinstance(transitions, TransitionBlocks):
        groups = _check_groups(groups, num_steps, transitions.num_groups)
        blocks = np.stack((transitions.group_offsets[groups], transitions.group_offsets[groups + 1]), axis=1)
        bases, strides = _block_tables(transitions, groups, actions)
        values, layout = transitions.values, transitions
    else:
        if blocks is None:
            blocks = np.tile(np.array([0, num_states], dtype=np.int64), (num_steps, 1))
        else:
            blocks = _check_blocks(blocks, num_steps, num_states)
        moves = actions[:-1]
        bases = (moves * num_states + blocks[:-1, 0]) * num_states + blocks[1:, 0]
        strides = np.full(num_steps - 1, num_states, dtype=np.int64)
        values, layout = transitions.reshape(-1), None
    offsets = np.zeros(num_steps + 1, dtype=np.int64)
    np.cumsum(blocks[:, 1] - blocks[:, 0], out=offsets[1:])
    return _Chain(values, bases, strides, layout, num_actions, num_states, actions, initial, likelihoods, blocks,
                  offsets)


def _block_tables(transitions: TransitionBlocks, groups: np.ndarray, actions: np.ndarray):
    """``(bases, strides)`` of each step's table inside ``transitions.values``.

    Raises:
        ValueError: a step goes between two groups whose block is not stored (zero transitions).
    """
    keys = groups[:-1] * transitions.num_groups + groups[1:]
    where = np.minimum(np.searchsorted(transitions.keys, keys), max(transitions.num_pairs - 1, 0))
    missing = transitions.keys[where] != keys if transitions.num_pairs else np.ones(keys.size, dtype=bool)
    if missing.any():
        t = int(np.flatnonzero(missing)[0])
        raise ValueError(f"step t={t + 1} is impossible: the transitions hold no block from group {groups[t]} "
                         f"(step {t}) to group {groups[t + 1]}, so every transition between them is zero")
    sizes = np.diff(transitions.group_offsets)
    strides = sizes[groups[1:]]
    bases = transitions.starts[where] + actions[:-1] * sizes[groups[:-1]] * strides
    return bases, strides


def _check_checkpoint_every(value) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"checkpoint_every must be an int, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"checkpoint_every must be >= 1 (1 keeps every message), got {value}")
    return int(value)


def _real_array(value, name: str, dtype=np.float64) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype == bool or not (np.issubdtype(array.dtype, np.floating) or np.issubdtype(array.dtype, np.integer)):
        raise TypeError(f"{name} must hold real numbers, got dtype {array.dtype}")
    return np.ascontiguousarray(array, dtype=dtype)


def _integer_array(value, name: str) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype == bool or not np.issubdtype(array.dtype, np.integer):
        raise TypeError(f"{name} must hold integers, got dtype {array.dtype}")
    return np.ascontiguousarray(array, dtype=np.int64)


def _check_non_negative(array: np.ndarray, name: str) -> None:
    """Finite and >= 0; ``min`` and ``max`` propagate NaN, so two reductions check everything."""
    if array.size == 0:
        return
    lowest, highest = array.min(), array.max()
    if np.isnan(lowest):
        where = tuple(int(i) for i in np.argwhere(np.isnan(array))[0])
        raise ValueError(f"{name} contains NaN (at index {where})")
    if lowest < 0:
        where = tuple(int(i) for i in np.argwhere(array < 0)[0])
        raise ValueError(f"{name} must be non-negative (linear-space probabilities), "
                         f"got {array[where]} at index {where}")
    if not np.isfinite(highest):
        where = tuple(int(i) for i in np.argwhere(~np.isfinite(array))[0])
        raise ValueError(f"{name} must be finite, got {array[where]} at index {where}")


def _check_transitions(transitions) -> np.ndarray:
    """Dense transitions: float32 stays float32 (the float32 path), anything else becomes float64."""
    given = np.asarray(transitions)
    transitions = _real_array(given, "transitions", np.float32 if given.dtype == np.float32 else np.float64)
    if transitions.ndim != 3 or transitions.shape[1] != transitions.shape[2] or transitions.shape[1] == 0 \
            or transitions.shape[0] == 0:
        raise ValueError(f"transitions must have shape (n_actions, N, N) with n_actions, N >= 1 "
                         f"(transitions[a, prev, next]), got {transitions.shape}")
    _check_non_negative(transitions, "transitions")
    sums = transitions.sum(axis=2, dtype=np.float64)
    bad = ~((np.abs(sums - 1.0) <= PROBABILITY_SUM_TOLERANCE[transitions.dtype]) | (sums == 0.0))
    if bad.any():
        a, prev = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"transitions[{a}, {prev}, :] sums to {sums[a, prev]:.6g}: each row must sum to 1 "
                         f"over next (or be all zero); pymdp's B[next, prev, action] is B.transpose(2, 1, 0)")
    return transitions


def _check_transition_blocks(transitions: TransitionBlocks) -> None:
    """Non-negative finite blocks whose rows sum to at most 1 over all the stored blocks of their group."""
    _check_non_negative(transitions.values, "transitions.values")
    sizes = np.diff(transitions.group_offsets)
    totals = np.zeros((transitions.num_actions, transitions.num_states))
    chain_kernels.block_row_sums(transitions.values, transitions.starts, transitions.group_offsets[transitions.pairs[:, 0]],
                                 sizes[transitions.pairs[:, 0]], sizes[transitions.pairs[:, 1]], totals)
    bad = totals > 1.0 + PROBABILITY_SUM_TOLERANCE[transitions.dtype]
    if bad.any():
        a, prev = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"the stored blocks of row (action {a}, state {prev}) sum to {totals[a, prev]:.6g}: "
                         "a row of the transitions sums to at most 1 over the stored blocks")


def _check_groups(groups, num_steps: int, num_groups: int) -> np.ndarray:
    groups = _integer_array(groups, "groups")
    if groups.shape != (num_steps,):
        raise ValueError(f"groups must have shape (T,) = ({num_steps},) (T from actions), got {groups.shape}")
    bad = (groups < 0) | (groups >= num_groups)
    if bad.any():
        t = int(np.flatnonzero(bad)[0])
        raise ValueError(f"groups[{t}] = {groups[t]} is not a group of the transitions (expected 0..{num_groups - 1})")
    return groups


def _check_distribution(values, num_states: int, name: str, dtype) -> np.ndarray:
    values = _real_array(values, name, dtype)
    if values.shape != (num_states,):
        raise ValueError(f"{name} must have shape ({num_states},) to match transitions, got {values.shape}")
    _check_non_negative(values, name)
    total = values.sum(dtype=np.float64)
    if abs(total - 1.0) > PROBABILITY_SUM_TOLERANCE[np.dtype(dtype)]:
        raise ValueError(f"{name} must sum to 1, got {total:.6g}")
    return values


def _check_likelihoods(likelihoods, num_steps: int, num_states: int, dtype) -> np.ndarray:
    likelihoods = _real_array(likelihoods, "likelihoods", dtype)
    if likelihoods.shape != (num_steps, num_states):
        raise ValueError(f"likelihoods must have shape (T, N) = ({num_steps}, {num_states}) "
                         f"(T from actions, N from transitions), got {likelihoods.shape}")
    _check_non_negative(likelihoods, "likelihoods")
    return likelihoods


def _check_blocks(blocks, num_steps: int, num_states: int) -> np.ndarray:
    blocks = _integer_array(blocks, "blocks")
    if blocks.shape != (num_steps, 2):
        raise ValueError(f"blocks must have shape (T, 2) = ({num_steps}, 2) of [start, stop) state ranges "
                         f"(T from actions), got {blocks.shape}")
    bad = (blocks[:, 0] < 0) | (blocks[:, 1] > num_states) | (blocks[:, 0] >= blocks[:, 1])
    if bad.any():
        t = int(np.flatnonzero(bad)[0])
        raise ValueError(f"blocks[{t}] = [{blocks[t, 0]}, {blocks[t, 1]}) must be a non-empty range of states "
                         f"within [0, {num_states})")
    return blocks


def _check_log_normalisers(log_normalisers, num_steps: int) -> np.ndarray:
    log_normalisers = _real_array(log_normalisers, "log_normalisers")
    if log_normalisers.shape != (num_steps,):
        raise ValueError(f"log_normalisers must have shape ({num_steps},) (one per step, from forward()), "
                         f"got {log_normalisers.shape}")
    if not np.isfinite(log_normalisers).all():
        raise ValueError("log_normalisers must be finite (the forward pass's log_normalisers)")
    return log_normalisers

"""The clone-structured cognitive graph (George et al., Nature Communications 2021): the model and its storage.

An HMM over ``N = n_clones.sum()`` hidden states, the *clones*. Clones are laid out contiguously per
observation, in observation order: observation ``o`` owns the clones ``offsets[o] .. offsets[o+1] - 1``
and each clone emits only its own observation. Transitions depend on the action taken:

- ``counts[a, i, j]``: Dirichlet-like counts of moving from clone ``i`` to clone ``j`` under action ``a``.
- ``T[a, i, j] = (counts[a, i, j] + pseudocount) / sum_j (counts[a, i, j] + pseudocount)``: linear space,
  each row ``T[a, i, :]`` normalised over ``j`` (a row with no mass and no pseudocount stays zero). This is
  the reference implementation's ``T`` convention; :meth:`CSCG.transition_tensor` exports it in the
  engine's (pymdp) order ``B[next, prev, action]``.
- The initial state distribution is uniform over all ``N`` clones.
- ``x[t]`` is the observation at step ``t``; ``a[t]`` the action taken *after* it, so ``a[t]`` moves
  ``t -> t + 1`` and the last action of a sequence is not used.

Storage follows the blocks the data uses: the counts are one
:class:`~factorgraph.transition_blocks.TransitionBlocks`, a ``(n_actions, M_prev, M_next)`` block per pair of
observations ``(prev, next)`` that has mass, all in one flat array (the layout the chain kernel reads and
writes in place, and one allocation, which the system takes back when it is replaced); a pair without a
block has zero counts. Adding observations costs nothing for the stored blocks; adding clones or actions
copies the stored blocks once into the grown layout (``O(stored counts)``, never ``N x N``).
The default model stores no counts until it is first given a sequence, and then draws its random initial
counts in that sequence's blocks only, so constructing a model of any ``N`` costs nothing;
``dense_init=True`` (the reference's start, random counts in every block) and a dense ``init_counts`` are
the only starts that hold ``n_actions * N**2`` numbers.
Inference reads the transitions as :class:`~factorgraph.transition_blocks.TransitionBlocks` over the
observation pairs that follow each other in the sequence (:meth:`CSCG.transition_blocks`), so memory is
``O(T * M + used blocks)``, never ``N x N``. Sampling reads one row at a time from the blocks, emission
re-learning and the planner's graph read the counts as sparse matrices (:meth:`CSCG.transition_matrices`);
:meth:`CSCG.dense_counts` and :meth:`CSCG.dense_transitions` are the dense views for export and small
models.

Precision: ``dtype`` float64 (default) or float32 (the reference's), for the counts, the transitions and
every message; log-likelihoods are accumulated in float64 either way.

The inference algorithms (forward, EM, Viterbi training, decoding, emission re-learning) are functions of
arrays in :mod:`models.cscg.learning`, all on the engine's chain kernel; ``bridge`` planning is the
max-product planner of :mod:`planners.viterbi` on the view of :mod:`models.cscg.planning`. This class builds
their inputs and calls them; neither module imports it.
"""

from __future__ import annotations

import numpy as np
from scipy import sparse

from aifgraph.factorgraph.chain_kernels import block_row_sums
from aifgraph.factorgraph.transition_blocks import FLOAT_TYPES, TransitionBlocks

from . import learning, planning


def _check_positive_int(value, name: str) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an int, got {type(value).__name__}")
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return int(value)


def _check_pseudocount(pseudocount) -> float:
    pseudocount = float(pseudocount)
    if not np.isfinite(pseudocount) or pseudocount < 0:
        raise ValueError(f"pseudocount must be finite and >= 0, got {pseudocount}")
    return pseudocount


def _check_iterations(n_iter) -> int:
    if isinstance(n_iter, (bool, np.bool_)) or not isinstance(n_iter, (int, np.integer)) or n_iter < 1:
        raise ValueError(f"n_iter must be an int >= 1, got {n_iter!r}")
    return int(n_iter)


def _check_n_clones(n_clones) -> np.ndarray:
    clones = np.asarray(n_clones)
    if clones.ndim != 1 or clones.size == 0 or not np.issubdtype(clones.dtype, np.integer):
        raise ValueError(f"n_clones must be a non-empty 1-D array of ints, got dtype {clones.dtype} shape {clones.shape}")
    if (clones < 1).any():
        raise ValueError(f"n_clones must be >= 1 for every observation, got {clones.min()} clones")
    return clones.astype(np.int64)


class CSCG:
    """A clone-structured cognitive graph with action-conditioned transitions.

    Args:
        n_clones: ``(n_observations,)`` ints >= 1, the number of clones of each observation.
        n_actions: number of actions.
        pseudocount: added to every count before normalising (``T = normalise_j(counts + pseudocount)``).
        init_counts: optional initial counts, shape ``(n_actions, N, N)``, ``[action, prev, next]``,
            non-negative; lets a run start from exactly the inputs another implementation used.
        rng: a seeded ``numpy.random.Generator``; used for the initial counts when ``init_counts`` is not
            given (uniform on ``[0, 1)``, like the reference), and for tie-breaking and sampling. Defaults to
            ``default_rng(0)`` so that an unseeded model is still reproducible.
        init_x: a sequence of observations: the random initial counts go only into the blocks of the
            observation pairs that follow each other in it (block by block, in pair order), so a model of
            any size starts in the memory of the blocks it will use.
        dense_init: random counts in every block, as the reference does (``n_actions * N**2`` numbers,
            dense storage: only for small models and for runs that must start where the reference starts).
        dtype: ``np.float64`` or ``np.float32``, the precision of the counts and of all inference.

    With none of ``init_counts``, ``init_x`` and ``dense_init`` (the default), no counts are stored until
    the model is first given a sequence (any method taking ``x``): the random initial counts then go into
    the blocks of that sequence, exactly as ``init_x=x`` would have drawn them. Until then the counts are
    zero (:meth:`sample` and :meth:`graph` see only the pseudocount).

    Raises:
        TypeError / ValueError: bad ``n_clones``, ``n_actions``, ``pseudocount``, ``init_counts``,
            ``init_x``, ``dense_init`` or ``dtype``, or more than one of ``init_counts``, ``init_x`` and
            ``dense_init``.
    """

    def __init__(self, n_clones, n_actions: int, pseudocount: float = 0.0, init_counts=None, rng=None,
                 init_x=None, dense_init: bool = False, dtype=np.float64):
        clones = _check_n_clones(n_clones)
        self.n_actions = _check_positive_int(n_actions, "n_actions")
        self._pseudocount = _check_pseudocount(pseudocount)
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise TypeError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        if np.dtype(dtype) not in FLOAT_TYPES:
            raise TypeError(f"dtype must be np.float64 or np.float32, got {dtype!r}")
        self.dtype = np.dtype(dtype)
        self.rng = np.random.default_rng(0) if rng is None else rng
        self._n_clones = [int(c) for c in clones]
        if not isinstance(dense_init, (bool, np.bool_)):
            raise TypeError(f"dense_init must be a bool, got {type(dense_init).__name__}")
        given = [name for name, value in (("init_counts", init_counts is not None), ("init_x", init_x is not None),
                                          ("dense_init", bool(dense_init))) if value]
        if len(given) > 1:
            raise ValueError(f"give at most one of init_counts, init_x and dense_init, got {' and '.join(given)}")
        self._counts = self._layout(np.zeros((0, 2), dtype=np.int64))
        self._awaiting_sequence = not given  # the random initial counts wait for the first sequence
        if init_x is not None:
            x = self._check_indices(init_x, "init_x", self.n_observations, "observations")
            self._counts = self._random_blocks(learning.used_pairs(x, self.n_observations))
        elif dense_init:
            n = self.n_states
            self.set_counts(self.rng.random((self.n_actions, n, n)))
        elif init_counts is not None:
            self.set_counts(init_counts)

    def _random_blocks(self, pairs: np.ndarray) -> TransitionBlocks:
        """Counts uniform on ``[0, 1)`` in the blocks of ``pairs``, drawn one block at a time (float64 draws,
        so both precisions start from the same numbers)."""
        layout = self._layout(pairs)
        for p in range(pairs.shape[0]):
            layout.values[layout.starts[p] : layout.starts[p + 1]] = self.rng.random(layout.starts[p + 1] - layout.starts[p])
        return layout

    @property
    def pseudocount(self) -> float:
        """Added to every count before normalising; may be changed between training phases."""
        return self._pseudocount

    @pseudocount.setter
    def pseudocount(self, value: float) -> None:
        self._pseudocount = _check_pseudocount(value)

    # ----------------------------------------------------------------------------------------- layout

    @property
    def n_clones(self) -> np.ndarray:
        """``(n_observations,)`` clones per observation (a copy)."""
        return np.array(self._n_clones, dtype=np.int64)

    @property
    def n_observations(self) -> int:
        return len(self._n_clones)

    @property
    def n_states(self) -> int:
        """``N``, the total number of clones."""
        return int(sum(self._n_clones))

    @property
    def offsets(self) -> np.ndarray:
        """``(n_observations + 1,)``: observation ``o`` owns clones ``offsets[o] .. offsets[o + 1] - 1``."""
        return np.concatenate(([0], np.cumsum(self._n_clones))).astype(np.int64)

    def observation_of(self, clones) -> np.ndarray:
        """The observation each clone index emits."""
        clones = np.asarray(clones, dtype=np.int64)
        if clones.size and (clones.min() < 0 or clones.max() >= self.n_states):
            raise ValueError(f"clones must be in [0, {self.n_states}), got {clones.min()}..{clones.max()}")
        return np.searchsorted(self.offsets, clones, side="right") - 1

    def check_sequence(self, x, a) -> tuple[np.ndarray, np.ndarray]:
        """Validate observations ``x`` and actions ``a`` (both ``(T,)`` ints) and return them as int64.

        Raises:
            ValueError: empty, not 1-D, of different lengths, or an entry outside its range (naming the
                first offending step).
        """
        x = self._check_indices(x, "x", self.n_observations, "observations")
        a = self._check_indices(a, "a", self.n_actions, "actions")
        if x.shape != a.shape:
            raise ValueError(f"x and a must have the same length, got {x.size} observations and {a.size} actions")
        return x, a

    @staticmethod
    def _check_indices(values, name: str, bound: int, what: str) -> np.ndarray:
        array = np.asarray(values)
        if array.ndim != 1:
            raise ValueError(f"{name} must be a 1-D sequence, got shape {array.shape}")
        if array.size == 0:
            raise ValueError(f"{name} is empty; a sequence needs at least one step")
        if not np.issubdtype(array.dtype, np.integer):
            raise ValueError(f"{name} must hold integers, got dtype {array.dtype}")
        bad = np.flatnonzero((array < 0) | (array >= bound))
        if bad.size:
            t = int(bad[0])
            raise ValueError(f"{name}[{t}] = {array[t]} is outside the {bound} {what} (expected 0..{bound - 1})")
        return array.astype(np.int64)

    def state_blocks(self, x: np.ndarray) -> np.ndarray:
        """``(T, 2)`` ``[start, stop)`` clone range allowed at each step: the clones of ``x[t]``."""
        offsets = self.offsets
        return np.stack((offsets[x], offsets[x + 1]), axis=1)

    # ----------------------------------------------------------------------------------------- counts

    def block(self, prev: int, next_: int) -> np.ndarray | None:
        """View of the counts from observation ``prev`` to ``next_``: ``(n_actions, M_prev, M_next)``, or None."""
        p = self._counts.index(prev, next_)
        return None if p < 0 else self._counts.block(p)

    @property
    def block_pairs(self) -> list[tuple[int, int]]:
        """The ``(prev, next)`` observation pairs that hold counts, sorted."""
        return [(int(i), int(j)) for i, j in self._counts.pairs]

    @property
    def counts(self) -> TransitionBlocks:
        """The stored counts, ``[action, prev, next]`` by blocks (do not write)."""
        return self._counts

    def set_counts(self, counts) -> None:
        """Replace all counts by a dense ``(n_actions, N, N)`` array; only blocks with mass are stored."""
        counts = self._check_dense_counts(counts, "counts")
        self._counts = TransitionBlocks.from_dense(counts, self.offsets, dtype=self.dtype)
        self._awaiting_sequence = False

    def set_block_counts(self, blocks: dict[tuple[int, int], np.ndarray]) -> None:
        """Replace all counts by ``{(prev, next): (n_actions, M_prev, M_next)}``; missing pairs are zero."""
        checked = {}
        for (i, j), block in blocks.items():
            block = np.asarray(block, dtype=np.float64)
            expected = (self.n_actions, self._n_clones[i], self._n_clones[j])
            if block.shape != expected:
                raise ValueError(f"counts block {(i, j)} has shape {block.shape}, expected {expected}")
            if not np.isfinite(block).all() or (block < 0).any():
                raise ValueError(f"counts block {(i, j)} must be finite and non-negative")
            checked[(int(i), int(j))] = block
        pairs = sorted(checked)
        values = np.concatenate([checked[pair].ravel() for pair in pairs]) if pairs else np.zeros(0)
        self._counts = self._layout(np.array(pairs, dtype=np.int64).reshape(-1, 2), values.astype(self.dtype))
        self._awaiting_sequence = False

    def _layout(self, pairs: np.ndarray, values: np.ndarray | None = None) -> TransitionBlocks:
        """Blocks of ``pairs`` in the current clone layout holding ``values`` (zeros when None)."""
        sizes = np.asarray(self._n_clones, dtype=np.int64)
        if values is None:
            values = np.zeros(int((self.n_actions * sizes[pairs[:, 0]] * sizes[pairs[:, 1]]).sum()), dtype=self.dtype)
        return TransitionBlocks(self.offsets, pairs, values, self.n_actions)

    def _check_dense_counts(self, counts, name: str) -> np.ndarray:
        counts = np.asarray(counts)
        if not (np.issubdtype(counts.dtype, np.floating) or np.issubdtype(counts.dtype, np.integer)):
            raise TypeError(f"{name} must hold real numbers, got dtype {counts.dtype}")
        expected = (self.n_actions, self.n_states, self.n_states)
        if counts.shape != expected:
            raise ValueError(f"{name} has shape {counts.shape}, expected (n_actions, N, N) = {expected}")
        counts = counts.astype(self.dtype)
        if not np.isfinite(counts).all() or (counts < 0).any():
            raise ValueError(f"{name} must be finite and non-negative")
        return counts

    def dense_counts(self) -> np.ndarray:
        """All counts as a dense ``(n_actions, N, N)`` array, ``[action, prev, next]`` (a copy)."""
        return self._counts.dense()

    def row_totals(self, pseudocount: float | None = None) -> np.ndarray:
        """``(n_actions, N)`` float64: ``sum_j (counts[a, i, j] + pseudocount)``, the normaliser of each row of ``T``."""
        pseudocount = self.pseudocount if pseudocount is None else _check_pseudocount(pseudocount)
        counts = self._counts
        sizes = np.diff(counts.group_offsets)
        totals = np.full((self.n_actions, self.n_states), pseudocount * self.n_states)
        block_row_sums(counts.values, counts.starts, counts.group_offsets[counts.pairs[:, 0]],
                       sizes[counts.pairs[:, 0]], sizes[counts.pairs[:, 1]], totals)
        return totals

    def transition_blocks(self, x) -> TransitionBlocks:
        """The transitions ``T[a, i, j]`` (rows normalised over all ``N`` clones) as blocks, over the pairs
        ``(x[t], x[t + 1])`` of ``x`` only: what inference on ``x`` reads, in ``dtype``.

        A pair with no counts is stored as its pseudocount share, ``pseudocount / row total``; with
        pseudocount 0 it is left out, and the chain kernel names the first step that needs it (the
        sequence is impossible under the model).
        """
        x = self._check_indices(x, "x", self.n_observations, "observations")
        if self._awaiting_sequence:
            self._counts = self._random_blocks(learning.used_pairs(x, self.n_observations))
            self._awaiting_sequence = False
        pseudocount = self.pseudocount
        totals = self.row_totals()
        inverse = 1.0 / np.where(totals > 0, totals, 1.0)
        offsets = self.offsets
        pairs = learning.used_pairs(x, self.n_observations)
        stored = np.array([self._counts.index(i, j) for i, j in pairs], dtype=np.int64).reshape(-1)
        if pseudocount == 0:
            pairs, stored = pairs[stored >= 0], stored[stored >= 0]
        transitions = self._layout(pairs)
        for p, (i, j) in enumerate(pairs):
            # computed in float64 and rounded once: a float32 row factor would scale a whole row by its one
            # rounding error, and the bits per step would inherit a bias (~3e-8 per step on the 6x8 room)
            counts = pseudocount if stored[p] < 0 else self._counts.block(stored[p]).astype(np.float64) + pseudocount
            transitions.block(p)[:] = counts * inverse[:, offsets[i] : offsets[i + 1], None]
        return transitions

    def dense_transitions(self, pseudocount: float | None = None) -> np.ndarray:
        """``T[a, i, j]`` dense, ``(n_actions, N, N)``, each row normalised over ``j`` (or zero).

        Args:
            pseudocount: overrides the model's (``0`` gives the transitions of the counts alone, the graph
                the data supports, as :func:`~models.cscg.planning.bridge` uses).
        """
        pseudocount = self.pseudocount if pseudocount is None else _check_pseudocount(pseudocount)
        totals = self.row_totals(pseudocount)
        totals = np.where(totals > 0, totals, 1.0)
        return ((self.dense_counts() + pseudocount) / totals[:, :, None]).astype(self.dtype)

    def transition_tensor(self, pseudocount: float | None = None) -> np.ndarray:
        """The transitions in the engine's order ``B[next, prev, action]`` (columns normalised over ``next``)."""
        return np.transpose(self.dense_transitions(pseudocount), (2, 1, 0))

    # ----------------------------------------------------------------------------------------- growth

    def add_clones(self, observation: int, k: int) -> None:
        """Give ``observation`` ``k`` more clones, with zero counts (clone indices after it shift by ``k``)."""
        if not 0 <= observation < self.n_observations:
            raise ValueError(f"observation must be in [0, {self.n_observations}), got {observation}")
        k = _check_positive_int(k, "k")
        old = self._counts
        self._n_clones[observation] += k
        grown = self._layout(old.pairs)
        for p in range(old.num_pairs):
            _, rows, cols = old.block_shape(p)
            grown.block(p)[:, :rows, :cols] = old.block(p)
        self._counts = grown

    def add_observations(self, n_clones) -> None:
        """Append new observations with ``n_clones`` clones each (ints >= 1) and zero counts."""
        self._n_clones.extend(int(c) for c in _check_n_clones(np.atleast_1d(n_clones)))
        self._counts = self._layout(self._counts.pairs, self._counts.values)

    def add_actions(self, k: int) -> None:
        """Append ``k`` actions with zero counts."""
        k = _check_positive_int(k, "k")
        old = self._counts
        self.n_actions += k
        grown = self._layout(old.pairs)
        for p in range(old.num_pairs):
            grown.block(p)[: old.num_actions] = old.block(p)
        self._counts = grown

    # ----------------------------------------------------------------------------------------- sampling

    def sample(self, length: int, actions=None) -> tuple[np.ndarray, np.ndarray]:
        """Draw observations and actions from the model (ancestral sampling with ``self.rng``).

        Args:
            length: number of steps, >= 1.
            actions: optional ``(length,)`` actions to condition on; uniform random actions otherwise.

        Returns:
            ``(x, a)``, both ``(length,)`` int64.
        """
        length = _check_positive_int(length, "length")
        if actions is None:
            actions = self.rng.integers(self.n_actions, size=length)
        else:
            actions = self._check_indices(actions, "actions", self.n_actions, "actions")
            if actions.size != length:
                raise ValueError(f"actions must have {length} entries, got {actions.size}")
        totals = self.row_totals()
        totals = np.where(totals > 0, totals, 1.0)
        clone_obs = self.observation_of(np.arange(self.n_states))
        state = int(self.rng.integers(self.n_states))
        x = np.empty(length, dtype=np.int64)
        for t in range(length):
            x[t] = clone_obs[state]
            if t + 1 < length:
                row = self._transition_row(int(actions[t]), state, int(clone_obs[state]), totals)
                if row.sum() <= 0:
                    raise ValueError(f"sampling met clone {state} with no outgoing mass under action {actions[t]}")
                state = int(self.rng.choice(self.n_states, p=row / row.sum()))
        return x, np.asarray(actions, dtype=np.int64)

    def _transition_row(self, action: int, state: int, observation: int, totals: np.ndarray) -> np.ndarray:
        """``T[action, state, :]`` ``(N,)`` in ``dtype`` from the blocks of the row's observation, computed as
        :meth:`dense_transitions` computes it (``totals``: :meth:`row_totals` with zeros replaced by 1)."""
        counts, offsets = self._counts, self.offsets
        groups = counts.num_groups
        first, last = np.searchsorted(counts.keys, [observation * groups, (observation + 1) * groups])
        row = np.zeros(self.n_states, dtype=self.dtype)
        for p in range(first, last):
            h = counts.pairs[p, 1]
            row[offsets[h] : offsets[h + 1]] = counts.block(p)[action, state - offsets[observation]]
        return ((row + self.pseudocount) / totals[action, state : state + 1]).astype(self.dtype)

    def transition_matrices(self, pseudocount: float | None = None) -> learning.SparseTransitions:
        """``T[a, i, j] = matrices[a][i, j] + leak[a, i]`` with the counts' part as ``n_actions`` sparse
        ``(N, N)`` CSR matrices (float64 of the ``dtype`` values, zero entries not stored) and the
        pseudocount's share of each row, ``leak = pseudocount / row total`` ``(n_actions, N)``: memory of the
        stored counts, never ``N x N``. With ``pseudocount = 0`` the matrices are :meth:`dense_transitions`
        ``(0)`` entry for entry.
        """
        pseudocount = self.pseudocount if pseudocount is None else _check_pseudocount(pseudocount)
        totals = self.row_totals(pseudocount)
        totals = np.where(totals > 0, totals, 1.0)
        counts, offsets, n = self._counts, self.offsets, self.n_states
        # the blocks of one row group, side by side in column order, are that group's rows of a CSR matrix
        groups = np.searchsorted(counts.pairs[:, 0], np.arange(self.n_observations + 1)) if counts.num_pairs else None
        matrices = []
        for action in range(self.n_actions):
            row_nonzeros = np.zeros(n, dtype=np.int64)
            parts = []
            for g in range(self.n_observations if counts.num_pairs else 0):
                if groups[g] == groups[g + 1]:
                    continue
                rows = slice(offsets[g], offsets[g + 1])
                side_by_side = np.concatenate([counts.block(p)[action] for p in range(groups[g], groups[g + 1])], axis=1)
                scaled = (side_by_side / totals[action, rows, None]).astype(self.dtype)
                columns = np.concatenate([np.arange(offsets[h], offsets[h + 1]) for h in counts.pairs[groups[g]:groups[g + 1], 1]])
                stored = scaled != 0
                row_nonzeros[rows] = stored.sum(axis=1)
                parts.append((scaled[stored].astype(np.float64), np.broadcast_to(columns, stored.shape)[stored]))
            indptr = np.concatenate(([0], np.cumsum(row_nonzeros)))
            data = np.concatenate([d for d, _ in parts]) if parts else np.zeros(0)
            indices = np.concatenate([c for _, c in parts]).astype(np.int32) if parts else np.zeros(0, dtype=np.int32)
            del parts
            matrices.append(sparse.csr_matrix((data, indices, indptr), shape=(n, n)))
        leak = (pseudocount / totals).astype(self.dtype).astype(np.float64)
        return learning.SparseTransitions(matrices, leak)

    # ----------------------------------------------------------------------------------------- algorithms

    def step_bits(self, x, a) -> np.ndarray:
        """``(T,)``: ``-log2 p(x_t | x_{<t}, a_{<t})``; see :func:`models.cscg.learning.step_bits`."""
        x, a = self.check_sequence(x, a)
        return learning.step_bits(self.transition_blocks(x), x, a)

    def bits_per_step(self, x, a) -> float:
        """Mean of :meth:`step_bits`: ``-log2 p(x | a) / T``."""
        return float(self.step_bits(x, a).mean())

    def log_likelihood(self, x, a) -> float:
        """``ln p(x | a)``."""
        x, a = self.check_sequence(x, a)
        return learning.forward(self.transition_blocks(x), x, a).log_likelihood

    def filtered_belief(self, x, a) -> np.ndarray:
        """``(N,)``: the belief over clones after the last observation, ``p(z_{T-1} | x, a)``."""
        x, a = self.check_sequence(x, a)
        return learning.filtered_belief(self.transition_blocks(x), x, a)

    def expected_block_counts(self, x, a) -> TransitionBlocks:
        """E-step statistics over the observation pairs of ``x``, as blocks; they sum to ``T - 1``."""
        x, a = self.check_sequence(x, a)
        return learning.expected_counts(learning.forward(self.transition_blocks(x), x, a))

    def expected_counts(self, x, a) -> np.ndarray:
        """E-step statistics, dense ``(n_actions, N, N)`` ``[action, prev, next]`` (for small models)."""
        return self.expected_block_counts(x, a).dense()

    def em_step(self, x, a, checkpoint_every: int = 1) -> float:
        """One EM iteration in place; returns the bits per step of the model *before* the update.

        The old counts are released as soon as the forward pass has succeeded (the E-step replaces
        them), so at the peak only the transitions, the forward messages and the new counts are held.

        Args:
            checkpoint_every: ``k``: keep the forward messages of every ``k``-th step only, and compute
                the others again during the backward pass (:func:`factorgraph.chain.forward`): one more
                forward pass, for ``O((T / k + k) * M)`` memory of messages instead of ``O(T * M)``
                (``k`` near ``sqrt(T)`` keeps the least). The counts are the same.
        """
        x, a = self.check_sequence(x, a)
        fw = learning.forward(self.transition_blocks(x), x, a, checkpoint_every=checkpoint_every)
        self._counts = self._layout(np.zeros((0, 2), dtype=np.int64))  # the old counts are freed here
        self._counts = learning.expected_counts(fw)
        return float(learning.bits(fw.log_normalisers).mean())

    def learn_em(self, x, a, n_iter: int = 100, early_stop: bool = True, checkpoint_every: int = 1) -> list[float]:
        """Soft EM on the transitions; returns the bits per step of the model before each update
        (``checkpoint_every``: see :meth:`em_step`)."""
        x, a = self.check_sequence(x, a)
        history: list[float] = []
        for _ in range(_check_iterations(n_iter)):
            history.append(self.em_step(x, a, checkpoint_every))
            if learning.stop(history, early_stop):
                break
        return history

    def learn_viterbi(self, x, a, n_iter: int = 100, early_stop: bool = True) -> list[float]:
        """Viterbi training (hard counts of the decoded path); returns max-product bits per step before each update."""
        x, a = self.check_sequence(x, a)
        history: list[float] = []
        for _ in range(_check_iterations(n_iter)):
            transitions = self.transition_blocks(x)
            best = learning.viterbi_path(transitions, x, a, self.rng)
            self._counts = learning.path_counts(transitions, x, a, best.path)
            history.append(learning.max_product_bits(best, x.size))
            if learning.stop(history, early_stop):
                break
        return history

    def decode(self, x, a) -> np.ndarray:
        """``(T,)`` clone index at each step of the most probable clone path (ties by ``self.rng``)."""
        x, a = self.check_sequence(x, a)
        return learning.viterbi_path(self.transition_blocks(x), x, a, self.rng).path

    def learn_emissions(self, x, a, n_iter: int = 100) -> tuple[list[float], np.ndarray]:
        """Re-learn emissions with the transitions fixed; returns ``(history, E[clone, observation])``
        (:func:`models.cscg.learning.learn_emissions`, on :meth:`transition_matrices`: the messages are
        ``(T, N)``, the transitions those of the stored counts). The model is not changed."""
        x, a = self.check_sequence(x, a)
        n_iter = _check_iterations(n_iter)
        return learning.learn_emissions(self.transition_matrices(), x, a, self.n_observations, self.pseudocount,
                                        n_iter)

    def graph(self) -> planning.CSCGGraph:
        """The model's transitions as the planner's :class:`~models.cscg.planning.CSCGGraph` (a snapshot of
        the layout; the tables are read when the planner asks)."""
        return planning.CSCGGraph(
            lambda free: self.transition_matrices(0.0).matrices if free else self.dense_transitions().astype(np.float64),
            self.n_states, self.n_actions)

    def bridge(self, belief, targets, max_steps: int = 100) -> planning.Path | None:
        """Most probable shortest path from ``belief`` to any of ``targets``, ignoring pseudocount mass
        (:class:`planners.viterbi.ViterbiPlanner`; see :func:`models.cscg.planning.bridge`), ties by ``self.rng``."""
        return planning.bridge(self.graph(), belief, targets, max_steps, self.rng)

    def __repr__(self) -> str:
        return (
            f"CSCG({self.n_observations} observations, {self.n_states} clones, {self.n_actions} actions, "
            f"pseudocount={self.pseudocount:g}, {self._counts.num_pairs} blocks)"
        )

"""Action-dependent ``(A, N, N)`` arrays stored as the blocks between groups of states that are used.

The ``N`` states are partitioned into ``G`` groups of contiguous states (a CSCG's clones of each
observation): group ``g`` owns the states ``group_offsets[g] .. group_offsets[g + 1] - 1``, ``M_g`` of
them. Only some ``(g, h)`` pairs of groups are stored, each as one ``(A, M_g, M_h)`` block:
``block[a, r, k]`` is the entry ``[a, group_offsets[g] + r, group_offsets[h] + k]`` of the dense array.
Entries of pairs not stored are zero. Memory is that of the stored blocks, whatever ``N``.

The chain kernel (:mod:`factorgraph.chain`) takes transitions in this form
(``transitions[a, prev, next] = p(z_{t+1} = next | z_t = prev, a)``) and returns expected transition
counts in the same form, over the same pairs.

Layout: the blocks are concatenated in the order of ``pairs`` (sorted by ``(g, h)``) in one flat,
C-contiguous ``values`` array, float64 or float32; block ``p`` is ``values[starts[p]:starts[p + 1]]``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLOAT_TYPES = (np.float64, np.float32)
"""The element types the chain kernel computes in."""


@dataclass(frozen=True)
class TransitionBlocks:
    """A block-sparse ``(num_actions, N, N)`` array (module docstring).

    Args:
        group_offsets: ``(G + 1,)`` ints, ``0 = group_offsets[0] < ... < group_offsets[G] = N``.
        pairs: ``(P, 2)`` ints, the stored ``(g, h)`` group pairs, distinct, in increasing ``(g, h)`` order.
        values: flat, ``sum_p A * M_g * M_h`` entries, float64 or float32 (kept as given, not copied
            when already C-contiguous of that type).
        num_actions: ``A >= 1``.

    Raises:
        TypeError / ValueError: naming the argument that does not fit.
    """

    group_offsets: np.ndarray
    pairs: np.ndarray
    values: np.ndarray
    num_actions: int
    starts: np.ndarray = field(init=False, repr=False)
    keys: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        offsets = _integers(self.group_offsets, "group_offsets")
        if offsets.ndim != 1 or offsets.size < 2 or offsets[0] != 0 or (np.diff(offsets) < 1).any():
            raise ValueError("group_offsets must be 1-D, start at 0 and increase strictly (every group non-empty), "
                             f"got {offsets.tolist() if offsets.size < 20 else offsets.shape}")
        pairs = _integers(self.pairs, "pairs")
        if pairs.size == 0:
            pairs = pairs.reshape(0, 2)
        groups = offsets.size - 1
        if pairs.ndim != 2 or pairs.shape[1] != 2:
            raise ValueError(f"pairs must have shape (P, 2) of (group, next group), got {pairs.shape}")
        if pairs.size and (pairs.min() < 0 or pairs.max() >= groups):
            raise ValueError(f"pairs must hold group indices in [0, {groups}), got {pairs.min()}..{pairs.max()}")
        keys = pairs[:, 0] * groups + pairs[:, 1]
        if (np.diff(keys) <= 0).any():
            raise ValueError("pairs must be distinct and sorted by (group, next group)")
        if isinstance(self.num_actions, (bool, np.bool_)) or not isinstance(self.num_actions, (int, np.integer)) \
                or self.num_actions < 1:
            raise ValueError(f"num_actions must be an int >= 1, got {self.num_actions!r}")
        values = np.asarray(self.values)
        if values.dtype not in FLOAT_TYPES:
            raise TypeError(f"values must be float64 or float32, got dtype {values.dtype}")
        sizes = np.diff(offsets)
        starts = np.zeros(pairs.shape[0] + 1, dtype=np.int64)
        np.cumsum(int(self.num_actions) * sizes[pairs[:, 0]] * sizes[pairs[:, 1]], out=starts[1:])
        if values.shape != (starts[-1],):
            raise ValueError(f"values must be flat with {starts[-1]} entries (num_actions * M_g * M_h summed over "
                             f"pairs), got shape {values.shape}")
        object.__setattr__(self, "group_offsets", offsets)
        object.__setattr__(self, "pairs", pairs)
        object.__setattr__(self, "values", np.ascontiguousarray(values))
        object.__setattr__(self, "num_actions", int(self.num_actions))
        object.__setattr__(self, "starts", starts)
        object.__setattr__(self, "keys", keys)

    @classmethod
    def from_dense(cls, array, group_offsets, dtype=np.float64) -> "TransitionBlocks":
        """The blocks of a dense ``(A, N, N)`` array that hold any non-zero entry."""
        array = np.asarray(array)
        offsets = _integers(group_offsets, "group_offsets")
        if array.ndim != 3 or array.shape[1:] != (offsets[-1], offsets[-1]):
            raise ValueError(f"array must have shape (A, N, N) with N = group_offsets[-1] = {offsets[-1]}, "
                             f"got {array.shape}")
        pairs, blocks = [], []
        for g in range(offsets.size - 1):
            for h in range(offsets.size - 1):
                block = array[:, offsets[g]:offsets[g + 1], offsets[h]:offsets[h + 1]]
                if block.any():
                    pairs.append((g, h))
                    blocks.append(block.ravel())
        values = np.concatenate(blocks).astype(dtype) if blocks else np.zeros(0, dtype=dtype)
        return cls(offsets, np.array(pairs, dtype=np.int64).reshape(-1, 2), values, array.shape[0])

    @property
    def num_groups(self) -> int:
        return self.group_offsets.size - 1

    @property
    def num_states(self) -> int:
        return int(self.group_offsets[-1])

    @property
    def num_pairs(self) -> int:
        return self.pairs.shape[0]

    @property
    def dtype(self) -> np.dtype:
        return self.values.dtype

    def block_shape(self, p: int) -> tuple[int, int, int]:
        """``(A, M_g, M_h)`` of block ``p``."""
        g, h = self.pairs[p]
        sizes = np.diff(self.group_offsets)
        return self.num_actions, int(sizes[g]), int(sizes[h])

    def block(self, p: int) -> np.ndarray:
        """View of block ``p`` (pair ``pairs[p]``), ``(A, M_g, M_h)``."""
        return self.values[self.starts[p]:self.starts[p + 1]].reshape(self.block_shape(p))

    def index(self, g: int, h: int) -> int:
        """The position of pair ``(g, h)`` in ``pairs``, or -1 when it is not stored."""
        key = g * self.num_groups + h
        p = int(np.searchsorted(self.keys, key))
        return p if p < self.keys.size and self.keys[p] == key else -1

    def with_values(self, values: np.ndarray) -> "TransitionBlocks":
        """The same pairs holding other ``values`` (e.g. counts in the layout of transitions)."""
        return TransitionBlocks(self.group_offsets, self.pairs, values, self.num_actions)

    def dense(self) -> np.ndarray:
        """The dense ``(A, N, N)`` array (a new array; for checks and small models)."""
        offsets = self.group_offsets
        out = np.zeros((self.num_actions, self.num_states, self.num_states), dtype=self.dtype)
        for p, (g, h) in enumerate(self.pairs):
            out[:, offsets[g]:offsets[g + 1], offsets[h]:offsets[h + 1]] = self.block(p)
        return out


def _integers(value, name: str) -> np.ndarray:
    array = np.asarray(value)
    if array.size and (array.dtype == bool or not np.issubdtype(array.dtype, np.integer)):
        raise TypeError(f"{name} must hold integers, got dtype {array.dtype}")
    return np.ascontiguousarray(array, dtype=np.int64)

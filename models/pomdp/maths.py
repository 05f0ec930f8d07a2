"""Small numerical helpers shared by the POMDP modules."""

from __future__ import annotations

import numpy as np


def softmax(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Normalised ``exp(x)`` over ``axis`` (log space in, linear space out), shifted by the max for stability."""
    e = np.exp(x - np.maximum.reduce(x, axis=axis, keepdims=True))  # x.max and e.sum without their wrappers
    return e / np.add.reduce(e, axis=axis, keepdims=True)


class SharedTable:
    """One table that :func:`factorgraph.kernel.contract` shares across a batch of beliefs.

    ``contract`` takes a table of batch 1 against messages of batch ``B`` (one matrix product for a
    pairwise table), so :attr:`batched` is the table with a leading axis of length 1 (a view, no copy).

    Args:
        table: ``(...)``, the table without a batch axis.
    """

    def __init__(self, table: np.ndarray):
        self.table = table
        self.batched = table[None]

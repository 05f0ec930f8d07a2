"""What each cell of a map holds, learnt from views as Dirichlet counts over MiniGrid's cell codes.

A cell's content is one code ``(object type, colour, state)`` (`envs.egocentric`) out of the
:data:`CODES` codes a view can show (``unseen`` excluded). Its belief is a Dirichlet: the views counted there,
``n[c, k]`` (``n[c]`` in all), plus a prior of total weight ``alpha`` spread as the whole map's codes are,
``g[k] = (N[k] + 1 / CODES) / (N + 1)`` with ``N[k] = sum_c n[c, k]`` (a cell never seen is expected to be
what cells mostly are, a wall or a floor, and a code never seen anywhere is all but excluded). The probability
that a view shows code ``k`` at cell ``c`` is the Dirichlet's predictive, ``(n[c, k] + alpha * g[k]) / (n[c] +
alpha)``. A view seen with probability ``w`` (the agent unsure where it stood) adds ``w``.

Only the codes seen somewhere get a column: ``counts[i, j, m]`` is the count of code :attr:`CellCounts.codes`
``[m]``, so memory grows with the cells and with the kinds of cell seen, not with the whole code space.
"""

from __future__ import annotations

import numpy as np

from aifgraph.envs.egocentric import OBJECT_TYPES
from aifgraph.envs.palette import MAX_COLOURS

STATES = 3
"""MiniGrid's door states: open, closed, locked."""
CODES = (OBJECT_TYPES - 1) * MAX_COLOURS * STATES
"""The codes a view can show in a cell: every object type but ``unseen``, every colour index an observation can
carry (`envs.palette`), every state."""

SEEN = 0.5
"""A cell counts as seen once the views counted there add up to this (more likely seen than not)."""


def flat_codes(codes: np.ndarray) -> np.ndarray:
    """``(...)`` ints: one number per code of ``codes`` ``(..., 3)``."""
    codes = np.asarray(codes, dtype=np.int64)
    return (codes[..., 0] * MAX_COLOURS + codes[..., 1]) * STATES + codes[..., 2]


class CellCounts:
    """Dirichlet counts over cell codes on a canvas of ``(W, H)`` cells (module docstring).

    Args:
        alpha: the prior's total weight in each cell (> 0).

    Attributes:
        counts: ``(W, H, M)`` float64, the counts of the ``M`` codes seen so far, in :attr:`codes`' order.
        totals: ``(W, H)`` float64, ``counts.sum(axis=2)``.
        code_totals: ``(M,)`` float64, ``counts.sum(axis=(0, 1))``.
        codes: ``(M, 3)`` uint8, the codes the columns count.
    """

    def __init__(self, alpha: float, shape: tuple[int, int] = (1, 1)) -> None:
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not np.isfinite(alpha) or alpha <= 0:
            raise ValueError(f"alpha must be a finite number > 0, got {alpha!r}")
        self.alpha = float(alpha)
        self.counts = np.zeros((*shape, 0))
        self.totals = np.zeros(shape)
        self.code_totals = np.zeros(0)
        self.codes = np.zeros((0, 3), dtype=np.uint8)
        self._column = np.full(OBJECT_TYPES * MAX_COLOURS * STATES, -1, dtype=np.int64)

    def pad(self, pads: tuple[tuple[int, int], tuple[int, int]]) -> None:
        """Grow the canvas by ``pads`` (``np.pad``'s form for the two cell axes); new cells hold no counts."""
        self.counts = np.pad(self.counts, (*pads, (0, 0)))
        self.totals = np.pad(self.totals, pads)

    def _columns(self, codes: np.ndarray) -> np.ndarray:
        """The column of each code of ``codes`` ``(m, 3)``, adding columns for codes not seen before."""
        flat = flat_codes(codes)
        fresh = self._column[flat] < 0
        if fresh.any():
            fresh = np.unique(flat[fresh])
            self._column[fresh] = self.codes.shape[0] + np.arange(fresh.size)
            new_codes = np.stack([fresh // (MAX_COLOURS * STATES), fresh // STATES % MAX_COLOURS,
                                  fresh % STATES], axis=1).astype(np.uint8)
            self.codes = np.concatenate([self.codes, new_codes])
            self.counts = np.concatenate([self.counts, np.zeros((*self.totals.shape, fresh.size))], axis=2)
            self.code_totals = np.concatenate([self.code_totals, np.zeros(fresh.size)])
        return self._column[flat]

    def add(self, i: np.ndarray, j: np.ndarray, codes: np.ndarray, weights: np.ndarray) -> None:
        """Count code ``codes[r]`` ``(m, 3)`` at canvas cell ``(i[r], j[r])`` with weight ``weights[r]``."""
        columns = self._columns(codes)
        np.add.at(self.counts, (i, j, columns), weights)
        np.add.at(self.totals, (i, j), weights)
        np.add.at(self.code_totals, columns, weights)

    def keep(self, i: np.ndarray, j: np.ndarray, shares: np.ndarray) -> None:
        """Scale the counts at canvas cells ``(i[r], j[r])`` by ``shares[r]`` (a cell the agent acted on is
        forgotten in the share of belief that it was that cell)."""
        np.multiply.at(self.counts, (i, j), np.asarray(shares, dtype=float)[:, None])
        np.multiply.at(self.totals, (i, j), shares)
        self.code_totals = self.counts.sum(axis=(0, 1))

    def log_predictive(self, i: np.ndarray, j: np.ndarray, codes: np.ndarray) -> np.ndarray:
        """``log P(a view shows codes[..., :] at canvas cell (i, j))`` (the Dirichlet's predictive, module
        docstring), for arrays ``i``, ``j`` of one shape and ``codes`` of that shape plus ``(3,)``."""
        column = self._column[flat_codes(codes)]
        known = column >= 0
        column = np.maximum(column, 0)
        seen = np.where(known, self.counts[i, j, column], 0.0) if self.codes.size else np.zeros(np.shape(i))
        everywhere = np.where(known, self.code_totals[column], 0.0) if self.codes.size else np.zeros(np.shape(i))
        base = (everywhere + 1 / CODES) / (self.code_totals.sum() + 1)
        return np.log(seen + self.alpha * base) - np.log(self.totals[i, j] + self.alpha)

    def most_likely(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """``(m, 3)`` uint8: the most counted code at each canvas cell ``(i[r], j[r])`` (the first of equals in
        :attr:`codes`' order), ``(0, 0, 0)`` (``unseen``) where the views counted there add up to less than
        :data:`SEEN`."""
        out = np.zeros((len(i), 3), dtype=np.uint8)
        counted = self.totals[i, j] >= SEEN
        if counted.any():
            out[counted] = self.codes[np.argmax(self.counts[i[counted], j[counted]], axis=1)]
        return out

"""The one contraction kernel: a batch of factor tables times incoming messages, eliminated by a semiring.

Every inference algorithm in :mod:`factorgraph` computes its factor-to-variable messages, factor
beliefs and expectations through :func:`contract`; none has a contraction of its own.

Conventions: linear space (non-negative tables and messages); a leading batch axis so that many
factors of the same shape are contracted in one call (the flat layout message passing uses).

The call belief propagation makes most, a pairwise table times the message on one axis, keeping
the other, runs in a compiled loop (:func:`_pairwise_message`); every other call is one ``einsum``
(sum) or a broadcast product and reduction (max). Both compute the same thing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit

from .semiring import SUM, Semiring

_LETTERS = "abcdefghijklmnopqrstuvwxyz"


def contract(
    table: np.ndarray,
    messages: Sequence[np.ndarray | None],
    keep: int | tuple[int, ...] | None,
    semiring: Semiring = SUM,
) -> np.ndarray:
    """Multiply ``table`` by one message per axis and eliminate every axis not in ``keep``.

    Args:
        table: shape ``(B, d_0, ..., d_{k-1})``: ``B`` factors over ``k`` variables each.
        messages: ``k`` entries; entry ``i`` is ``None`` (no message, i.e. all ones) or an array of
            shape ``(B, d_i)`` multiplied along axis ``i``.
        keep: the factor axis (or tuple of axes, in the order wanted) left in the result; ``None``
            eliminates all of them.
        semiring: how axes are eliminated (:data:`~factorgraph.semiring.SUM` or ``MAX``).

    Returns:
        Shape ``(B, d_keep...)``, or ``(B,)`` when ``keep`` is ``None``. Not normalised. Always a new
        array, never a view of ``table``, so callers may write into it.
    """
    k = table.ndim - 1
    if len(messages) != k:
        raise ValueError(f"messages must have one entry per factor axis ({k}), got {len(messages)}")
    kept = () if keep is None else ((keep,) if isinstance(keep, (int, np.integer)) else tuple(keep))
    if k == 2 and len(kept) == 1 and kept[0] in (0, 1) and messages[kept[0]] is None:
        other = 1 - int(kept[0])
        if messages[other] is not None:
            expected = (table.shape[0], table.shape[1 + other])
            if messages[other].shape != expected:
                raise ValueError(f"message on axis {other} has shape {messages[other].shape}, expected {expected}")
            table = np.asarray(table, dtype=np.float64)
            message = np.asarray(messages[other], dtype=np.float64)
            return _pairwise_message(table, message, int(kept[0]), semiring.code)
    if semiring.code == 0:
        axes = _LETTERS[:k]
        operands = [table]
        subscripts = ["z" + axes]
        for i, m in enumerate(messages):
            if m is not None:
                operands.append(m)
                subscripts.append("z" + axes[i])
        out = "z" + "".join(axes[i] for i in kept)
        result = np.einsum(",".join(subscripts) + "->" + out, *operands, optimize=len(operands) > 2)
        return result.copy() if np.may_share_memory(result, table) else result
    product = table
    for i, m in enumerate(messages):
        if m is not None:
            shape = [m.shape[0]] + [1] * k
            shape[i + 1] = m.shape[1]
            product = product * m.reshape(shape)
    eliminated = tuple(1 + i for i in range(k) if i not in kept)
    reduced = semiring.eliminate(product, eliminated) if eliminated else product
    if reduced is table:
        reduced = table.copy()
    remaining = [i for i in range(k) if i in kept]
    order = [0] + [1 + remaining.index(i) for i in kept]
    return np.transpose(reduced, order) if order != sorted(order) else reduced


@njit(cache=True)
def _pairwise_message(table, message, keep, code):
    """``out[b, i] = (+)_j table[b, i, j] * message[b, j]`` (``keep == 0``) or
    ``out[b, j] = (+)_i table[b, i, j] * message[b, i]`` (``keep == 1``), ``(+)`` a sum
    (``code == 0``) or a max (``code == 1``; zero is its identity on non-negative values)."""
    batch, rows, cols = table.shape
    if keep == 0:
        out = np.zeros((batch, rows))
        for b in range(batch):
            for i in range(rows):
                for j in range(cols):
                    value = table[b, i, j] * message[b, j]
                    out[b, i] = out[b, i] + value if code == 0 else max(out[b, i], value)
    else:
        out = np.zeros((batch, cols))
        for b in range(batch):
            for i in range(rows):
                weight = message[b, i]
                for j in range(cols):
                    value = table[b, i, j] * weight
                    out[b, j] = out[b, j] + value if code == 0 else max(out[b, j], value)
    return out

"""The batched contraction: a batch of factor tables times incoming messages, eliminated by a semiring.

:func:`contract` serves callers that hold tables as batches of one shape: the models' filtering and
planning, MAP backtracking, mean field's read-outs. Belief propagation's messages and factor beliefs,
over every shape of a graph at once, are the compiled loops of :mod:`factorgraph.messages` (the
tests check both against each other).

Conventions: linear space (non-negative tables and messages); a leading batch axis so that many
factors of the same shape are contracted in one call.

A pairwise table times the message on one axis, keeping the other, runs in a compiled loop
(:func:`_pairwise_message`); every other call is one ``einsum`` (sum) or a broadcast product and
reduction (max). Both compute the same thing.

Precision: the result has numpy's dtype of the operands (float32 tables with float32 messages stay
float32, so a caller can compute in float32); the compiled loop is float64, so a float32 pairwise call
takes the ``einsum`` instead.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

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
        table: shape ``(B, d_0, ..., d_{k-1})``: ``B`` factors over ``k`` variables each; or
            ``(1, d_0, ..., d_{k-1})``, one table shared by a batch of messages (``B`` taken from them).
        messages: ``k`` entries; entry ``i`` is ``None`` (no message, i.e. all ones) or an array of
            shape ``(B, d_i)`` multiplied along axis ``i``.
        keep: the factor axis (or tuple of axes, in the order wanted) left in the result; ``None``
            eliminates all of them.
        semiring: how axes are eliminated (:data:`~aifgraph.factorgraph.semiring.SUM` or ``MAX``).

    Returns:
        Shape ``(B, d_keep...)``, or ``(B,)`` when ``keep`` is ``None``. Not normalised. Always a new
        array, never a view of ``table``, so callers may write into it.
    """
    k = table.ndim - 1
    if len(messages) != k:
        raise ValueError(f"messages must have one entry per factor axis ({k}), got {len(messages)}")
    kept = () if keep is None else ((keep,) if isinstance(keep, (int, np.integer)) else tuple(keep))
    batch = next((m.shape[0] for m in messages if m is not None), table.shape[0])
    if table.shape[0] == 1 and batch != 1:
        return _contract_shared(table[0], messages, kept, semiring, batch)
    if k == 2 and len(kept) == 1 and kept[0] in (0, 1) and messages[kept[0]] is None:
        other = 1 - int(kept[0])
        if messages[other] is not None and np.result_type(table, messages[other]) != np.float32:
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
        result = _einsum(",".join(subscripts) + "->" + out, operands)
        return result.copy() if np.may_share_memory(result, table) else result
    return _max_product(table, messages, kept)


def bind_contract(
    table: np.ndarray,
    messages: Sequence[np.ndarray | None],
    keep: int | tuple[int, ...] | None,
    semiring: Semiring = SUM,
) -> Callable[[Sequence[np.ndarray | None]], np.ndarray]:
    """:func:`contract` of ``table`` with its route chosen once, for callers that repeat it with new messages.

    ``messages`` are an example: the returned function takes messages of the same shapes and dtypes
    (the ones given included) and returns what ``contract(table, messages, keep, semiring)`` returns,
    number for number. The pairwise route's checks and the table's conversion are done here, once;
    every other route calls :func:`contract` as it is.
    """
    k = table.ndim - 1
    kept = () if keep is None else ((keep,) if isinstance(keep, (int, np.integer)) else tuple(keep))
    batch = next((m.shape[0] for m in messages if m is not None), table.shape[0]) if len(messages) == k else None
    pairwise = (
        batch is not None
        and not (table.shape[0] == 1 and batch != 1)
        and k == 2
        and len(kept) == 1
        and kept[0] in (0, 1)
        and messages[kept[0]] is None
        and messages[1 - int(kept[0])] is not None
        and np.result_type(table, messages[1 - int(kept[0])]) != np.float32
        and messages[1 - int(kept[0])].shape == (table.shape[0], table.shape[2 - int(kept[0])])
    )
    if not pairwise:
        return lambda given: contract(table, given, keep, semiring)
    other, axis, code = 1 - int(kept[0]), int(kept[0]), semiring.code
    table64 = np.asarray(table, dtype=np.float64)
    return lambda given: _pairwise_message(table64, np.asarray(given[other], dtype=np.float64), axis, code)


def _max_product(table, messages, kept):
    """The max-semiring contraction: broadcast product, max over the eliminated axes."""
    k = table.ndim - 1
    product = table
    for i, m in enumerate(messages):
        if m is not None:
            shape = [m.shape[0]] + [1] * k
            shape[i + 1] = m.shape[1]
            product = product * m.reshape(shape)
    eliminated = tuple(1 + i for i in range(k) if i not in kept)
    reduced = np.max(product, axis=eliminated) if eliminated else product
    if reduced is table:
        reduced = table.copy()
    remaining = [i for i in range(k) if i in kept]
    order = [0] + [1 + remaining.index(i) for i in kept]
    return np.transpose(reduced, order) if order != sorted(order) else reduced


def _contract_shared(table, messages, kept, semiring, batch):
    """:func:`contract` with one table ``(d_0, ..., d_{k-1})`` shared by ``batch`` sets of messages.

    A pairwise table with one message is a matrix product (BLAS); other sum contractions are one
    ``einsum`` with the table unbatched; max contractions broadcast the table."""
    k = table.ndim
    given = [i for i, m in enumerate(messages) if m is not None]
    for i in given:
        if messages[i].shape != (batch, table.shape[i]):
            raise ValueError(f"message on axis {i} has shape {messages[i].shape}, expected {(batch, table.shape[i])}")
    if semiring.code == 1:
        return _max_product(np.broadcast_to(table, (batch, *table.shape)), messages, kept)
    if k == 2 and len(given) == 1 and kept == (1 - given[0],):
        message = np.asarray(messages[given[0]])
        message = message if message.dtype.kind == "f" else message.astype(np.float64)
        return message @ table.T if given[0] == 1 else message @ table
    axes = _LETTERS[:k]
    operands = [table] + [messages[i] for i in given]
    subscripts = [axes] + ["z" + axes[i] for i in given]
    out = "z" + "".join(axes[i] for i in kept)
    return _einsum(",".join(subscripts) + "->" + out, operands)


try:  # numpy's own steps of an einsum along a path (numpy >= 2.3), to run a cached plan without re-planning
    from numpy._core.einsumfunc import bmm_einsum as _bmm_einsum, c_einsum as _c_einsum
except ImportError:  # pragma: no cover - older numpy: np.einsum with the cached path
    _bmm_einsum = _c_einsum = None

_EINSUM_PATHS: dict = {}


def _einsum(subscripts: str, operands: list) -> np.ndarray:
    """``np.einsum`` with the contraction order planned once per (subscripts, shapes) and cached.

    With numpy's step functions available, the cached plan (numpy's contraction list of that path) is
    run as ``np.einsum(..., optimize=path)`` runs it, the same steps in the same order, without
    ``np.einsum`` planning it again on every call. Those are numpy's private functions: the plan is kept
    only when its first run equals ``np.einsum``'s answer bit for bit, else ``np.einsum`` runs each call."""
    if len(operands) <= 2:
        return np.einsum(subscripts, *operands) if _c_einsum is None else _c_einsum(subscripts, *operands)
    key = (subscripts, tuple(o.shape for o in operands))
    plan = _EINSUM_PATHS.get(key)
    if plan is None:
        path = np.einsum_path(subscripts, *operands, optimize="greedy")[0]
        expected = np.einsum(subscripts, *operands, optimize=path)
        steps = None
        if _bmm_einsum is not None:
            try:  # numpy's private plan; kept only if it gives np.einsum's answer bit for bit
                steps = [(c[0], c[1]) for c in np.einsum_path(subscripts, *operands, optimize=path,
                                                              einsum_call=True)[1]]
                if not np.array_equal(_run_steps(steps, operands), expected):
                    steps = None
            except (TypeError, ValueError, IndexError):
                steps = None
        _EINSUM_PATHS[key] = (path, steps)
        return expected
    path, steps = plan
    if steps is None:
        return np.einsum(subscripts, *operands, optimize=path)
    return _run_steps(steps, operands)


def _run_steps(steps: list, operands: list) -> np.ndarray:
    """The steps of an einsum plan (numpy's contraction list: the operands each takes, its subscripts) run
    in order, as ``np.einsum(..., optimize=path)`` runs them."""
    operands = [np.asanyarray(o) for o in operands]
    for inds, step in steps:
        taken = [operands.pop(x) for x in inds]
        operands.append(_bmm_einsum(step, *taken) if len(taken) == 2 else _c_einsum(step, *taken))
    return operands[0]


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

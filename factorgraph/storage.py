"""Arrays whose axes can grow in place, with spare capacity.

A factor table over variables that gain states one at a time must not be copied whole at every
growth. :class:`GrowableArray` keeps a buffer larger than the logical shape (capacity doubles on each
axis when exceeded), so a growth of ``k`` states writes only the new entries, plus an amortised copy
when the capacity doubles. ``array`` is a view of the logical part of the buffer.
"""

from __future__ import annotations

import numpy as np


class GrowableArray:
    """An n-dimensional array (float64 unless told otherwise) with spare capacity along every axis.

    Args:
        values: initial contents; copied, in C order (a transposed array's copy too), as the flat
            layout lays tables out.
        dtype: element type of the buffer (e.g. ``np.int64`` for index tables); float64 by default.
    """

    def __init__(self, values: np.ndarray, dtype=np.float64):
        values = np.asarray(values, dtype=dtype)
        self._buffer = np.array(values, dtype=dtype, copy=True, order="C")
        self._shape = values.shape
        self._view = self._buffer

    @classmethod
    def adopt(cls, values: np.ndarray) -> GrowableArray:
        """A GrowableArray over ``values`` itself, not a copy: the caller hands the array over."""
        array = object.__new__(cls)
        array._buffer = values
        array._shape = values.shape
        array._view = values
        return array

    def __getstate__(self) -> dict:
        """The buffer and the logical shape: ``array`` is made again as a view of the buffer on unpickling
        and ``copy.deepcopy`` (copied on its own, it would stop being one, and writes through it would be
        lost at the next growth)."""
        return {"buffer": self._buffer, "shape": self._shape}

    def __setstate__(self, state: dict) -> None:
        self._buffer = state["buffer"]
        self._shape = tuple(state["shape"])
        self._view = self._buffer[tuple(slice(0, n) for n in self._shape)]

    @property
    def shape(self) -> tuple[int, ...]:
        return self._shape

    @property
    def ndim(self) -> int:
        return len(self._shape)

    @property
    def capacity(self) -> tuple[int, ...]:
        """Allocated size along each axis (at least ``shape``)."""
        return self._buffer.shape

    @property
    def array(self) -> np.ndarray:
        """A writable view of the logical contents, shape ``shape`` (the same view until the next growth)."""
        return self._view

    def grow(self, axis: int, k: int, fill: float | np.ndarray = 0.0, exact: bool = False) -> None:
        """Append ``k`` entries along ``axis``, set to ``fill``.

        ``fill`` is a scalar or an array broadcastable to the new slab, whose shape is ``shape`` with
        ``k`` on ``axis``. Existing entries are not touched; the buffer is reallocated (capacity at
        least doubled on ``axis``) only when it is full; with ``exact``, to the new size on ``axis`` with no
        spare capacity there (so that a reshape merging that axis with the next stays a view).
        """
        if not 0 <= axis < self.ndim:
            raise ValueError(f"axis must be in [0, {self.ndim}), got {axis}")
        old = self._shape[axis]
        new = old + k
        if new > self._buffer.shape[axis] or exact and new != self._buffer.shape[axis]:
            capacity = list(self._buffer.shape)
            capacity[axis] = new if exact else max(new, 2 * capacity[axis], 4)
            buffer = np.zeros(capacity, dtype=self._buffer.dtype)
            region = tuple(slice(0, min(a, b)) for a, b in zip(self._buffer.shape, capacity))
            buffer[region] = self._buffer[region]
            self._buffer = buffer
        shape = list(self._shape)
        shape[axis] = new
        self._shape = tuple(shape)
        self._view = self._buffer[tuple(slice(0, n) for n in self._shape)]
        slab = [slice(0, n) for n in self._shape]
        slab[axis] = slice(old, new)
        self._buffer[tuple(slab)] = fill

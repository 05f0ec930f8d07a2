"""Fixtures shared by the test folders."""

import numpy as np
import pytest

from aifgraph.envs.egocentric import CLOSED, DOOR, EMPTY, GOAL, LOCKED, OPEN, WALL

GRID_CODES = {"#": (WALL, 0, 0), ".": (EMPTY, 0, 0), "o": (DOOR, 0, OPEN), "c": (DOOR, 0, CLOSED),
              "l": (DOOR, 0, LOCKED), "g": (GOAL, 0, 0)}
"""The characters of :func:`grid_of`'s rows: # wall, . empty, o open door, c closed door, l locked door, g goal."""


@pytest.fixture
def grid_of():
    """``grid_of(rows)``: an encoded MiniGrid grid ``[x, y]`` (object, colour, state) from rows of characters
    (:data:`GRID_CODES`), row ``y`` the ``y``-th string."""

    def encode(rows: list[str]) -> np.ndarray:
        return np.array([[GRID_CODES[ch] for ch in row] for row in rows], dtype=np.uint8).transpose(1, 0, 2)

    return encode

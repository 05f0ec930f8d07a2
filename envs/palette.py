"""Floor colours: names and RGB for every colour index, without touching MiniGrid's colour tables.

Indices 0..15 are the paper's colours (docs/paper_agent.md, section 1). Their RGB is the colour a floor tile shows.
For the six colours MiniGrid knows (red, green, blue, purple, yellow, grey) it is exactly the shade MiniGrid's own
``Floor`` tile draws (half its wall colour), so a room floor and a MiniGrid floor of the same colour render to the
same tile: MiniGrid caches tiles by their encoding, and the two can share that cache without either looking
wrong. Indices from 16 on are generated: golden-ratio hue steps over a few saturation and brightness levels, each
named ``"colour <index>"``; they are all distinct from one another and from the first 16 (checked up to 255 by
the tests, the largest index a MiniGrid observation can carry).
"""

from __future__ import annotations

import colorsys

import numpy as np

_NAMED = (
    ("red", (127, 0, 0)),
    ("green", (0, 127, 0)),
    ("blue", (0, 0, 127)),
    ("purple", (56, 19, 97)),
    ("yellow", (127, 127, 0)),
    ("grey", (50, 50, 50)),
    ("brown", (150, 90, 40)),
    ("magenta", (255, 0, 255)),
    ("khaki", (240, 230, 140)),
    ("lilac", (210, 140, 220)),
    ("turquoise", (64, 224, 208)),
    ("orange", (255, 140, 0)),
    ("light pink", (255, 182, 193)),
    ("olive", (85, 107, 47)),
    ("light green", (144, 238, 144)),
    ("lavender", (170, 170, 255)),
)

COLOUR_NAMES: tuple[str, ...] = tuple(name for name, _ in _NAMED)
"""Names of colour indices 0..15."""
MAX_COLOURS = 256
"""Colour indices a MiniGrid observation can carry (its encoding is uint8): a layout's colours are below it."""

_GOLDEN_RATIO = (5**0.5 - 1) / 2
_GENERATED_SATURATION = (0.9, 0.5)
_GENERATED_VALUE = (0.95, 0.7, 0.45)


def colour_name(index: int) -> str:
    """Name of colour ``index`` (``"red"`` .. ``"lavender"`` for 0..15, then ``"colour <index>"``)."""
    index = _checked_index(index)
    return COLOUR_NAMES[index] if index < len(COLOUR_NAMES) else f"colour {index}"


def colour_rgb(index: int) -> tuple[int, int, int]:
    """RGB (0..255 each) of colour ``index`` as a floor tile shows it."""
    index = _checked_index(index)
    if index < len(_NAMED):
        return _NAMED[index][1]
    step = index - len(_NAMED)
    hue = (step * _GOLDEN_RATIO) % 1.0
    saturation = _GENERATED_SATURATION[step % len(_GENERATED_SATURATION)]
    value = _GENERATED_VALUE[(step // len(_GENERATED_SATURATION)) % len(_GENERATED_VALUE)]
    red, green, blue = colorsys.hsv_to_rgb(hue, saturation, value)
    return round(red * 255), round(green * 255), round(blue * 255)


def palette(n_colours: int) -> np.ndarray:
    """``(n_colours, 3)`` uint8, the RGB of colours ``0 .. n_colours - 1``."""
    if isinstance(n_colours, bool) or not isinstance(n_colours, (int, np.integer)) or n_colours < 0:
        raise ValueError(f"n_colours must be a non-negative int, got {n_colours!r}")
    return np.array([colour_rgb(i) for i in range(n_colours)], dtype=np.uint8).reshape(n_colours, 3)


def _checked_index(index: object) -> int:
    if isinstance(index, (bool, np.bool_)) or not isinstance(index, (int, np.integer)) or index < 0:
        raise ValueError(f"index must be a non-negative int (a colour index), got {index!r}")
    return int(index)

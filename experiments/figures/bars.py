"""The paper's two bar charts: steps until the structure is learned, and until every room is visited, per
world, for every agent and the oracle, on a log scale with standard deviations as error bars. A second panel
shows the paper's published means (no error bars: none were published) so the two can be compared."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps

from aifgraph.experiments.summary import (PUBLISHED_COUNTERPART, PUBLISHED_DISCOVERY, PUBLISHED_STRUCTURE, CellSummary,
                                          OracleSummary)

from .canvas import new_figure, save

MEASURES = {
    "structure": ("steps until the structure is learned", "over the successful runs", "structure_mean",
                  "structure_std", PUBLISHED_STRUCTURE, ""),
    "discovery": ("steps until every room is visited", "over the runs that visited every room", "discovery_mean",
                  "discovery_std", PUBLISHED_DISCOVERY,
                  "the paper gives only a range for the CSCG variants: 40 to 232"),
}
"""Per measure: title, which runs the statistics are over, the CellSummary fields, the published means, a note."""
ORACLE_COLOUR = "black"
AGENT_CMAP = "tab10"
SKIPPED_COLOURS = (7,)
"""``tab10``'s grey is left out: it would read as the oracle's black."""
GROUP_WIDTH = 0.85
"""Fraction of a world's slot taken by its bars."""


def _colours(labels: Sequence[str]) -> dict[str, tuple]:
    cmap = colormaps[AGENT_CMAP]
    usable = [cmap(i) for i in range(cmap.N) if i not in SKIPPED_COLOURS]
    return {name: usable[i % len(usable)] for i, name in enumerate(labels)}


def _bars(ax, worlds, series, colours, log_floor):
    """``series``: ``[(label, means, stds or None, notes)]`` per bar of each world group."""
    width = GROUP_WIDTH / max(len(series), 1)
    x = np.arange(len(worlds))
    for i, (name, means, stds, notes) in enumerate(series):
        offset = (i - (len(series) - 1) / 2) * width
        heights = np.array([np.nan if m is None else m for m in means], dtype=float)
        errors = None if stds is None else np.array([0.0 if s is None else s for s in stds], dtype=float)
        if errors is not None:  # on a log axis, a bar's lower error may not cross the floor
            errors = np.stack([np.minimum(errors, np.nan_to_num(heights) - log_floor).clip(min=0), errors])
        ax.bar(x + offset, np.nan_to_num(heights, nan=0.0), width, yerr=errors, color=colours[name], label=name,
               edgecolor="black", linewidth=0.4, error_kw={"elinewidth": 0.8, "capsize": 1.5})
        for j, note in enumerate(notes):
            if note:
                top = heights[j] if np.isfinite(heights[j]) else log_floor
                ax.annotate(note, (x[j] + offset, top), xytext=(0, 2), textcoords="offset points", ha="center",
                            va="bottom", fontsize=5, rotation=90, color="tab:red")
    ax.set_xticks(x, worlds, rotation=20, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylim(bottom=log_floor)
    ax.grid(axis="y", which="both", alpha=0.3)


def bar_chart(cells: Sequence[CellSummary], oracle: Mapping[str, OracleSummary], measure: str,
              path: str | Path) -> Path:
    """The chart of ``measure`` (``"structure"`` or ``"discovery"``): top panel this sweep (``cells``, with
    failures noted), bottom panel the paper's published means beside the same oracle. Write a PNG."""
    if measure not in MEASURES:
        raise ValueError(f"measure must be one of {', '.join(MEASURES)}, got {measure!r}")
    title, over, mean_of, std_of, published, note = MEASURES[measure]
    worlds = list(dict.fromkeys(c.world for c in cells))
    agents = list(dict.fromkeys(c.agent for c in cells))
    by = {(c.world, c.agent): c for c in cells}
    colours = _colours(agents + [PUBLISHED_COUNTERPART[row] for row in published if
                                 PUBLISHED_COUNTERPART[row] not in agents])
    colours["oracle"] = ORACLE_COLOUR
    oracle_series = ("oracle", [oracle[w].mean if w in oracle else None for w in worlds],
                     [oracle[w].std if w in oracle else None for w in worlds], [""] * len(worlds))
    measured = []
    for agent in agents:
        cs = [by.get((w, agent)) for w in worlds]
        measured.append((agent, [None if c is None else getattr(c, mean_of) for c in cs],
                         [None if c is None else getattr(c, std_of) for c in cs],
                         [f"{c.failures}/{c.runs} failed" if c is not None and c.failures and measure == "structure"
                          else "" for c in cs]))
    order = {name: i for i, name in enumerate(colours)}
    rows = sorted(published, key=lambda row: order[PUBLISHED_COUNTERPART[row]])  # the top panel's order
    reference = [(f"{row} ({PUBLISHED_COUNTERPART[row]})", [published[row].get(w) for w in worlds], None,
                  [""] * len(worlds)) for row in rows]
    for name, *_ in reference:
        colours[name] = colours[name[name.index("(") + 1:-1]]
    figure = new_figure(max(8.0, 1.25 * len(worlds) + 3.5), 7.0)
    top, bottom = figure.subplots(2, 1, sharey=True)
    _bars(top, worlds, measured + [oracle_series], colours, log_floor=1.0)
    top.set_title(f"this sweep: {title} (mean ± std {over})", fontsize=9)
    _bars(bottom, worlds, reference + [oracle_series], colours, log_floor=1.0)
    bottom.set_title(f"the paper's published means ({title}); oracle: exact, over this sweep's starts", fontsize=9)
    if note:
        bottom.annotate(note, (0.01, 0.97), xycoords="axes fraction", va="top", fontsize=7)
    for ax in (top, bottom):
        ax.set_ylabel("steps (log)")
        ax.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    return save(figure, path)

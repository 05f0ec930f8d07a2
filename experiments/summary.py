"""Aggregate finished runs into the paper's table: mean, std and failures per world and agent; the oracle;
the paper's published numbers beside them.

A run record (one line of ``runs.jsonl``, see :mod:`experiments.sweep`) holds at least ``world``, the
grouping field (``agent`` or ``label``), ``success``, ``steps_structure``, ``steps_discovery`` and ``oracle``.
Means and standard deviations (population, ``ddof=0``) of the steps until the structure is learned are over
the successful runs (the paper's criterion), ``failures`` counts the others; those of the steps until every
room is visited are over the runs that visited every room. The oracle of a world is over its distinct starts
(one per seed). Beside the paper's criterion, ``clean_successes`` counts the runs whose record says
``success_clean`` (the structure learned and a final map of one state per room without a false edge,
`experiments.episode`); it is None for a cell none of whose records scored its map (a CSCG baseline's, or
records written before the field was), and the tables then show no count.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from aifgraph.experiments.files import atomic_path

PAPER_WORLDS = ("grid_3x3", "grid_3x3_alias", "grid_4x4", "grid_4x4_alias", "grid_t_maze", "grid_t_maze_alias",
                "grid_donut")
"""The seven worlds of the paper's results, in its order."""

PUBLISHED_STRUCTURE: dict[str, dict[str, float]] = {
    row: dict(zip(PAPER_WORLDS, values)) for row, values in {
        "CSCG random policy": (214.6, 338.8, 419.6, 554.1, 261.7, 602.0, 416.3),
        "CSCG Viterbi nav": (231.9, 376.3, 375.7, 509.5, 284.5, 592.5, 519.6),
        "CSCG pose ob, random": (205.7, 210.4, 380.5, 391.3, 232.5, 341.0, 493.1),
        "CSCG pose ob": (221.3, 201.5, 405.5, 387.5, 297.7, 282.7, 450.0),
        "ours, MMP": (18.7, 23.0, 38.1, 44.9, 14.4, 19.6, 17.4),
        "ours, fixed-point": (16.8, 20.7, 35.5, 45.9, 13.2, 14.6, 19.8),
    }.items()
}
"""The paper's mean steps until the structure is learned (docs/paper_agent.md section 5; their notebook, 10 to 25
runs each, no standard deviations published)."""
PUBLISHED_DISCOVERY: dict[str, dict[str, float]] = {
    "ours": dict(zip(PAPER_WORLDS, (13.3, 12.5, 25.3, 24.9, 10.5, 10.8, 13.0))),
}
"""The paper's mean steps until every room is visited, for its agent (the CSCG's are given only as a range,
40 to 232)."""
PUBLISHED_COUNTERPART: dict[str, str] = {
    "CSCG random policy": "cscg_random",
    "CSCG Viterbi nav": "cscg",
    "CSCG pose ob, random": "cscg_pose_ob_random",
    "CSCG pose ob": "cscg_pose_ob",
    "ours, MMP": "ours_paper (mmp)",
    "ours, fixed-point": "ours_paper (fixed-point)",
    "ours": "ours_paper (fixed-point)",
}
"""The row of our runs that corresponds to each published row (``experiments.agents`` labels)."""


CLEAN_NOTE = ("The structure is learned by the paper's criterion (docs/paper_agent.md section 5); *k/n clean*: "
              "the runs that learned it with a clean final map, one state per room and no false edge (a map with "
              "rooms mapped twice passes the paper's criterion, not this one). A row without it did not score its "
              "maps (the CSCG baselines).")
"""The note under the table of the steps until the structure is learned, when it shows clean counts."""


@dataclass(frozen=True)
class CellSummary:
    """The runs of one agent in one world.

    ``failures`` and the means are the paper's criterion's; ``clean_successes`` counts the runs that learned the
    structure with a clean final map (their ``success_clean``), None when no run of the cell scored its map.
    """

    world: str
    agent: str
    runs: int
    failures: int
    structure_mean: float | None
    structure_std: float | None
    discovery_mean: float | None
    discovery_std: float | None
    oracle_mean: float | None
    clean_successes: int | None = None


@dataclass(frozen=True)
class OracleSummary:
    """The oracle of one world over its distinct starts."""

    world: str
    starts: int
    mean: float
    std: float


def _stats(values: Sequence[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    a = np.asarray(values, dtype=float)
    return float(a.mean()), float(a.std())


def summarise(runs: Iterable[dict], label: str = "agent") -> list[CellSummary]:
    """One :class:`CellSummary` per (world, ``run[label]``), in order of first appearance."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for r in runs:
        groups.setdefault((r["world"], r[label]), []).append(r)
    cells = []
    for (world, agent), rs in groups.items():
        ok = [r for r in rs if r["success"]]
        s_mean, s_std = _stats([r["steps_structure"] for r in ok])
        d_mean, d_std = _stats([r["steps_discovery"] for r in rs if r["steps_discovery"] is not None])
        o_mean, _ = _stats([r["oracle"] for r in rs if r.get("oracle") is not None])
        scored = [r["success_clean"] for r in rs if r.get("success_clean") is not None]
        clean = sum(scored) if scored else None
        cells.append(CellSummary(world, agent, len(rs), len(rs) - len(ok), s_mean, s_std, d_mean, d_std, o_mean,
                                 clean))
    return cells


def oracle_by_world(runs: Iterable[dict]) -> dict[str, OracleSummary]:
    """Per world, the oracle over the distinct starts of its runs (one start per ``seed``)."""
    starts: dict[str, dict[int, float]] = {}
    for r in runs:
        if r.get("oracle") is not None:
            starts.setdefault(r["world"], {})[r["seed"]] = r["oracle"]
    out = {}
    for world, by_seed in starts.items():
        mean, std = _stats(list(by_seed.values()))
        out[world] = OracleSummary(world, len(by_seed), mean, std)
    return out


def write_csv(cells: Sequence[CellSummary], path: str | Path,
              oracle: Mapping[str, OracleSummary] | None = None) -> None:
    """One row per cell, then (with ``oracle``) one row per world with agent ``"oracle"`` whose structure and
    discovery columns both hold the oracle's mean and std."""
    fields = list(CellSummary.__dataclass_fields__)
    with atomic_path(path) as temporary, temporary.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for c in cells:
            writer.writerow(asdict(c))
        for o in (oracle or {}).values():
            writer.writerow(asdict(CellSummary(o.world, "oracle", o.starts, 0, o.mean, o.std, o.mean, o.std, o.mean)))


def _fmt(mean: float | None, std: float | None) -> str:
    return "—" if mean is None else f"{mean:.1f} ± {std:.1f}"


def markdown_table(cells: Sequence[CellSummary], oracle: Mapping[str, OracleSummary] | None = None) -> str:
    """Two tables (steps until structure learned; steps until every room visited), worlds as columns,
    one row per agent plus the oracle row; a cell reads ``mean ± std`` with ``(k/n failed)`` when runs failed,
    and in the first table ``k/n clean`` (its ``clean_successes``) where the runs scored their maps, with a note
    under the table saying what it counts.

    Without ``oracle`` the oracle row is that of the first agent of each world (the same starts only when
    every agent ran the same seeds)."""
    worlds = list(dict.fromkeys(c.world for c in cells))
    agents = list(dict.fromkeys(c.agent for c in cells))
    by = {(c.world, c.agent): c for c in cells}
    lines = []
    for title, mean_of, std_of in (
        ("Steps until the structure is learned", "structure_mean", "structure_std"),
        ("Steps until every room is visited", "discovery_mean", "discovery_std"),
    ):
        lines += [f"### {title}", "", "| agent | " + " | ".join(worlds) + " |",
                  "|---|" + "---|" * len(worlds)]
        for agent in agents:
            row = []
            for w in worlds:
                c = by.get((w, agent))
                if c is None:
                    row.append("")
                    continue
                text = _fmt(getattr(c, mean_of), getattr(c, std_of))
                notes = []
                if c.failures and mean_of == "structure_mean":
                    notes.append(f"{c.failures}/{c.runs} failed")
                if c.clean_successes is not None and mean_of == "structure_mean":
                    notes.append(f"{c.clean_successes}/{c.runs} clean")
                row.append(text + (f" ({'; '.join(notes)})" if notes else ""))
            lines.append(f"| {agent} | " + " | ".join(row) + " |")
        row = []
        for w in worlds:
            if oracle is not None:
                row.append(_fmt(oracle[w].mean, oracle[w].std) if w in oracle else "")
                continue
            means = [by[(w, a)].oracle_mean for a in agents if (w, a) in by and by[(w, a)].oracle_mean is not None]
            row.append(f"{means[0]:.1f}" if means else "")
        lines += ["| oracle (same starts) | " + " | ".join(row) + " |", ""]
        if mean_of == "structure_mean" and any(c.clean_successes is not None for c in cells):
            lines += [CLEAN_NOTE, ""]
    return "\n".join(lines)


def published_markdown(worlds: Sequence[str] = PAPER_WORLDS) -> str:
    """The paper's published means as two markdown tables, each row naming our counterpart."""
    lines = []
    for title, table in (("Steps until the structure is learned", PUBLISHED_STRUCTURE),
                         ("Steps until every room is visited", PUBLISHED_DISCOVERY)):
        lines += [f"### Published: {title.lower()}", "", "| paper's row (our counterpart) | " + " | ".join(worlds)
                  + " |", "|---|" + "---|" * len(worlds)]
        for row, values in table.items():
            cells = [f"{values[w]:.1f}" if w in values else "" for w in worlds]
            lines.append(f"| {row} ({PUBLISHED_COUNTERPART[row]}) | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)

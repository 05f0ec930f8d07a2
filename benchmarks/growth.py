"""Growing a variable one state at a time, against building the graph once at the final size.

A state variable ``s`` touches a 2-D observation model ``A = P(o|s)`` and a 3-D transition model
``B = P(s|s,a)`` (``s`` on two axes), both with Dirichlet counts, plus a prior ``f(s)``. It starts
with 24 states and grows by one state 1,000 times (fills: ``A`` uniform columns, ``B`` and the prior
zero). The baseline builds the same graph once with the final tables. Reported: both times, their
ratio, the time per growth, and whether every table and count is equal.

Run: ``/work/venv/bin/python benchmarks/growth.py`` (writes ``benchmarks/results/growth.json``).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass

import numpy as np

from aifgraph.factorgraph import FactorGraph
from results_file import write_results


@dataclass(frozen=True)
class Settings:
    initial_states: int = 24
    growths: int = 1000
    observations: int = 16
    actions: int = 4
    seed: int = 0
    repeats: int = 3


FILLS = {"A": "uniform", "B": "zero", "prior": "zero"}


def initial_counts(settings: Settings):
    rng = np.random.default_rng(settings.seed)
    n = settings.initial_states
    return (
        rng.random(n) + 0.1,
        rng.random((settings.observations, n)) + 0.1,
        rng.random((n, n, settings.actions)) + 0.1,
    )


def build(prior, a_counts, b_counts, settings: Settings) -> FactorGraph:
    graph = FactorGraph()
    s = graph.add_variable("s", prior.size)
    o = graph.add_variable("o", settings.observations)
    a = graph.add_variable("a", settings.actions)
    graph.add_factor((s,), prior, name="prior")
    graph.add_conditional(o, (s,), counts=a_counts, name="A")
    graph.add_conditional(s, (s, a), counts=b_counts, name="B")
    return graph


def grow_one_at_a_time(settings: Settings) -> FactorGraph:
    graph = build(*initial_counts(settings), settings)
    for _ in range(settings.growths):
        graph.grow("s", 1, fill=FILLS)
    return graph


def final_counts(settings: Settings):
    """The counts the growth must produce: uniform (count 1) new columns of A, zeros elsewhere."""
    prior, a_counts, b_counts = initial_counts(settings)
    k = settings.growths
    prior = np.concatenate([prior, np.zeros(k)])
    a_counts = np.concatenate([a_counts, np.ones((settings.observations, k))], axis=1)
    b_counts = np.pad(b_counts, ((0, k), (0, k), (0, 0)))
    return prior, a_counts, b_counts


def timed(function, repeats: int):
    times, value = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        value = function()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), value


def main(settings: Settings = Settings()) -> dict:
    counts = final_counts(settings)
    grow_seconds, grown = timed(lambda: grow_one_at_a_time(settings), settings.repeats)
    build_seconds, built = timed(lambda: build(*counts, settings), settings.repeats)
    tables_equal = all(
        np.array_equal(grown.factor(name).table, built.factor(name).table) for name in ("prior", "A", "B")
    ) and all(np.array_equal(grown.factor(name).counts, built.factor(name).counts) for name in ("A", "B"))
    report = {
        "settings": asdict(settings),
        "fills": FILLS,
        "final_states": settings.initial_states + settings.growths,
        "grow_seconds_median": grow_seconds,
        "build_once_seconds_median": build_seconds,
        "ratio_grow_over_build": grow_seconds / build_seconds,
        "microseconds_per_growth": 1e6 * grow_seconds / settings.growths,
        "tables_equal": tables_equal,
    }
    if not tables_equal:
        raise AssertionError("growing one state at a time gave different tables from building at the final size")
    for key, value in report.items():
        print(f"{key}: {value:.6g}" if isinstance(value, float) else f"{key}: {value}")
    write_results("growth", report)
    return report


if __name__ == "__main__":
    main()

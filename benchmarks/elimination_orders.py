"""Elimination orders on a folder of UAI models: plain min-fill against the default order search.

For every ``*.uai`` of ``--uai`` (the UAI 2014 MAR instances, e.g. ``uai2014/MAR`` of the public
``mroavi/uai`` repository; the user fetches them), two orders of the model's interaction graph, no
table allocated (the cost of each is predicted from its cliques):

- **min-fill**: the rule exact inference used before, one greedy run, least fill first, ties by
  least clique weight, then lowest index (``EliminationConfig(heuristics=("min_fill",), restarts=0)``);
- **search**: the default :class:`~factorgraph.elimination.EliminationConfig` (min-fill, weighted
  min-fill, min-weight, min-degree, then seeded restarts with random tie-breaking; the order of least
  largest clique, then least total entries, is kept).

Per model: the variables; per order, the largest clique (variables and table entries), the total
entries of all clique tables, the predicted peak bytes of exact inference, the seconds to compute
the order (reading the file excluded), and the heuristic that won. libDAI is not run here.

Run: ``python benchmarks/elimination_orders.py --uai /path/to/uai2014/MAR`` (writes
``benchmarks/results/elimination_orders.json`` and ``.md``). Without ``--uai`` it says so and exits.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from aifgraph.factorgraph import EliminationConfig, io
from aifgraph.factorgraph.elimination import clique_tree
from results_file import RESULTS_DIR, git_commit, write_results

NAME = "elimination_orders"
MIN_FILL = EliminationConfig(heuristics=("min_fill",), restarts=0)
SEARCH = EliminationConfig()


def measure(path: Path) -> dict:
    """The row of one model: both orders, predicted and timed."""
    layout = io.read_uai(path).compile()
    row = {"variables": layout.num_variables}
    for label, config in (("min_fill", MIN_FILL), ("search", SEARCH)):
        layout.derived.clear()
        start = time.perf_counter()
        tree = clique_tree(layout, config)
        row[label] = {
            "largest_clique_variables": tree.largest_clique,
            "largest_clique_entries": tree.largest_clique_entries,
            "total_entries": tree.total_entries,
            "predicted_bytes": tree.predicted_bytes,
            "order_seconds": time.perf_counter() - start,
            "heuristic": tree.heuristic,
        }
    row["largest_entries_ratio"] = row["min_fill"]["largest_clique_entries"] / row["search"]["largest_clique_entries"]
    return row


def markdown(report: dict) -> str:
    lines = [
        "# Elimination orders on the UAI 2014 MAR instances: plain min-fill against the default search",
        "",
        "Written by `benchmarks/elimination_orders.py` (its docstring says what each column is). Entries are "
        "predicted from the order's cliques, no table allocated; the ratio is min-fill's largest clique entries "
        "over the search's. Order seconds exclude reading the file. "
        f"Load average {report['load_average_before']} before, {report['load_average_after']} after; "
        f"{report['cpu_count']} cores; commit {report['commit']}.",
        "",
        "libDAI is not run here. For context only: issue 22 reports libDAI's MINFILL order on Pedigree_11 at a "
        "largest clique of 22 variables / 4.19e6 entries (and the engine's min-fill then at 25 / 3.36e7).",
        "",
        "| instance | variables | min-fill largest clique (vars / entries) | min-fill total entries | min-fill s "
        "| search largest clique (vars / entries) | search total entries | search s | ratio | heuristic |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in report["instances"].items():
        old, new = row["min_fill"], row["search"]
        lines.append(
            f"| {name} | {row['variables']} | {old['largest_clique_variables']} / {old['largest_clique_entries']:.3g} "
            f"| {old['total_entries']:.3g} | {old['order_seconds']:.2f} "
            f"| {new['largest_clique_variables']} / {new['largest_clique_entries']:.3g} | {new['total_entries']:.3g} "
            f"| {new['order_seconds']:.2f} | {row['largest_entries_ratio']:.3g} | {new['heuristic']} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--uai", type=Path, help="a folder of .uai model files (e.g. uai2014/MAR)")
    args = parser.parse_args()
    if args.uai is None:
        print("no --uai folder given: nothing to measure (fetch the UAI 2014 MAR instances, e.g. from the public "
              "mroavi/uai repository, and pass their folder)")
        return
    paths = sorted(args.uai.glob("*.uai"))
    if not paths:
        sys.exit(f"--uai {args.uai}: no .uai files there")
    load_before = os.getloadavg()
    rows = {}
    for path in paths:
        rows[path.name] = row = measure(path)
        old, new = row["min_fill"], row["search"]
        print(f"{path.name:<24} V={row['variables']:<6} min-fill {old['largest_clique_variables']:>3} / "
              f"{old['largest_clique_entries']:9.3g} ({old['order_seconds']:.2f} s)  search "
              f"{new['largest_clique_variables']:>3} / {new['largest_clique_entries']:9.3g} "
              f"({new['order_seconds']:.2f} s, {new['heuristic']})", flush=True)
    commit = git_commit(short=True)
    report = {
        "folder": args.uai.name,
        "search_config": {"heuristics": SEARCH.heuristics, "restarts": SEARCH.restarts,
                          "randomised": SEARCH.randomised, "seed": SEARCH.seed},
        "instances": rows,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "commit": commit,
    }
    print(write_results(NAME, report))
    (RESULTS_DIR / f"{NAME}.md").write_text(markdown(report))


if __name__ == "__main__":
    main()

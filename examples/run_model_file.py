"""Run inference on a model file and print the answer in the UAI result format.

A UAI model (``.uai``, with an optional ``.evid`` evidence file) or a libDAI factor graph (``.fg``) is
read with :mod:`factorgraph.io`; the task picks what is printed:

- ``MAR``: every variable's marginal (``MAR``, then the number of variables, each one's cardinality
  and marginal), then ``PR`` (``log10 Z``);
- ``PR``: ``log10 Z`` alone;
- ``MAP``: the most likely assignment (``MAP``, the number of variables, each one's state).

Run: python examples/run_model_file.py tests/factorgraph/data/libdai/alarm.fg --task MAP
     python examples/run_model_file.py model.uai --evidence model.uai.evid --method bp --task MAR
"""

import argparse
import sys
from pathlib import Path

from aifgraph.factorgraph import io

TASKS = ("MAR", "PR", "MAP")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("model", type=Path, help="a .uai or .fg model file")
    parser.add_argument("--evidence", type=Path, help="a UAI .evid file (with a .uai model)")
    parser.add_argument("--task", choices=TASKS, default="MAR")
    parser.add_argument("--method", choices=("exact", "bp"), default="exact")
    args = parser.parse_args(argv)
    if args.model.suffix not in (".uai", ".fg"):
        parser.error(f"model must end in .uai or .fg, got {args.model.name}")
    graph = io.read_uai(args.model) if args.model.suffix == ".uai" else io.read_fg(args.model)
    if args.evidence is not None:
        for name, state in io.read_evidence(args.evidence, graph).items():
            graph.observe(name, state)
    result = graph.infer(args.method, semiring="max" if args.task == "MAP" else "sum")
    writers = {"MAR": (io.write_marginals, io.write_partition), "PR": (io.write_partition,), "MAP": (io.write_map,)}
    for writer in writers[args.task]:
        writer(result, sys.stdout)


if __name__ == "__main__":
    main()

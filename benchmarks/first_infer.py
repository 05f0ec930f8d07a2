"""The first ``infer`` in a fresh process, with numba's on-disk cache warm, against ``import numpy`` alone.

Each case runs in a new interpreter (``sys.executable -c ...``), ``repeats`` times, the cases
alternating; one untimed run of each first warms the caches. A child reports its own CPU time
(``getrusage``: user + system) at each stage, and the parent the child's whole CPU time, interpreter
start-up included:

- ``numpy``: ``import numpy``, the baseline;
- ``numba_floor``: ``import numpy, numba`` and the first call of a trivial cached ``njit`` function
  (:func:`trivial`): what any numba-compiled code costs a fresh process before it runs (the first call
  makes numba load its CPU target, which imports its implementations and ``scipy.linalg``);
- ``bp``, ``exact``, ``meanfield``: ``import aifgraph.factorgraph``, build libDAI's ``alarm.fg`` (37
  variables, 21 table shapes, cycles: ``exact`` runs its junction tree, no numba), then the first and
  a second ``infer`` of that method; ``exact_forest``: the same on a 3-variable chain, where ``exact``
  runs belief propagation's two compiled passes.

The medians of each stage are reported, with the load average before and after; every time is CPU
time (the machine is shared). Run: ``python benchmarks/first_infer.py`` (writes
``benchmarks/results/first_infer.json``).
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from numba import njit

from results_file import write_results

HERE = Path(__file__).resolve().parent
ALARM = HERE.parent / "tests" / "factorgraph" / "data" / "libdai" / "alarm.fg"


@dataclass(frozen=True)
class Settings:
    repeats: int = 5


@njit(cache=True)
def trivial(values):
    """The sum of ``values``: the least a cached numba function can do."""
    return values.sum()


_CLOCK = """
import json, resource, sys
def cpu():
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime
stages = {"start": cpu()}
import numpy as np
stages["numpy"] = cpu()
"""

_CASES = {
    "numpy": "",
    "numba_floor": f"""
sys.path.insert(0, {str(HERE)!r})
from first_infer import trivial
stages["import"] = cpu()
trivial(np.ones(3))
stages["first_call"] = cpu()
""",
}

_INFER = """
import aifgraph.factorgraph as fg
from aifgraph.factorgraph import io
stages["import"] = cpu()
if {forest!r}:
    graph = fg.FactorGraph()
    a, b, c = (graph.add_variable(n, 2) for n in "abc")
    graph.add_factor((a, b), np.array([[1.0, 2.0], [3.0, 1.0]]))
    graph.add_factor((b, c), np.array([[2.0, 1.0], [1.0, 3.0]]))
else:
    graph = io.read_fg({alarm!r})
stages["build"] = cpu()
graph.infer({method!r})
stages["first_infer"] = cpu()
graph.infer({method!r})
stages["second_infer"] = cpu()
"""

for _case, _method in (("bp", "bp"), ("exact", "exact"), ("exact_forest", "exact"), ("meanfield", "meanfield")):
    _CASES[_case] = _INFER.format(method=_method, forest=_case == "exact_forest", alarm=str(ALARM))


def run_child(code: str) -> dict:
    """Run ``code`` in a fresh interpreter; its stage clock and its whole CPU time."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run([sys.executable, "-c", _CLOCK + code + "\nprint(json.dumps(stages))"],
                          check=True, capture_output=True, text=True, cwd=HERE)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    stages = json.loads(done.stdout.strip().splitlines()[-1])
    stages["process"] = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    return stages


def intervals(stages: dict) -> dict:
    """CPU seconds of each stage (from the previous one) and of the whole process."""
    names = [name for name in stages if name not in ("start", "process")]
    out, previous = {}, stages["start"]
    for name in names:
        out[name] = stages[name] - previous
        previous = stages[name]
    out["process"] = stages["process"]
    return out


def main(settings: Settings = Settings()) -> dict:
    load_before = os.getloadavg()
    for code in _CASES.values():
        run_child(code)
    runs = {name: [] for name in _CASES}
    for _ in range(settings.repeats):
        for name, code in _CASES.items():
            runs[name].append(intervals(run_child(code)))
    medians = {name: {stage: float(np.median([r[stage] for r in rows])) for stage in rows[0]}
               for name, rows in runs.items()}
    numpy_process = medians["numpy"]["process"]
    for name, row in medians.items():
        row["process_over_numpy_process"] = row["process"] / numpy_process
        if "first_infer" in row:
            row["import_plus_first_infer"] = row["import"] + row["build"] + row["first_infer"]
    report = {
        "settings": asdict(settings),
        "timing": "CPU seconds (user + system) of the child process, medians; 'process' includes interpreter "
        "start-up, the stages are measured inside the child from its start",
        "cases": medians,
        "python": sys.version.split()[0],
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "peak_rss_mib_of_a_child": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024,
    }
    print(json.dumps(report, indent=2))
    write_results("first_infer", report)
    return report


if __name__ == "__main__":
    main()

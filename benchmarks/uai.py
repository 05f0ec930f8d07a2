"""Exact inference on every instance of a folder of UAI files, against the published answers.

For every ``NAME.uai`` of ``--folder`` (the user fetches the competition files, e.g. ``uai2014/MAR`` of
the public ``mroavi/uai`` repository), with its evidence ``NAME.uai.evid`` when there is one, in a
fresh process of its own (``--instance``) with a wall-clock limit (``--timeout``):

1. **predict**: the clique tree of the default order search, no table allocated, searched as exact
   inference searches it under its limit (:func:`~factorgraph.elimination.fitting_clique_tree`: each
   greedy run stops at its first clique above ``--max-clique-entries``, default exact inference's own
   limit). An instance that no order fits is recorded with ``largest_clique_entries_at_least`` (the
   smallest clique at which a run stopped: the whole order needs at least that) and solved by
   conditioning (:mod:`~factorgraph.conditioning`), its ``subproblems`` counted; one whose conditioned
   work (subproblems times their clique entries) is above ``--max-conditioned-entries`` (default exact
   inference's own) is recorded as ``over the conditioning limit``, before any subproblem is solved.
   One whose predicted tables total more than ``--max-gib`` is skipped as ``over the memory budget``.
2. **exact**: ``infer("exact")``. ``log_z_error`` is ``|ln Z - ln 10 * PR|`` against ``NAME.uai.PR``
   (a PR file holds ``log10 Z``, printed to a few digits: ``log_z_published_precision`` is half a
   unit of its last printed digit, in natural log); ``marginal_error`` is the largest absolute
   difference between our marginals and ``NAME.uai.MAR``'s over every variable and state (the
   MAR files print 6 significant digits, so agreement to 1e-6 is the best a file can show).
3. **MAP** (only when ``NAME.uai.MAP`` is found): ``infer("exact", semiring="max")``;
   ``map_log_p_gap`` is ``ln p(ours) - ln p(published)`` (unnormalised, evidence included), and whether
   the assignments are equal (ties may differ). Ours is an exact maximiser, so the gap is >= 0 up to
   rounding; it agrees when the gap is >= -1e-6, and a gap above 1e-6 says the published assignment is
   not a maximiser.
4. **loopy BP** (a second column, cheap): ``infer("bp", max_iters=--bp-max-iters, tol=1e-9)``; its
   largest marginal difference to the published MAR, whether it converged, its seconds.

Seconds are the child's wall-clock time of each stage (reading the files and searching the order
apart); ``peak_mib`` is the child's peak resident set (``VmHWM`` after the exact stage; for a child
killed at the limit, the last ``VmHWM`` read from ``/proc`` before the kill). A killed child keeps the
stages it finished. The load average before and after is recorded.

The published answers are looked up next to the model, then in each ``--answers`` folder in the order
given (first found wins). In ``mroavi/uai`` the ``MAR`` folder has no PR nor MAP files; its ``PR``
folder holds the same models and evidence with the competition's PR, and ``MAR2`` the MAP of the
same models with their evidence. ``MAR2``'s PR files are not those of the evidence (Pedigree_11:
8.5245 there, -17.2155 in ``PR``, which the exact answer matches), so give ``PR`` first::

    python benchmarks/uai.py --folder uai2014/MAR --answers PRS --answers MAPS

where ``PRS`` holds ``uai2014/PR/*.uai.PR`` and ``MAPS`` ``uai2014/MAR2/*.uai.MAP``.

libDAI side by side: ``--libdai-driver PATH`` (or ``LIBDAI_UAI_DRIVER``), a program linked against a
libDAI build, run per instance under the same time limit as ``DRIVER NAME.uai NAME.uai.evid`` (an
empty evidence path when there is none): it runs libDAI's junction tree on the model with its
evidence and prints one JSON object with ``log_z`` (natural log), ``marginals`` (one list per
variable, UAI order), ``seconds`` and ``peak_mib``. Without one, that side is skipped and reported
as such. ``--libdai-commit`` records which libDAI the driver was built from.

Run: ``python benchmarks/uai.py --folder DIR [--answers DIR ...] [--timeout 60] [--name NAME]`` (writes
``benchmarks/results/NAME.json`` and ``.md``; ``NAME`` defaults to ``uai_<folder>``). Without
``--folder`` it says so and exits.
"""

from __future__ import annotations

import argparse
import decimal
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

import aifgraph
from aifgraph.factorgraph import EliminationConfig, io
from aifgraph.factorgraph.decode import log_joint
from aifgraph.factorgraph.elimination import fitting_clique_tree
from aifgraph.factorgraph.exact import MAX_CLIQUE_ENTRIES, MAX_CONDITIONED_ENTRIES
from results_file import RESULTS_DIR, git_commit, write_results

MARGINAL_AGREEMENT = 1e-6
"""Marginals agree with a MAR file when no entry differs by more (its 6 significant digits allow it)."""

MAP_AGREEMENT = 1e-6
"""Our MAP agrees with a MAP file when its ``ln p`` is at least the published assignment's less this."""

POLL_SECONDS = 0.1
"""How often the parent reads a running child's peak RSS and checks its time limit."""


@dataclass(frozen=True)
class Settings:
    timeout: float = 60.0
    max_clique_entries: int = MAX_CLIQUE_ENTRIES
    max_conditioned_entries: float = MAX_CONDITIONED_ENTRIES
    max_gib: float = 8.0
    bp_max_iters: int = 1000
    bp_tol: float = 1e-9


def peak_rss_mib(pid: int | str = "self") -> float | None:
    """``VmHWM`` of ``/proc/PID/status`` in MiB (the process's peak RSS since ``exec``), None once it is gone."""
    try:
        with open(f"/proc/{pid}/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def published_precision(path: Path) -> float:
    """Half a unit of the last printed digit of a PR file's ``log10 Z``, in natural log."""
    token = path.read_text().split()[1]
    exponent = decimal.Decimal(token).as_tuple().exponent
    return 0.5 * 10.0**exponent * math.log(10.0)


def largest_difference(ours: list[np.ndarray], theirs: list) -> float:
    if len(ours) != len(theirs):
        raise ValueError(f"{len(theirs)} published marginals for {len(ours)} variables")
    return float(max(np.max(np.abs(np.asarray(t, dtype=float) - o)) for o, t in zip(ours, theirs)))


def emit(row: dict) -> None:
    """One stage's figures: one JSON line, flushed, so a child killed later keeps them."""
    print(json.dumps(row), flush=True)


def run_instance(model: Path, answers: dict[str, Path], settings: Settings) -> None:
    """The child: every stage of one instance, each stage's figures printed as it ends."""
    start = time.perf_counter()
    graph = io.read_uai(model)
    if "evid" in answers:
        for name, state in io.read_evidence(answers["evid"], graph).items():
            graph.observe(name, state)
    emit({"stage": "read", "variables": len(graph.variables), "factors": len(graph.factors),
          "read_seconds": time.perf_counter() - start})
    start = time.perf_counter()
    names = [v.name for v in graph.variables]
    published = io.read_marginals(answers["MAR"]) if "MAR" in answers else None
    try:
        tree = fitting_clique_tree(graph.compile(), EliminationConfig(), settings.max_clique_entries, names)
    except ValueError as refusal:
        entries = float(re.search(r"a clique table of (\S+) entries", str(refusal)).group(1))
        emit({"stage": "order", "order_seconds": time.perf_counter() - start,
              "largest_clique_entries_at_least": entries, "conditioned": True})
        exact_stages(graph, answers, published, settings)
    else:
        emit({"stage": "order", "order_seconds": time.perf_counter() - start,
              "largest_clique_variables": tree.largest_clique, "largest_clique_entries": tree.largest_clique_entries,
              "predicted_gib": tree.predicted_bytes / 2**30, "heuristic": tree.heuristic})
        if tree.predicted_bytes > settings.max_gib * 2**30:
            gib = tree.predicted_bytes / 2**30
            emit({"stage": "skip", "status": f"over the memory budget: {gib:.3g} GiB predicted"})
        else:
            exact_stages(graph, answers, published, settings)
    start = time.perf_counter()
    bp = graph.infer("bp", max_iters=settings.bp_max_iters, tol=settings.bp_tol)
    row = {"stage": "bp", "bp_seconds": time.perf_counter() - start, "bp_converged": bp.converged,
           "bp_iterations": bp.iterations, "bp_possible": bp.possible}
    if published is not None and bp.possible:
        row["bp_marginal_error"] = largest_difference([bp.marginal(v) for v in graph.variables], published)
    emit(row)


def exact_stages(graph, answers: dict[str, Path], published: list[np.ndarray] | None, settings: Settings) -> None:
    """The exact stage (log Z and marginals against PR and MAR) and, with a MAP file, the MAP stage."""
    start = time.perf_counter()
    subproblems = {}
    try:
        result = graph.infer("exact", max_clique_entries=settings.max_clique_entries,
                             max_conditioned_entries=settings.max_conditioned_entries,
                             progress=lambda done, total: subproblems.update(subproblems=total))
    except ValueError as refusal:
        if "max_conditioned_entries" not in str(refusal):
            raise
        emit({"stage": "skip", "status": "over the conditioning limit", "refusal": str(refusal)})
        return
    row = {"stage": "exact", "exact_seconds": time.perf_counter() - start, "log_z": result.log_z,
           "possible": result.possible, "peak_mib": peak_rss_mib(), **subproblems}
    if "PR" in answers:
        row["log_z_published"] = io.read_partition(answers["PR"])
        row["log_z_error"] = abs(result.log_z - row["log_z_published"])
        row["log_z_published_precision"] = published_precision(answers["PR"])
    if published is not None and result.possible:
        row["marginal_error"] = largest_difference([result.marginal(v) for v in graph.variables], published)
    emit(row)
    if "MAP" in answers:
        start = time.perf_counter()
        best = graph.infer("exact", semiring="max", max_clique_entries=settings.max_clique_entries,
                           max_conditioned_entries=settings.max_conditioned_entries)
        theirs = io.read_map(answers["MAP"])
        emit({"stage": "map", "map_seconds": time.perf_counter() - start, "map_log_p": best.log_z,
              "map_log_p_gap": best.log_z - log_joint(best.problem, theirs),
              "map_same_assignment": bool(np.array_equal(best.assignment, theirs))})


def answer_files(model: Path, answers: list[Path]) -> dict[str, Path]:
    """The evidence next to the model, and each published answer (next to it, then in ``answers``)."""
    found = {}
    evid = model.with_name(model.name + ".evid")
    if evid.exists():
        found["evid"] = evid
    for kind in ("PR", "MAR", "MAP"):
        for folder in [model.parent, *answers]:
            path = folder / f"{model.name}.{kind}"
            if path.exists():
                found[kind] = path
                break
    return found


def same_code() -> dict[str, str]:
    """The environment of a child that imports the very ``aifgraph`` this process runs."""
    root = str(Path(aifgraph.__file__).resolve().parents[1])
    return {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))}


def supervise(command: list[str], timeout: float) -> tuple[list[dict], bool, float | None, float]:
    """Run ``command`` with a wall-clock limit: its JSON lines, whether it was killed at the limit,
    its last peak RSS read from ``/proc`` (MiB) and its wall seconds. Any other failure is the last
    line of its standard error, as a row with a ``status``."""
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        start = time.perf_counter()
        child = subprocess.Popen(command, stdout=out, stderr=err, text=True, env=same_code())
        peak, killed = None, False
        while True:
            peak = peak_rss_mib(child.pid) or peak
            try:
                child.wait(timeout=POLL_SECONDS)
                break
            except subprocess.TimeoutExpired:
                if time.perf_counter() - start > timeout:
                    child.kill()
                    child.wait()
                    killed = True
                    break
        seconds = time.perf_counter() - start
        out.seek(0)
        rows = [json.loads(line) for line in out if line.startswith("{")]
        if child.returncode not in (0, None) and not killed:
            err.seek(0)
            lines = [line.strip() for line in err if line.strip()]
            rows.append({"status": f"failed: {lines[-1] if lines else f'exit code {child.returncode}'}"})
    return rows, killed, peak, seconds


def measure(model: Path, answers: list[Path], settings: Settings, driver: str | None) -> dict:
    """The row of one instance: the child's stages merged, its status, and libDAI's side when given."""
    found = answer_files(model, answers)
    command = [sys.executable, __file__, "--instance", str(model), "--max-clique-entries",
               str(settings.max_clique_entries), "--max-conditioned-entries", repr(settings.max_conditioned_entries),
               "--max-gib", repr(settings.max_gib),
               "--bp-max-iters", str(settings.bp_max_iters)]
    command += sum((["--" + kind.lower(), str(path)] for kind, path in found.items()), [])
    rows, killed, peak, seconds = supervise(command, settings.timeout)
    row = {"published": sorted(k for k in found if k != "evid"), "wall_seconds": seconds}
    for part in rows:
        row.update({k: v for k, v in part.items() if k != "stage"})
    stages = [part.get("stage") for part in rows]
    if killed:
        row["status"] = f"timeout after {settings.timeout:g} s" + (" (exact done)" if "exact" in stages else "")
    elif "status" not in row:
        row["status"] = "exact" if "exact" in stages else "no exact stage"
    row.setdefault("peak_mib", peak)
    if "exact" in stages:
        row["agrees"] = agrees(row)
    if driver is not None:
        row["libdai"] = libdai(driver, model, found, settings.timeout, row)
    return row


def agrees(row: dict) -> bool:
    """Whether the exact answers match every published one found (log Z to the PR file's printed
    precision, marginals to :data:`MARGINAL_AGREEMENT`, the MAP's ``ln p`` at least the published
    assignment's, to :data:`MAP_AGREEMENT`)."""
    checks = []
    if "log_z_error" in row:
        checks.append(row["log_z_error"] <= row["log_z_published_precision"] + 1e-12)
    if "marginal_error" in row:
        checks.append(row["marginal_error"] <= MARGINAL_AGREEMENT)
    if "map_log_p_gap" in row:
        checks.append(row["map_log_p_gap"] >= -MAP_AGREEMENT)
    return bool(checks) and all(checks)


def libdai(driver: str, model: Path, found: dict[str, Path], timeout: float, ours: dict) -> dict:
    """libDAI's junction tree on the instance through the driver, beside ours."""
    evid = str(found.get("evid", ""))
    try:
        done = subprocess.run([driver, str(model), evid], capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return {"status": f"timeout after {timeout:g} s"}
    if done.returncode != 0:
        lines = done.stderr.strip().splitlines()
        return {"status": f"failed: {lines[-1] if lines else f'exit code {done.returncode}'}"}
    theirs = json.loads(done.stdout)
    side = {"status": "exact", "seconds": theirs["seconds"], "peak_mib": theirs["peak_mib"],
            "log_z": theirs["log_z"]}
    if "log_z" in ours:
        side["log_z_difference"] = abs(theirs["log_z"] - ours["log_z"])
        side["ours_over_libdai_seconds"] = ours["exact_seconds"] / theirs["seconds"]
    if "MAR" in found:
        side["marginal_error"] = largest_difference(
            [np.asarray(m) for m in theirs["marginals"]], io.read_marginals(found["MAR"]))
    return side


def summary(rows: dict[str, dict], settings: Settings) -> dict:
    solved = [name for name, row in rows.items() if "log_z" in row]
    checked = [name for name in solved if "log_z_error" in rows[name] or "marginal_error" in rows[name]]
    return {
        "instances": len(rows),
        "solved_exactly_within_limit": len(solved),
        "conditioned": sum("subproblems" in rows[name] for name in solved),
        "over_the_conditioning_limit": sum(row["status"].startswith("over the conditioning")
                                           for row in rows.values()),
        "over_the_memory_budget": sum(row["status"].startswith("over the memory") for row in rows.values()),
        "timed_out_before_exact": sum(row["status"].startswith("timeout") and "log_z" not in row
                                      for row in rows.values()),
        "timed_out_after_exact": sum(row["status"].startswith("timeout") and "log_z" in row for row in rows.values()),
        "failed": sum(row["status"].startswith("failed") for row in rows.values()),
        "solved_with_published_answers": len(checked),
        "agree_with_published": sum(rows[name]["agrees"] for name in checked),
        "marginals_within_1e-6": sum(rows[name].get("marginal_error", math.inf) <= MARGINAL_AGREEMENT
                                     for name in solved),
        "log_z_within_1e-6": sum(rows[name].get("log_z_error", math.inf) <= 1e-6 for name in solved),
        "log_z_within_published_precision": sum(
            rows[name].get("log_z_error", math.inf) <= rows[name].get("log_z_published_precision", 0.0) + 1e-12
            for name in solved),
        "map_checked": sum("map_log_p_gap" in rows[name] for name in solved),
        "map_at_least_as_good": sum(rows[name].get("map_log_p_gap", -math.inf) >= -MAP_AGREEMENT for name in solved),
        "map_better_than_published": sum(rows[name].get("map_log_p_gap", -math.inf) > MAP_AGREEMENT
                                         for name in solved),
        "timeout_seconds": settings.timeout,
    }


def summary_line(s: dict) -> str:
    return (f"{s['solved_exactly_within_limit']} of {s['instances']} solved exactly within {s['timeout_seconds']:g} s "
            f"({s['conditioned']} of them conditioned on a cutset above the clique limit; "
            f"{s['over_the_conditioning_limit']} over the conditioning limit, "
            f"{s['over_the_memory_budget']} over the memory budget, {s['timed_out_before_exact']} timed out, "
            f"{s['failed']} failed; "
            f"{s['timed_out_after_exact']} of the solved timed out later, in the MAP or BP stage); "
            f"{s['agree_with_published']} of {s['solved_with_published_answers']} agree with every published answer "
            f"(marginals to 1e-6: {s['marginals_within_1e-6']}; log Z to the PR file's printed precision: "
            f"{s['log_z_within_published_precision']}, to 1e-6: {s['log_z_within_1e-6']}; "
            f"MAP at least as probable as the published one: {s['map_at_least_as_good']} of {s['map_checked']}, "
            f"more probable by over 1e-6 in ln p: {s['map_better_than_published']})")


def cell(value, form: str) -> str:
    return "" if value is None else format(value, form)


def markdown(report: dict) -> str:
    settings = report["settings"]
    lines = [
        f"# Exact inference on `{report['folder']}` against the published answers",
        "",
        "Written by `benchmarks/uai.py` (its docstring says what each column is). One fresh process per instance, "
        f"killed after {settings['timeout']:g} s; clique limit {settings['max_clique_entries']:.4g} entries, "
        f"conditioned work limit {settings['max_conditioned_entries']:.4g} entries, "
        f"memory budget {settings['max_gib']:g} GiB predicted. Errors are absolute: log Z in natural log against "
        "the PR file (printed to 4-6 digits, so agreement is to its printed precision, not 1e-6); marginals, the "
        "largest difference to the MAR file over every variable and state (6 significant digits). MAP ln p gap: "
        "ln p of our exact MAP less that of the MAP file's assignment (positive: the published one is not a "
        "maximiser). A largest clique `>= N`: no order fits the limit, N is where the search stopped; such an "
        "instance is solved by conditioning on a cutset, its subproblems counted. "
        f"Published answers next to the models, then in {', '.join(report['answers']) or 'no other folder'}. "
        "Seconds: the "
        "exact run (order search apart, in `order s`). Peak MiB: the child's peak RSS. BP: loopy BP "
        f"(max_iters={settings['bp_max_iters']}, tol={settings['bp_tol']:g}), its largest marginal error. "
        f"Load average {report['load_average_before']} before, {report['load_average_after']} after; "
        f"{report['cpu_count']} cores; commit {report['commit']}. libDAI: {report['libdai']}.",
        "",
        f"**Summary:** {summary_line(report['summary'])}.",
        "",
        "| instance | variables | largest clique (vars / entries) | log Z error | max marginal error | MAP ln p gap "
        "| order s | exact s | peak MiB | BP marginal error | BP s | status |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, row in report["instances"].items():
        if "largest_clique_entries" in row:
            clique = f"{row['largest_clique_variables']} / {row['largest_clique_entries']:.3g}"
        else:
            at_least = row.get("largest_clique_entries_at_least")
            clique = "" if at_least is None else f">= {at_least:.3g}"
            if "subproblems" in row:
                clique += f", {row['subproblems']} subproblems"
        bp = cell(row.get("bp_marginal_error"), ".2g")
        if "bp_converged" in row and not row["bp_converged"]:
            bp += " (not converged)"
        lines.append(
            f"| {name} | {row.get('variables', '')} | {clique} | {cell(row.get('log_z_error'), '.2g')} "
            f"| {cell(row.get('marginal_error'), '.2g')} | {cell(row.get('map_log_p_gap'), '.2g')} "
            f"| {cell(row.get('order_seconds'), '.2f')} | {cell(row.get('exact_seconds'), '.2f')} "
            f"| {cell(row.get('peak_mib'), '.0f')} | {bp} | {cell(row.get('bp_seconds'), '.2f')} | {row['status']} |"
        )
    return "\n".join(lines) + "\n"


def main(folder: Path, answers: list[Path], settings: Settings, name: str, driver: str | None,
         libdai_commit: str | None) -> dict:
    models = sorted(folder.glob("*.uai"))
    if not models:
        sys.exit(f"--folder {folder}: no .uai files there")
    load_before = os.getloadavg()
    rows = {}
    for model in models:
        rows[model.name] = row = measure(model, answers, settings, driver)
        entries = row.get("largest_clique_entries", row.get("largest_clique_entries_at_least", math.nan))
        print(f"{model.name:<28} V={row.get('variables', '?'):<6} clique {entries:9.3g}"
              f"  lnZ err {row.get('log_z_error', math.nan):8.2g}  mar err {row.get('marginal_error', math.nan):8.2g}"
              f"  {row.get('exact_seconds', math.nan):7.2f} s  {row.get('peak_mib') or math.nan:6.0f} MiB"
              f"  bp err {row.get('bp_marginal_error', math.nan):8.2g}  {row['status']}", flush=True)
    commit = git_commit(short=True)
    report = {
        "folder": str(folder),
        "answers": [str(a) for a in answers],
        "settings": asdict(settings),
        "libdai": {"driver": driver, "commit": libdai_commit} if driver else "skipped (no --libdai-driver)",
        "summary": summary(rows, settings),
        "instances": rows,
        "load_average_before": load_before,
        "load_average_after": os.getloadavg(),
        "cpu_count": os.cpu_count(),
        "commit": commit,
    }
    print(summary_line(report["summary"]))
    print(write_results(name, report))
    (RESULTS_DIR / f"{name}.md").write_text(markdown(report))
    return report


def arguments(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--folder", type=Path, help="a folder of NAME.uai models (with NAME.uai.evid, answers)")
    parser.add_argument("--answers", type=Path, action="append", default=[],
                        help="a further folder of published NAME.uai.PR / .MAR / .MAP files (repeatable)")
    parser.add_argument("--timeout", type=float, default=Settings.timeout, help="seconds per instance")
    parser.add_argument("--max-clique-entries", type=int, default=Settings.max_clique_entries)
    parser.add_argument("--max-conditioned-entries", type=float, default=Settings.max_conditioned_entries,
                        help="refuse a conditioned solve whose subproblems times their clique entries is above")
    parser.add_argument("--max-gib", type=float, default=Settings.max_gib,
                        help="skip an instance whose clique tables are predicted above this")
    parser.add_argument("--bp-max-iters", type=int, default=Settings.bp_max_iters)
    parser.add_argument("--name", help="results file name (default uai_<folder name>)")
    parser.add_argument("--libdai-driver", default=os.environ.get("LIBDAI_UAI_DRIVER"))
    parser.add_argument("--libdai-commit", default=os.environ.get("LIBDAI_COMMIT"))
    parser.add_argument("--instance", type=Path, help=argparse.SUPPRESS)
    for kind in ("evid", "pr", "mar", "map"):
        parser.add_argument(f"--{kind}", type=Path, help=argparse.SUPPRESS)
    return parser.parse_args(argv)


if __name__ == "__main__":
    args = arguments()
    chosen = Settings(timeout=args.timeout, max_clique_entries=args.max_clique_entries,
                      max_conditioned_entries=args.max_conditioned_entries, max_gib=args.max_gib,
                      bp_max_iters=args.bp_max_iters)
    if args.instance is not None:
        given = {"evid": args.evid, "PR": args.pr, "MAR": args.mar, "MAP": args.map}
        run_instance(args.instance, {k: v for k, v in given.items() if v is not None}, chosen)
    elif args.folder is None:
        print("no --folder given: nothing to measure (fetch the UAI competition files, e.g. uai2014/MAR of the "
              "public mroavi/uai repository, and pass their folder)")
    else:
        main(args.folder, args.answers, chosen, args.name or f"uai_{args.folder.name}", args.libdai_driver,
             args.libdai_commit)

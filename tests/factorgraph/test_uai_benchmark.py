"""``benchmarks/uai.py`` on the committed UAI 2014 ``Pedigree_11`` (model, evidence, published PR and MAR).

Each instance runs in a child process of its own, as the benchmark runs it; loopy BP is cut to one sweep
so that each test takes a few seconds.
"""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "benchmarks"))
import uai  # noqa: E402

FOLDER = Path(__file__).parent / "data" / "uai2014"
MODEL = FOLDER / "Pedigree_11.uai"
QUICK = uai.Settings(bp_max_iters=1)


@pytest.fixture(scope="module")
def row():
    return uai.measure(MODEL, [], QUICK, None)


def test_the_published_answers_next_to_the_model_are_found():
    found = uai.answer_files(MODEL, [])
    assert found == {"evid": FOLDER / "Pedigree_11.uai.evid", "PR": FOLDER / "Pedigree_11.uai.PR",
                     "MAR": FOLDER / "Pedigree_11.uai.MAR"}


def test_exact_marginals_match_the_published_mar_to_1e_6(row):
    """The MAR file prints 6 significant digits: its rounding alone is up to 5e-7."""
    assert row["status"] == "exact"
    assert row["marginal_error"] < 1e-6


def test_exact_log_z_matches_the_published_pr_to_its_printed_precision(row):
    """The PR file prints log10 Z = -17.2155, so 1e-6 cannot be asked of it: half a unit of its last
    digit is 5e-5 in log10, 1.15e-4 in natural log. The engine's ln Z is -39.640140014 (it agrees with
    libDAI to 1e-14, issue 22), 1.4e-5 from the printed value."""
    assert row["log_z_published_precision"] == pytest.approx(0.5e-4 * 2.302585092994046)
    assert row["log_z_error"] < 2e-5
    assert row["agrees"]


def test_peak_memory_and_times_are_recorded(row):
    assert row["peak_mib"] > 0
    assert row["exact_seconds"] > 0 and row["wall_seconds"] > row["exact_seconds"]
    assert row["largest_clique_entries"] == 2**21


def test_an_instance_above_the_clique_limit_is_conditioned_and_still_agrees():
    """Under 2**20 entries no order fits Pedigree_11 (2.1e6 at best): it is solved on a cutset's
    subproblems, to the same published answers."""
    conditioned = uai.measure(MODEL, [], uai.Settings(max_clique_entries=2**20, bp_max_iters=1), None)
    assert conditioned["status"] == "exact" and conditioned["conditioned"]
    assert conditioned["largest_clique_entries_at_least"] > 2**20
    assert conditioned["subproblems"] >= 2
    assert conditioned["agrees"]


def test_a_child_past_its_time_limit_is_killed_and_recorded():
    late = uai.measure(MODEL, [], uai.Settings(timeout=0.2, bp_max_iters=1), None)
    assert late["status"] == "timeout after 0.2 s"
    assert late["wall_seconds"] < 5


def test_a_libdai_driver_is_run_beside_and_its_answers_compared(tmp_path):
    """A stand-in driver (libDAI is not installed here) that answers with the published MAR."""
    driver = tmp_path / "driver"
    driver.write_text(
        f"#!{sys.executable}\n"
        "import json, sys\n"
        "from aifgraph.factorgraph import io\n"
        "marginals = [m.tolist() for m in io.read_marginals(sys.argv[1] + '.MAR')]\n"
        "print(json.dumps({'log_z': -39.64, 'marginals': marginals, 'seconds': 0.25, 'peak_mib': 100.0}))\n")
    driver.chmod(0o755)
    side = uai.measure(MODEL, [], QUICK, str(driver))["libdai"]
    assert side["status"] == "exact"
    assert side["marginal_error"] == 0.0
    assert side["log_z_difference"] == pytest.approx(0.00014, abs=1e-5)
    assert side["ours_over_libdai_seconds"] > 0

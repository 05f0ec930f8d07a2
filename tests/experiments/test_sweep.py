"""Resumable sweeps: every finished run is on disk at once; a resumed sweep loses nothing, duplicates nothing."""

import json

import pytest

from experiments.agents import run_spec
from experiments.sweep import RUNS_FILE, RunSpec, read_runs, run_sweep

SPECS = [RunSpec("w", agent, seed, 10) for agent in ("a", "b") for seed in range(3)]
TINY = "0 1 2\n"


class Killed(Exception):
    """Stands for the process being killed in the middle of a sweep."""


def fake_run(spec: RunSpec) -> dict:
    return {"success": True, "steps_structure": spec.seed, "steps_discovery": spec.seed, "oracle": 1}


def dies_after(n_runs: int):
    """A run function that finishes ``n_runs`` runs, then 'is killed' on the next."""
    calls = []

    def run(spec: RunSpec) -> dict:
        if len(calls) == n_runs:
            raise Killed
        calls.append(spec.key)
        return fake_run(spec)

    return run, calls


def keys_on_disk(out_dir) -> list[str]:
    return [r["key"] for r in read_runs(out_dir / RUNS_FILE)]


def test_a_sweep_killed_after_its_first_run_and_resumed_has_each_run_exactly_once(tmp_path):
    first, _ = dies_after(1)
    with pytest.raises(Killed):
        run_sweep(SPECS, first, tmp_path)
    assert keys_on_disk(tmp_path) == [SPECS[0].key]
    resumed_calls = []

    def run(spec):
        resumed_calls.append(spec.key)
        return fake_run(spec)

    records = run_sweep(SPECS, run, tmp_path, resume=True)
    assert sorted(keys_on_disk(tmp_path)) == sorted(s.key for s in SPECS)
    assert resumed_calls == [s.key for s in SPECS[1:]]  # the finished run is not run again
    assert sorted(r["key"] for r in records) == sorted(s.key for s in SPECS)


def test_each_record_holds_the_spec_and_the_result(tmp_path):
    records = run_sweep(SPECS[:1], fake_run, tmp_path)
    assert records == [{"key": SPECS[0].key, "world": "w", "agent": "a", "seed": 0, "max_steps": 10, "options": {},
                        **fake_run(SPECS[0])}]
    assert read_runs(tmp_path / RUNS_FILE) == records


def test_a_line_cut_short_by_a_kill_is_dropped_and_its_run_done_again(tmp_path):
    run_sweep(SPECS[:2], fake_run, tmp_path)
    path = tmp_path / RUNS_FILE
    text = path.read_text()
    path.write_text(text[: text.index("\n") + 1] + text[text.index("\n") + 1:][:15])  # second line cut
    run_sweep(SPECS[:2], fake_run, tmp_path, resume=True)
    assert keys_on_disk(tmp_path) == [SPECS[0].key, SPECS[1].key]
    assert all(json.loads(line) for line in path.read_text().splitlines())


def test_a_corrupt_line_before_the_last_is_an_error(tmp_path):
    run_sweep(SPECS[:2], fake_run, tmp_path)
    path = tmp_path / RUNS_FILE
    lines = path.read_text().splitlines()
    path.write_text("{not json\n" + lines[1] + "\n")
    with pytest.raises(ValueError, match="line 1 is not valid JSON"):
        run_sweep(SPECS, fake_run, tmp_path, resume=True)


def test_an_existing_sweep_is_not_appended_to_without_resume(tmp_path):
    run_sweep(SPECS[:1], fake_run, tmp_path)
    with pytest.raises(ValueError, match="pass resume"):
        run_sweep(SPECS, fake_run, tmp_path)


def test_records_of_other_specs_stay_in_the_file_but_are_not_returned(tmp_path):
    run_sweep(SPECS, fake_run, tmp_path)
    records = run_sweep(SPECS[:2], fake_run, tmp_path, resume=True)
    assert [r["key"] for r in records] == [s.key for s in SPECS[:2]]
    assert len(keys_on_disk(tmp_path)) == len(SPECS)


def test_duplicate_specs_are_refused(tmp_path):
    with pytest.raises(ValueError, match="unique keys"):
        run_sweep([SPECS[0], SPECS[0]], fake_run, tmp_path)


@pytest.mark.parametrize("jobs", [0, 1.5, True])
def test_jobs_must_be_a_positive_int(tmp_path, jobs):
    with pytest.raises(ValueError, match="jobs"):
        run_sweep(SPECS, fake_run, tmp_path, jobs=jobs)


def test_an_unknown_executor_is_refused(tmp_path):
    with pytest.raises(ValueError, match="executor"):
        run_sweep(SPECS, fake_run, tmp_path, executor="threads")


def test_the_key_tells_options_apart():
    assert RunSpec("w", "a", 0, 10).key != RunSpec("w", "a", 0, 10, (("inference", "mmp"),)).key


def tiny_specs(tmp_path) -> list[RunSpec]:
    layout = tmp_path / "tiny.txt"
    layout.write_text(TINY)
    return [RunSpec(str(layout), "ours", seed, 20) for seed in range(3)]


def without_timing(records):
    return sorted(({k: v for k, v in r.items() if k != "cpu_seconds"} for r in records), key=lambda r: r["key"])


def test_local_processes_give_the_records_of_a_serial_sweep(tmp_path):
    specs = tiny_specs(tmp_path)
    serial = run_sweep(specs, run_spec, tmp_path / "serial")
    parallel = run_sweep(specs, run_spec, tmp_path / "parallel", jobs=2)
    assert without_timing(parallel) == without_timing(serial)


@pytest.mark.slow  # starting a local cluster takes 5 to 15 s
def test_a_local_dask_cluster_gives_the_records_of_a_serial_sweep(tmp_path):
    pytest.importorskip("dask.distributed")
    specs = tiny_specs(tmp_path)
    serial = run_sweep(specs, run_spec, tmp_path / "serial")
    on_dask = run_sweep(specs, run_spec, tmp_path / "dask", jobs=2, executor="dask")
    assert without_timing(on_dask) == without_timing(serial)

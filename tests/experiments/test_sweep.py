"""Resumable sweeps: every finished run is on disk at once; a resumed sweep loses nothing, duplicates nothing."""

import json

import pytest

from aifgraph.experiments.agents import run_spec
from aifgraph.experiments.files import LOCK_FILE, Locked
from aifgraph.experiments.sweep import RUNS_FILE, RunSpec, read_runs, run_sweep, spec_fingerprint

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


def test_each_record_holds_the_spec_the_result_and_the_fingerprint(tmp_path):
    records = run_sweep(SPECS[:1], fake_run, tmp_path, fingerprint=lambda spec: f"fp-{spec.seed}")
    assert records == [{"key": SPECS[0].key, "world": "w", "agent": "a", "seed": 0, "max_steps": 10, "options": {},
                        **fake_run(SPECS[0]), "fingerprint": "fp-0"}]
    assert read_runs(tmp_path / RUNS_FILE) == records


def test_the_specs_fields_win_over_the_results(tmp_path):
    """A run function reports its world by name; two layout files of one name stay two worlds."""
    [record] = run_sweep(SPECS[:1], lambda spec: {**fake_run(spec), "world": "renamed"}, tmp_path)
    assert record["world"] == "w"


def test_a_line_cut_short_by_a_kill_is_dropped_and_its_run_done_again(tmp_path):
    run_sweep(SPECS[:2], fake_run, tmp_path)
    path = tmp_path / RUNS_FILE
    text = path.read_text()
    path.write_text(text[: text.index("\n") + 1] + text[text.index("\n") + 1:][:15])  # second line cut
    messages = []
    run_sweep(SPECS[:2], fake_run, tmp_path, resume=True, warn=messages.append)
    assert keys_on_disk(tmp_path) == [SPECS[0].key, SPECS[1].key]
    assert all(json.loads(line) for line in path.read_text().splitlines())
    assert len(messages) == 1 and "line 2 is not a run record" in messages[0], messages


def counting(run):
    """``run`` and the keys of the specs it was called on."""
    calls = []

    def counted(spec):
        calls.append(spec.key)
        return run(spec)

    return counted, calls


@pytest.mark.parametrize("garbage", ["{not json", "[1, 2]", '{"no": "key"}', "\x00\x01"])
def test_a_garbage_line_is_reported_dropped_and_its_run_done_again(tmp_path, garbage):
    run_sweep(SPECS[:3], fake_run, tmp_path)
    path = tmp_path / RUNS_FILE
    lines = path.read_text().splitlines()
    path.write_text("\n".join([lines[0], garbage, lines[2]]) + "\n")  # the second run's line replaced
    messages = []
    run, calls = counting(fake_run)
    run_sweep(SPECS[:3], run, tmp_path, resume=True, warn=messages.append)
    assert calls == [SPECS[1].key]
    assert sorted(keys_on_disk(tmp_path)) == sorted(s.key for s in SPECS[:3])
    assert len(messages) == 1 and "line 2 is not a run record" in messages[0], messages


def test_a_record_without_the_fields_asked_for_is_reported_and_run_again(tmp_path):
    run_sweep(SPECS[:2], fake_run, tmp_path)
    path = tmp_path / RUNS_FILE
    first, second = (json.loads(line) for line in path.read_text().splitlines())
    del second["success"]
    path.write_text(json.dumps(first) + "\n" + json.dumps(second) + "\n")
    messages = []
    run, calls = counting(fake_run)
    records = run_sweep(SPECS[:2], run, tmp_path, resume=True, fields=("success",), warn=messages.append)
    assert calls == [SPECS[1].key]
    assert all("success" in r for r in records) and len(read_runs(path)) == 2
    assert len(messages) == 1 and "line 2 is without the fields success" in messages[0], messages


def test_a_duplicated_line_is_dropped_with_a_warning_and_counted_once(tmp_path):
    run_sweep(SPECS[:2], fake_run, tmp_path)
    path = tmp_path / RUNS_FILE
    path.write_text(path.read_text() + path.read_text().splitlines()[0] + "\n")
    messages = []
    run, calls = counting(fake_run)
    records = run_sweep(SPECS[:2], run, tmp_path, resume=True, warn=messages.append)
    assert calls == []
    assert [r["key"] for r in records] == [SPECS[0].key, SPECS[1].key]
    assert keys_on_disk(tmp_path) == [SPECS[0].key, SPECS[1].key]
    assert len(messages) == 1 and "line 3 is a repeat of an earlier record (first: line 1)" in messages[0], messages


def test_resuming_with_another_step_limit_runs_again_every_run_made_with_the_old_one(tmp_path):
    run_sweep(SPECS[:2], fake_run, tmp_path)
    longer = [RunSpec(s.world, s.agent, s.seed, 400) for s in SPECS[:2]]
    assert [s.key for s in longer] == [s.key for s in SPECS[:2]]  # the same runs, by key
    messages = []
    run, calls = counting(fake_run)
    records = run_sweep(longer, run, tmp_path, resume=True, warn=messages.append)
    assert calls == [s.key for s in longer]
    assert [r["max_steps"] for r in read_runs(tmp_path / RUNS_FILE)] == [400, 400]
    assert [r["fingerprint"] for r in records] == [spec_fingerprint(s) for s in longer]
    assert len(messages) == 1 and "another configuration" in messages[0], messages


def test_resuming_with_another_fingerprint_runs_again_only_the_runs_it_changes(tmp_path):
    run_sweep(SPECS, fake_run, tmp_path, fingerprint=lambda spec: "old")
    run, calls = counting(fake_run)
    run_sweep(SPECS, run, tmp_path, resume=True, fingerprint=lambda spec: "new" if spec.agent == "b" else "old",
              warn=lambda message: None)
    assert calls == [s.key for s in SPECS if s.agent == "b"]
    assert sorted(keys_on_disk(tmp_path)) == sorted(s.key for s in SPECS)


def test_a_second_sweep_of_a_held_directory_is_refused_naming_the_holder(tmp_path, hold):
    holder = hold(tmp_path)
    with pytest.raises(Locked, match=f"in use by process {holder.pid}"):
        run_sweep(SPECS, fake_run, tmp_path)
    holder.kill()
    holder.wait()
    assert not (tmp_path / RUNS_FILE).exists()
    run_sweep(SPECS, fake_run, tmp_path)  # the lock went with its holder
    assert (tmp_path / LOCK_FILE).exists()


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


def test_a_record_of_an_older_version_without_a_fingerprint_is_run_again(tmp_path):
    run_sweep(SPECS[:1], fake_run, tmp_path)
    path = tmp_path / RUNS_FILE
    record = json.loads(path.read_text())
    del record["fingerprint"]
    path.write_text(json.dumps(record) + "\n")
    messages = []
    run, calls = counting(fake_run)
    run_sweep(SPECS[:1], run, tmp_path, resume=True, warn=messages.append)
    assert calls == [SPECS[0].key]
    assert len(messages) == 1 and "line 1 is recorded without a fingerprint" in messages[0], messages

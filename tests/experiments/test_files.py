"""Safe files on disk: a file is replaced whole or not at all; a directory is held by one process at a time."""

import os
import subprocess
import sys

import pytest

from aifgraph.experiments.files import (LOCK_FILE, DirectoryLock, Locked, atomic_path, check_writable,
                                       remove_stray_temporaries, write_text)
from aifgraph.experiments.sweep import RunSpec, run_sweep

KILLED_WRITER = """
import sys, time
from aifgraph.experiments.files import atomic_path
with atomic_path(sys.argv[1]) as temporary:
    temporary.write_text("half")
    print("writing", flush=True)
    time.sleep(60)
"""


class Killed(Exception):
    """Stands for the process dying in the middle of a write."""


def test_a_write_that_fails_halfway_leaves_the_old_file_whole_and_no_temporary(tmp_path):
    path = tmp_path / "map.npz"
    path.write_text("old map")
    with pytest.raises(Killed):
        with atomic_path(path) as temporary:
            temporary.write_text("half a new m")
            raise Killed
    assert path.read_text() == "old map"
    assert os.listdir(tmp_path) == ["map.npz"]


def test_a_write_replaces_the_file_only_when_it_is_whole(tmp_path):
    path = tmp_path / "summary.json"
    path.write_text("old")
    with atomic_path(path) as temporary:
        temporary.write_text("new")
        assert path.read_text() == "old" and temporary.parent == tmp_path
    assert path.read_text() == "new"
    assert os.listdir(tmp_path) == ["summary.json"]


def test_an_error_of_a_write_that_names_no_file_is_raised_naming_the_target(tmp_path):
    with pytest.raises(OSError, match="No space left on device") as raised:
        with atomic_path(tmp_path / "runs.jsonl"):
            raise OSError(28, "No space left on device")  # as a write to an open file on a full disk
    assert raised.value.filename == str(tmp_path / "runs.jsonl") and raised.value.errno == 28


def test_write_text_creates_a_file_with_the_usual_permissions(tmp_path):
    path = write_text(tmp_path / "a.md", "é\n")
    assert path.read_bytes() == "é\n".encode()
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_check_writable_creates_the_directory(tmp_path):
    assert check_writable(tmp_path / "a" / "b").is_dir()
    assert os.listdir(tmp_path / "a" / "b") == []


def test_check_writable_refuses_a_file(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(NotADirectoryError) as error:
        check_writable(tmp_path / "file")
    assert error.value.filename == str(tmp_path / "file")


def test_a_held_directory_is_refused_to_another_process_naming_the_holder(tmp_path, hold):
    holder = hold(tmp_path)
    with pytest.raises(Locked, match=f"{tmp_path} is in use by process {holder.pid}"):
        with DirectoryLock(tmp_path):
            pass


def test_a_lock_goes_with_its_holder_even_when_killed(tmp_path, hold):
    holder = hold(tmp_path)
    holder.kill()
    holder.wait()
    with DirectoryLock(tmp_path):
        assert (tmp_path / LOCK_FILE).read_text() == f"{os.getpid()}\n"


def test_the_holder_may_take_its_directory_again_and_keeps_it_until_the_outer_block_ends(tmp_path):
    with DirectoryLock(tmp_path):
        with DirectoryLock(tmp_path / "."):
            pass
        probe = subprocess.run([sys.executable, "-c", (
            "from aifgraph.experiments.files import DirectoryLock, Locked\n"
            f"try:\n    DirectoryLock({str(tmp_path)!r}).__enter__()\nexcept Locked:\n    print('refused')")],
            capture_output=True, text=True, check=True)
        assert probe.stdout == "refused\n"


def writer_killed_mid_write(target) -> subprocess.Popen:
    """A process that has half written ``target``'s temporary file, and is still writing."""
    writer = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(target)], stdout=subprocess.PIPE, text=True)
    assert writer.stdout.readline() == "writing\n"
    return writer


def temporaries(directory) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.endswith(".tmp"))


def test_the_temporary_of_a_killed_writer_is_removed_and_a_live_writers_is_not(tmp_path):
    (tmp_path / "summary.md").write_text("old")
    writer = writer_killed_mid_write(tmp_path / "summary.md")
    try:
        stray = temporaries(tmp_path)
        assert len(stray) == 1 and stray[0].startswith(f".summary.md.{writer.pid}.")
        assert remove_stray_temporaries(tmp_path) == [] and temporaries(tmp_path) == stray  # still writing
    finally:
        writer.kill()
        writer.wait()
    assert remove_stray_temporaries(tmp_path) == [tmp_path / stray[0]]
    assert temporaries(tmp_path) == [] and (tmp_path / "summary.md").read_text() == "old"


def test_files_that_only_look_temporary_are_left_alone(tmp_path):
    for name in (".notes.tmp", ".a.12x.deadbeef.tmp", "a.1.deadbeef.tmp", ".a.1.DEADBEEF.tmp"):
        (tmp_path / name).write_text("kept")
    assert remove_stray_temporaries(tmp_path) == []
    assert len(list(tmp_path.iterdir())) == 4


def test_a_sweep_starts_by_removing_the_temporaries_of_killed_writers(tmp_path):
    writer = writer_killed_mid_write(tmp_path / "runs.jsonl")
    writer.kill()
    writer.wait()
    assert len(temporaries(tmp_path)) == 1
    run_sweep([RunSpec("w", "a", 0, 1)], lambda spec: {"value": 1}, tmp_path)
    assert temporaries(tmp_path) == []

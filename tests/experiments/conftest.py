"""Fixtures of the experiments tests."""

import subprocess
import sys

import pytest


@pytest.fixture
def hold():
    """``hold(directory)`` starts a process that holds ``directory`` (`experiments.files.DirectoryLock`) and
    returns it once it holds it; it is killed when the test ends, if the test has not killed it."""
    processes = []

    def start(directory) -> subprocess.Popen:
        process = subprocess.Popen([sys.executable, "-c", (
            "import time; from aifgraph.experiments.files import DirectoryLock\n"
            f"with DirectoryLock({str(directory)!r}):\n"
            "    print('held', flush=True); time.sleep(60)")], stdout=subprocess.PIPE, text=True)
        processes.append(process)
        assert process.stdout.readline() == "held\n"
        return process

    yield start
    for process in processes:
        process.kill()
        process.wait()
        process.stdout.close()

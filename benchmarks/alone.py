"""One call in a fresh process, so that the process's peak RSS is that call's alone."""

from __future__ import annotations

import multiprocessing


def _child(function, arguments, queue) -> None:
    queue.put(function(*arguments))


def run_alone(function, *arguments):
    """``function(*arguments)`` (a module-level function, its result picklable) in a fresh ``spawn`` process."""
    context = multiprocessing.get_context("spawn")
    queue = context.Queue()
    process = context.Process(target=_child, args=(function, arguments, queue))
    process.start()
    result = queue.get()
    process.join()
    return result

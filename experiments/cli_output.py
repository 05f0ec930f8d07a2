"""What the commands of `experiments.cli` and `experiments.cell_cli` share: the error of bad input
(:class:`UsageError`), the world of a ``--layout`` file, output paths checked before an episode runs, an episode's files written so that a kill
never leaves them mismatched, the progress bars and a sweep's warnings.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from tqdm import tqdm

from aifgraph.envs import World
from aifgraph.experiments import agents, files
from aifgraph.experiments.sweep import RUNS_FILE, RunSpec, run_sweep

PROG = "aifgraph"
ANIMATION_DEFAULT = "episode.gif"
"""The file ``explore --animate`` writes into the output directory when it is given no file."""
ANIMATION_IN_OUT = Path(ANIMATION_DEFAULT)
"""``--animate`` given without a file (argparse passes a ``const`` as it is, so it is told apart by identity)."""
EPISODE_FILES = ("summary.json", "trace.jsonl")
"""An episode's files besides its figures, the summary first (the first removed, the last written)."""


class UsageError(Exception):
    """Bad input found after parsing (an unknown world, a start that is not a room, ...)."""


def layout_world(path: Path) -> World:
    """The world of ``--layout``'s file (`experiments.agents.read_layout`: named by the file's stem, a
    byte-order mark skipped); a file that cannot be read or is not a layout is a :class:`UsageError`."""
    try:
        return agents.read_layout(path)
    except OSError as error:
        raise UsageError(f"--layout: cannot read {path}: {error.strerror}") from None
    except ValueError as error:
        raise UsageError(f"--layout {error}") from None


def output_dir(path: Path, option: str) -> Path:
    """``path`` made and proved writable before any episode runs (:func:`experiments.files.check_writable`)."""
    try:
        return files.check_writable(path)
    except OSError as error:
        raise UsageError(f"{option} {path}: {error.strerror}: give a directory that can be written") from None


def output_file(path: Path, option: str) -> Path:
    """``path`` (a file to be replaced) checked before any episode runs: not a directory, in a writable one,
    where the temporary files of killed writers are removed (`experiments.files.remove_stray_temporaries`)."""
    if path.is_dir():
        raise UsageError(f"{option} {path} is a directory: give a file name")
    try:
        files.check_writable(path.parent)
    except OSError as error:
        raise UsageError(f"{option} {path}: cannot write in {path.parent} ({error.strerror}): give a file in a "
                         "directory that can be written") from None
    files.remove_stray_temporaries(path.parent)
    return path


def animation_file(out: Path, given: Path) -> Path:
    """The file of ``explore --animate`` (``given``, or :data:`ANIMATION_DEFAULT` in ``out``), checked before any
    episode runs: a ``.gif`` or, with ffmpeg on PATH, ``.mp4``, in a directory that can be written."""
    from aifgraph.experiments.figures.animation import check_animation_path

    path = out / ANIMATION_DEFAULT if given is ANIMATION_IN_OUT else given
    try:
        check_animation_path(path)
    except ValueError as error:
        raise UsageError(f"--animate: {error}") from None
    return output_file(path, "--animate")


def write_episode(out: Path, summary: dict, steps: list[dict], write_rest) -> list[Path]:
    """An episode's files in ``out``, so that a kill never leaves them mismatched: the old ``summary.json`` is
    removed first and the new one written last, each file replaced whole (`experiments.files`), and the old
    episode files this run does not write are removed, with the temporary files of killed writers
    (`experiments.files.remove_stray_temporaries`). ``write_rest()`` writes the others (the saved map, the
    figures) and returns their paths."""
    from aifgraph.experiments.figures import EPISODE_FIGURES

    files.remove_stray_temporaries(out)
    for name in (*EPISODE_FILES, *EPISODE_FIGURES.values(), ANIMATION_DEFAULT):
        (out / name).unlink(missing_ok=True)
    files.write_text(out / "trace.jsonl", "".join(json.dumps(row) + "\n" for row in steps))
    written = [out / "trace.jsonl", *write_rest()]
    files.write_text(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return [out / "summary.json", *written]


class StepBar:
    """A tqdm bar over an episode's steps, called as ``on_step(step, max_steps)`` after each step.

    ``first_step`` is the number the first step is reported with: 0 at room level (steps ``t = 0 ..
    max_steps``, ``max_steps + 1`` in all), 1 at cell level (the count of actions taken, ``max_steps`` in all).
    """

    def __init__(self, description: str, disable: bool, first_step: int = 0):
        self.bar = tqdm(desc=description, unit="step", disable=disable, leave=False)
        self.first_step = first_step

    def __call__(self, step: int, max_steps: int) -> None:
        self.bar.total = max_steps + 1 - self.first_step
        self.bar.update(step + 1 - self.first_step - self.bar.n)

    def close(self) -> None:
        self.bar.close()


def swept(command: str, specs: list[RunSpec], run, out: Path, args, **options) -> list[dict]:
    """The records of a sweep command's ``run_sweep`` into ``out`` (held by the caller), with its progress bar
    and one-line warnings; a ``runs.jsonl`` already holding runs is refused unless ``args.resume``.
    ``options`` go to ``run_sweep`` (the executor, the fingerprint, the fields)."""
    runs_file = out / RUNS_FILE
    if runs_file.exists() and not args.resume and runs_file.read_bytes().strip():
        raise UsageError(f"{runs_file} already holds runs: pass --resume to continue it, or choose --out")
    bar = tqdm(desc=command, unit="run", disable=args.no_progress, smoothing=0.1)

    def progress(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    def warn(message: str) -> None:
        print(f"{PROG} {command}: warning: {message}", file=sys.stderr)

    try:
        return run_sweep(specs, run, out, resume=args.resume, jobs=args.jobs, progress=progress, warn=warn,
                         **options)
    finally:
        bar.close()

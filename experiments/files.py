"""Safe files on disk: every file the command line writes is replaced whole, and a sweep's directory is
held by one process at a time.

- :func:`atomic_path` gives a temporary path in the same folder as the target; when the block that writes it
  ends normally, the file is flushed to disk and ``os.replace``-d onto the target, else it is removed. A
  process killed while writing leaves the old file whole (and at most a stray ``.NAME.PID.HEX.tmp``, which
  :func:`remove_stray_temporaries` clears once that process is gone). :func:`write_text` is the common case.
  An ``OSError`` that names no file (a full disk) is raised again naming the file written (:func:`naming`).
- :func:`check_writable` makes a directory and proves that a file can be created in it, so that a command
  finds a bad output path before it runs an episode, not after.
- :class:`DirectoryLock` is an advisory lock (``fcntl.flock`` on ``DIR/.aifgraph.lock``, which holds the
  holder's pid): a second process is refused at once with :class:`Locked`, naming the holder. The kernel
  drops the lock when its holder exits, however it exits. The process that holds a directory may take it
  again (nested), so a caller can hold it across a sweep and the reports written after it.
"""

from __future__ import annotations

import fcntl
import os
import re
import secrets
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

LOCK_FILE = ".aifgraph.lock"
"""Name of the lock file inside a locked directory."""


class Locked(Exception):
    """The directory is held by another process (its pid in the message when it could be read)."""


TEMPORARY_NAME = re.compile(r"\.(?P<name>.+)\.(?P<pid>[0-9]+)\.[0-9a-f]{8}\.tmp")
"""The name of a temporary file: ``.NAME.PID.HEX.tmp`` (the target's name, the writer's pid, 8 hex digits)."""


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stray_temporaries(directory: str | Path) -> list[Path]:
    """Remove the temporary files (:data:`TEMPORARY_NAME`) in ``directory`` whose writer's pid is no longer a
    live process (a writer killed mid-write); a live writer's are left alone. Returns the removed paths."""
    removed = []
    for path in sorted(Path(directory).glob(".*.tmp")):
        match = TEMPORARY_NAME.fullmatch(path.name)
        if match and not _alive(int(match["pid"])):
            path.unlink(missing_ok=True)
            removed.append(path)
    return removed


@contextmanager
def naming(path: str | Path) -> Iterator[None]:
    """Raise an ``OSError`` of the block that names no file (a write to an open file on a full disk) again
    with ``path`` as its ``filename``, so that its message says which file failed."""
    try:
        yield
    except OSError as error:
        if error.filename is not None:
            raise
        raise OSError(error.errno, error.strerror or str(error), str(path)) from error


@contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path`` (already created, empty) to write; on normal exit it replaces
    ``path`` in one step, on an exception it is removed and ``path`` is untouched (an ``OSError`` that names
    no file is raised naming ``path``, :func:`naming`)."""
    path = Path(path)
    temporary = _temporary(path)
    temporary.open("xb").close()
    try:
        with naming(path):
            yield temporary
            with temporary.open("rb") as written:
                os.fsync(written.fileno())
            os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_text(path: str | Path, text: str) -> Path:
    """Replace ``path`` whole by ``text`` (UTF-8), atomically (:func:`atomic_path`); returns ``path``."""
    with atomic_path(path) as temporary:
        temporary.write_text(text, encoding="utf-8")
    return Path(path)


def check_writable(directory: str | Path) -> Path:
    """Create ``directory`` (and its parents) if missing and create and remove a file in it.

    Raises:
        NotADirectoryError: ``directory`` (or a parent) is a file.
        OSError: it cannot be created or written (``filename`` and ``strerror`` say which and why).
    """
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise NotADirectoryError(20, "a file, not a directory", str(directory))
    directory.mkdir(parents=True, exist_ok=True)
    probe = _temporary(directory / "probe")
    probe.open("xb").close()
    probe.unlink()
    return directory


_HELD: dict[Path, list] = {}
"""The directories this process holds: resolved path -> [open lock file, nesting depth]."""


class DirectoryLock:
    """Hold ``directory`` (created if missing) for this process while the ``with`` block runs.

    Raises (on entry):
        Locked: another process holds it.
    """

    def __init__(self, directory: str | Path):
        self.directory = Path(directory)

    def __enter__(self) -> DirectoryLock:
        self.directory.mkdir(parents=True, exist_ok=True)
        key = self.directory.resolve()
        if key in _HELD:
            _HELD[key][1] += 1
            return self
        file = (self.directory / LOCK_FILE).open("a+")
        try:
            fcntl.flock(file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            file.seek(0)
            holder = file.read().strip()
            file.close()
            who = f"process {holder}" if holder.isdigit() else "another process"
            raise Locked(f"{self.directory} is in use by {who} (another run writing it): wait for it to end, "
                         "or write elsewhere") from None
        file.truncate(0)
        file.write(f"{os.getpid()}\n")
        file.flush()
        _HELD[key] = [file, 1]
        return self

    def __exit__(self, *exc) -> None:
        key = self.directory.resolve()
        _HELD[key][1] -= 1
        if _HELD[key][1] == 0:
            file, _ = _HELD.pop(key)
            file.close()  # closing the file releases the lock

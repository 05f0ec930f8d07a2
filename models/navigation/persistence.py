"""Save and load a learnt map: plain arrays in an ``.npz`` file with a small JSON header, never pickle.

The file (written by ``numpy.savez_compressed``, read with ``numpy.load(..., allow_pickle=False)``) holds

- ``header``: a ``uint8`` array, the UTF-8 bytes of a JSON object ``{"format": FORMAT, "version":
  VERSION, "config": {the NavigationConfig fields}, "num_states": n, "num_colours": k, "num_poses": p}``;
- one array per entry of :data:`~models.navigation.model.MAP_ARRAYS` (their shapes and types are listed
  there), and nothing else.

:func:`save_map` replaces the file whole: it writes a temporary ``.NAME.PID.HEX.tmp`` beside it, flushes it to
disk and renames it onto ``path`` (``os.replace``), so a process killed while saving leaves the old map as it
was (and at most the stray temporary file).

A file that is not such an archive (corrupt, truncated), has another format or version, misses an array,
has one too many, or whose arrays do not fit together is refused with a ValueError that says which.
"""

from __future__ import annotations

import json
import os
import secrets
import zipfile
import zlib
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from .config import NavigationConfig
from .model import MAP_ARRAYS, PoseStateModel

FORMAT = "aifgraph-navigation-map"
"""The ``format`` of the header."""
VERSION = 2
"""The file version this module writes and reads."""
HEADER = "header"
"""Name of the header array."""

_UNREADABLE = (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error)
"""What ``numpy.load`` and the zip reader raise on a file that is not a sound archive."""


def save_map(path, model: PoseStateModel) -> None:
    """Write ``model``'s map and configuration to ``path`` (the name is used as given), replacing an old file
    only once the new one is whole (module docstring)."""
    if not isinstance(model, PoseStateModel):
        raise TypeError(f"model must be a PoseStateModel, got {type(model).__name__}")
    arrays = model.to_arrays()
    header = {"format": FORMAT, "version": VERSION, "config": asdict(model.config),
              "num_states": model.num_states, "num_colours": model.num_colours,
              "num_poses": len(model.poses)}
    encoded = np.frombuffer(json.dumps(header, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    path = Path(path)
    temporary = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(temporary, "xb") as file:
            np.savez_compressed(file, **{HEADER: encoded}, **arrays)
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def load_map(path) -> tuple[PoseStateModel, NavigationConfig]:
    """Read a map written by :func:`save_map`: the model (with the saved configuration) and that
    configuration.

    Raises:
        FileNotFoundError: no file at ``path``.
        ValueError: the file is not a map of this format and version, or its arrays are missing, extra or
            inconsistent (the message names the problem).
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no map file at {path}")
    try:
        loaded = np.load(path, allow_pickle=False)
        if not isinstance(loaded, np.lib.npyio.NpzFile):
            raise ValueError(f"{path} holds one array (a .npy file?), not the .npz archive of a map")
        with loaded as archive:
            contents = {name: archive[name] for name in archive.files}
    except _UNREADABLE as error:
        raise ValueError(f"{path} is not a readable map file (corrupt or truncated?): {error}") from None
    header = _read_header(contents.pop(HEADER, None), path)
    missing = sorted(set(MAP_ARRAYS) - set(contents))
    extra = sorted(set(contents) - set(MAP_ARRAYS))
    if missing or extra:
        raise ValueError(f"{path}: map arrays missing {missing}, unexpected {extra}")
    config = _read_config(header, path)
    sizes = {"num_states": contents["state_pose"].shape[:1], "num_colours": contents["colours"].shape[:1],
             "num_poses": contents["poses"].shape[:1]}
    for name, shape in sizes.items():
        if header.get(name) is None or shape != (header[name],):
            raise ValueError(f"{path}: header says {name}={header.get(name)!r}, the arrays hold {shape}")
    try:
        model = PoseStateModel.from_arrays(config, contents)
    except (ValueError, TypeError) as error:
        raise ValueError(f"{path}: {error}") from None
    return model, config


def _read_header(raw, path: Path) -> dict:
    if raw is None:
        raise ValueError(f"{path}: no '{HEADER}' array, not a map file")
    if raw.dtype != np.uint8 or raw.ndim != 1:
        raise ValueError(f"{path}: the header must be a 1-D uint8 array, got {raw.dtype} {raw.shape}")
    try:
        header = json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: the header is not JSON: {error}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        found = header.get("format") if isinstance(header, dict) else header
        raise ValueError(f"{path}: header format must be {FORMAT!r}, got {found!r}")
    if header.get("version") != VERSION:
        raise ValueError(f"{path}: map file version {header.get('version')!r}; this library reads version {VERSION}")
    return header


def _read_config(header: dict, path: Path) -> NavigationConfig:
    values = header.get("config")
    known = {f.name for f in fields(NavigationConfig)}
    if not isinstance(values, dict):
        raise ValueError(f"{path}: header 'config' must be an object of NavigationConfig fields")
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"{path}: header 'config' has unknown fields {unknown}")
    try:
        return NavigationConfig(**values)
    except (ValueError, TypeError) as error:
        raise ValueError(f"{path}: header 'config' is not a valid NavigationConfig: {error}") from None

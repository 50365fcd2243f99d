"""The benchmark's one on-disk cache: finished training runs and evaluation jobs, so a killed or
repeated run redoes only what is missing.

One format (a pickle per entry, written atomically) and one key function (:func:`key`: a hash of
the entry's canonical description, with the checksum of every file it reads); what an entry
holds is its caller's (a training run's model path and wall time, a job's episode records). An
entry that does not load (written by another version of the code, cut short) is a miss.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from pathlib import Path
from typing import Any

from quad_env.bench.reports import atomic_open


def file_digest(path: str | Path) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def key(description: Any, files: tuple[str, ...] = ()) -> str:
    """The cache key of an entry: its description (JSON-able, nested mappings by sorted keys, other
    objects by ``repr``), the package version and the checksum of each existing file in ``files``."""
    from quad_env import __version__

    digests = {f: file_digest(f) for f in files if os.path.isfile(f)}
    text = json.dumps([__version__, description, sorted(digests.items())], sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


class Cache:
    """Entries of one results folder's ``cache/``, each a pickle named ``<kind>_<key>.pkl``.

    Args:
        directory: Where the entries live (created on the first store); None: a cache that holds
            nothing (every lookup misses, nothing is written).
    """

    def __init__(self, directory: str | Path | None) -> None:
        self.directory = None if directory is None else Path(directory)

    def _path(self, kind: str, entry_key: str) -> Path | None:
        return None if self.directory is None else self.directory / f"{kind}_{entry_key}.pkl"

    def load(self, kind: str, entry_key: str) -> Any | None:
        """The entry stored under ``(kind, entry_key)``, or None where there is none or it does not load."""
        path = self._path(kind, entry_key)
        if path is None or not path.is_file():
            return None
        try:
            with open(path, "rb") as f:
                return pickle.load(f)
        except (pickle.UnpicklingError, AttributeError, ImportError, EOFError, TypeError, ValueError):
            return None

    def store(self, kind: str, entry_key: str, value: Any) -> None:
        """Store ``value`` under ``(kind, entry_key)`` (atomically: a killed run leaves no torn entry)."""
        path = self._path(kind, entry_key)
        if path is None:
            return
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_open(path, "wb") as f:
            pickle.dump(value, f)

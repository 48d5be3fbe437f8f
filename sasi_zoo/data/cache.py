"""Preprocessing cache: a key from everything that affects the result, atomic writes, reuse.

Layout: ``<cache_dir>/<key>/{samples.npz, label_maps.json, meta.json}``; ``meta.json`` is written last,
so a folder without it is an interrupted write and is rebuilt. Every file is written to a temporary file
in the same folder and moved into place (:mod:`sasi_zoo.core.io`), so
concurrent readers (DDP ranks, dataloader workers) never see half a file.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

CACHE_VERSION = 1


def file_fingerprint(path: Path) -> list[Any]:
    """``[name, size, mtime_ns]`` of a file (or ``[name, None, None]`` when it does not exist)."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return [str(path), None, None]
    return [str(path), st.st_size, st.st_mtime_ns]


def cache_key(config: dict[str, Any]) -> str:
    """A short stable hash of a JSON-able configuration (sorted keys) and the cache version."""
    blob = json.dumps({"version": CACHE_VERSION, **config}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def read_json(path: Path) -> Any:
    with open(path, encoding="utf-8") as f:
        return json.load(f)

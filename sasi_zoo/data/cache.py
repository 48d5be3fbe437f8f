"""Preprocessing cache: a key from everything that affects the result, atomic writes, reuse.

Layout: ``<cache_dir>/<key>/{samples.npz, label_maps.json, meta.json}``; ``meta.json`` is written last,
so a folder without it is an interrupted write and is rebuilt. Every file is written to a temporary file
in the same folder and moved into place (:mod:`sasi_zoo.core.io`), so concurrent readers (DDP ranks,
dataloader workers) never see half a file.

Input files enter the key by **content** (blake2b of their bytes), not by size and mtime: a file replaced
by another of the same size with its mtime restored (``rsync -a``, ``cp -p``) changes the key. Hashes are
memoised in ``<cache_dir>/fingerprints.json`` under the file's ``(size, mtime_ns, inode, ctime_ns)``;
replacing or rewriting a file always changes its inode or ctime (ctime cannot be set back), so a memoised
hash is only reused for the very same bytes. Opening the cache takes an exclusive lock on
``<cache_dir>/.lock`` (processes preparing the same data wait and then reuse the first one's result);
under it, temporaries left by an interrupted writer are removed.
"""

from __future__ import annotations

import hashlib
import json
import os
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sasi_zoo.core.io import atomic_write_json, remove_stale_temporaries

try:
    import fcntl
except ImportError:  # not POSIX: no lock, no clean-up of temporaries
    fcntl = None

CACHE_VERSION = 2  # 2: content fingerprints
MEMO_FILE = "fingerprints.json"
LOCK_FILE = ".lock"
_CHUNK = 1 << 20


def _stat_key(st: os.stat_result) -> list[int]:
    return [st.st_size, st.st_mtime_ns, st.st_ino, st.st_ctime_ns]


class ContentHashes:
    """blake2b digests of files, memoised by ``(size, mtime_ns, inode, ctime_ns)`` in ``memo_file``."""

    def __init__(self, memo_file: Path | None = None) -> None:
        self.memo_file = memo_file
        self.memo: dict[str, list] = {}
        self.changed = False
        if memo_file is not None and memo_file.is_file():
            try:
                memo = read_json(memo_file)
            except (OSError, ValueError):  # a damaged memo only costs a re-hash
                memo = {}
            self.memo = memo if isinstance(memo, dict) else {}

    def fingerprint(self, path: Path) -> list[Any]:
        """``[name, size, digest]`` of a file (``[name, None, None]`` when it is missing or unreadable)."""
        name = os.path.abspath(path)
        try:  # O_NONBLOCK: a FIFO named by feat_p must not block the preparation
            with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb") as f:
                st = os.fstat(f.fileno())
                if not stat.S_ISREG(st.st_mode):  # a device or a FIFO: the motion loader reports it
                    return [str(path), None, None]
                before = _stat_key(st)
                entry = self.memo.get(name)
                if isinstance(entry, list) and entry[:-1] == before:
                    return [str(path), before[0], entry[-1]]
                digest = hashlib.blake2b(digest_size=16)
                while block := f.read(_CHUNK):
                    digest.update(block)
                after = _stat_key(os.fstat(f.fileno()))
        except (OSError, ValueError):  # missing, a directory, a NUL byte: the reader reports it
            return [str(path), None, None]
        if after == before:  # not rewritten while it was read
            self.memo[name] = [*before, digest.hexdigest()]
            self.changed = True
        return [str(path), after[0], digest.hexdigest()]

    def save(self) -> None:
        if self.changed and self.memo_file is not None:
            try:
                atomic_write_json(self.memo_file, self.memo)
            except OSError:  # a read-only cache folder: hashes are recomputed next time
                return
            self.changed = False


def _lock(cache_root: Path) -> int | None:
    if fcntl is None:
        return None
    try:
        cache_root.mkdir(parents=True, exist_ok=True)
        fd = os.open(cache_root / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError:  # a read-only cache folder: loading still works, building will say why it cannot
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
    except OSError:  # a file system without locks
        os.close(fd)
        return None
    return fd


@contextmanager
def opened_cache(cache_root: Path) -> Iterator[bool]:
    """Hold the cache lock (yields whether it is held); orphan temporaries are removed under it."""
    fd = _lock(cache_root)
    try:
        if fd is not None:
            for folder in [cache_root, *(p for p in cache_root.iterdir() if p.is_dir())]:
                remove_stale_temporaries(folder)
        yield fd is not None
    finally:
        if fd is not None:
            os.close(fd)  # releases the lock


def cache_key(config: dict[str, Any]) -> str:
    """A short stable hash of a JSON-able configuration (sorted keys) and the cache version."""
    blob = json.dumps({"version": CACHE_VERSION, **config}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def read_json(path: Path) -> Any:
    with open(path, encoding="utf-8") as f:
        return json.load(f)

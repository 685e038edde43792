"""On-disk cache of expensive results: atomic writes, checksummed entries, corrupt entries rebuilt.

The directory is ``$TDCSYM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/tdcsym`` (``~/.cache/tdcsym``).
An entry is ``MAGIC + sha256(payload) + payload`` with a pickled payload; an entry whose checksum or
unpickling fails is treated as missing (and rebuilt by the caller), never trusted.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

MAGIC = b"TDCSYM1\n"


def cache_dir() -> Path:
    env = os.environ.get("TDCSYM_CACHE_DIR")
    if env:
        root = Path(env)
    else:
        root = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "tdcsym"
    root.mkdir(parents=True, exist_ok=True)
    return root


def digest(*parts: object) -> str:
    """Hex key of the given parts (their text form)."""
    h = hashlib.sha256()
    for p in parts:
        h.update(repr(p).encode())
        h.update(b"\0")
    return h.hexdigest()[:32]


def source_hash(*paths: Path) -> str:
    """Hash of source files' contents: part of a cache key, so edited code never meets a stale entry."""
    h = hashlib.sha256()
    for path in sorted(Path(p) for p in paths):
        h.update(path.read_bytes())
    return h.hexdigest()[:32]


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the new one, never a mix."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: Path) -> Any | None:
    """The cached object at ``path``, or None if it is missing or corrupt."""
    try:
        blob = path.read_bytes()
    except OSError:
        return None
    head = len(MAGIC) + 32
    if len(blob) < head or not blob.startswith(MAGIC):
        return None
    payload = blob[head:]
    if hashlib.sha256(payload).digest() != blob[len(MAGIC) : head]:
        return None
    try:
        return pickle.loads(payload)
    except Exception:  # a truncated or foreign pickle is a cache miss, not an error
        return None


def store(path: Path, obj: Any) -> None:
    payload = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    atomic_write_bytes(path, MAGIC + hashlib.sha256(payload).digest() + payload)


def cached(name: str, key: str, build: Callable[[], Any]) -> Any:
    """``build()``'s result, stored under ``cache_dir()/name-key.pkl`` and reused while valid."""
    path = cache_dir() / f"{name}-{key}.pkl"
    obj = load(path)
    if obj is None:
        obj = build()
        store(path, obj)
    return obj

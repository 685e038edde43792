"""On-disk cache of expensive results: private, checksummed, atomic, never executable data.

The directory is ``$TDCSYM_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/tdcsym`` (``~/.cache/tdcsym``),
created with mode 0700. Entries are JSON (``MAGIC + sha256(payload) + payload``), decoded by a
whitelisting reader (``tdcsym.serial``): a corrupt or foreign entry is a miss and is rebuilt, and no
entry can run code when read (the old pickles could). Compiled shared objects are loaded only from
folders and files that are owned by the user and not writable by group or others; anything else is
refused with ``UnsafeCacheError``. A cache directory that cannot be created or written (a read-only
home, ``/proc/x``) degrades to a private temporary cache for the process, with one warning.
"""

from __future__ import annotations

import atexit
import hashlib
import json
import os
import shutil
import stat
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import cache
from pathlib import Path
from typing import Any

__all__ = ["MAGIC", "UnsafeCacheError", "atomic_write_bytes", "build_lock", "cache_dir", "cached",
           "check_private", "clean_stale", "digest", "load", "source_hash", "store"]

MAGIC = b"TDCSYM2\n"


class UnsafeCacheError(RuntimeError):
    """A cache folder or file that someone else could have written: never loaded."""


def check_private(path: Path) -> None:
    """Raise ``UnsafeCacheError`` unless ``path`` is owned by this user and not group/other-writable."""
    st = os.stat(path)
    if hasattr(os, "getuid") and st.st_uid != os.getuid():
        raise UnsafeCacheError(f"refusing to use the cache at {path}: owned by uid {st.st_uid}, not by you "
                               f"(uid {os.getuid()}); set TDCSYM_CACHE_DIR to a directory of your own")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise UnsafeCacheError(f"refusing to use the cache at {path}: writable by group or others (mode "
                               f"{stat.S_IMODE(st.st_mode):o}); run chmod go-w on it or set TDCSYM_CACHE_DIR")


def cache_dir() -> Path:
    """The cache directory, checked private (see the module docstring)."""
    return _resolve(os.environ.get("TDCSYM_CACHE_DIR") or "")


@cache
def _resolve(env: str) -> Path:
    root = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "tdcsym"
    try:
        root.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd, probe = tempfile.mkstemp(dir=root, prefix=".probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        tmp = Path(tempfile.mkdtemp(prefix="tdcsym-cache-"))
        atexit.register(shutil.rmtree, tmp, True)
        # one line on stderr, once per process (this function is memoised)
        print(f"tdcsym: warning: the cache directory {root} is not usable ({exc.strerror or exc}); using a "
              f"private temporary cache {tmp} for this process; set TDCSYM_CACHE_DIR to a writable directory "
              "of your own to keep derivations and compiled code between runs", file=sys.stderr)
        return tmp
    check_private(root)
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


def atomic_write_bytes(path: Path, data: bytes, private: bool = True) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the new one, never a mix: mode 0600 (the
    cache's), or with ``private=False`` the mode the user's umask gives a new file (a user's result)."""
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
            if not private:
                mask = os.umask(0)
                os.umask(mask)
                os.fchmod(f.fileno(), 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load(path: Path, decode: Callable[[Any], Any]) -> Any | None:
    """``decode`` of the JSON entry at ``path``, or None if it is missing, corrupt or not ours to
    decode. Raises ``UnsafeCacheError`` for a file someone else could have written."""
    try:
        check_private(path)
        blob = path.read_bytes()
    except FileNotFoundError:
        return None
    head = len(MAGIC) + 32
    if len(blob) < head or not blob.startswith(MAGIC):
        return None
    payload = blob[head:]
    if hashlib.sha256(payload).digest() != blob[len(MAGIC):head]:
        return None
    try:
        return decode(json.loads(payload))
    except (ValueError, TypeError, KeyError):  # a truncated or foreign entry is a miss, not an error
        return None


def store(path: Path, data: Any) -> None:
    """Write JSON-able ``data`` as an entry.

    Args:
        path: the entry's file.
        data: what to store (JSON-able).
    """
    payload = json.dumps(data, separators=(",", ":")).encode()
    atomic_write_bytes(path, MAGIC + hashlib.sha256(payload).digest() + payload)


def cached(name: str, key: str, build: Callable[[], Any], encode: Callable[[Any], Any],
           decode: Callable[[Any], Any]) -> Any:
    """``build()``'s result, stored (``encode``d) under ``cache_dir()/name-key.json`` and reused while valid.

    Args:
        name: the kind of entry (the file's prefix).
        key: what identifies the value (a digest).
        build: computes the value when there is no valid entry.
        encode: value → JSON-able data.
        decode: data → value; a ValueError marks the entry invalid (it is rebuilt).
    """
    path = cache_dir() / f"{name}-{key}.json"
    obj = load(path, decode)
    if obj is None:
        obj = build()
        store(path, encode(obj))
    return obj


@contextmanager
def build_lock(path: Path, what: str) -> Iterator[None]:
    """Hold an exclusive lock on ``path`` (mode 0600) while building ``what``, so that processes needing the same
    object build it once: the others wait (saying so on stderr) and then find it built. Without ``fcntl`` (not
    POSIX) or where the lock cannot be made, no lock: concurrent builders then each build, which is safe (every
    write is atomic), only slower.

    Args:
        path: the lock file, beside what is built.
        what: its name, for the waiting message.
    """
    try:
        import fcntl

        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o600)
    except (ImportError, OSError):
        yield
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            print(f"tdcsym: waiting for another process compiling {what}", file=sys.stderr, flush=True)
            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def clean_stale(folder: Path, max_age: float = 600.0) -> int:
    """Remove ``tmp*`` build folders older than ``max_age`` seconds (left by killed builds; a live
    build takes seconds). Returns how many were removed.

    Args:
        folder: where builds run.
        max_age: seconds.
    """
    removed = 0
    now = time.time()
    for p in folder.glob("tmp*"):
        try:
            if p.is_dir() and now - p.stat().st_mtime > max_age:
                shutil.rmtree(p, ignore_errors=True)
                removed += 1
        except OSError:
            continue
    return removed

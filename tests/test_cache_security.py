"""The cache is private, never executable data, and degrades (with a warning) when unusable."""

from __future__ import annotations

import hashlib
import os
import pickle
import stat
import subprocess
import sys

import pytest

from tdcsym import cache


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    root = tmp_path / "cache"
    monkeypatch.setenv("TDCSYM_CACHE_DIR", str(root))
    cache._resolve.cache_clear()
    from tdcsym import model

    model._derive.cache_clear()
    model.derivation_digest.cache_clear()
    yield root
    cache._resolve.cache_clear()
    model._derive.cache_clear()
    model.derivation_digest.cache_clear()


class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_created_private(fresh):
    root = cache.cache_dir()
    assert root == fresh and stat.S_IMODE(root.stat().st_mode) == 0o700


def test_planted_pickle_never_runs(fresh, tmp_path):
    """An entry in the old pickle format with a valid checksum, at the very path derive() reads."""
    from tdcsym import ArmParameters, derive, model

    marker = tmp_path / "pwned"
    payload = pickle.dumps(_Payload(str(marker)))
    for symbolic in (True, False):
        path = cache.cache_dir() / f"derive-{model._cache_key(ArmParameters(), symbolic)}.json"
        path.write_bytes(cache.MAGIC + hashlib.sha256(payload).digest() + payload)
        os.chmod(path, 0o600)
        old = path.with_suffix(".pkl")
        old.write_bytes(b"TDCSYM1\n" + hashlib.sha256(payload).digest() + payload)
    arm = derive()
    assert arm.D.shape == (3, 3)
    assert not marker.exists()


def test_group_writable_directory_refused(fresh):
    fresh.mkdir(mode=0o700)
    os.chmod(fresh, 0o777)
    with pytest.raises(cache.UnsafeCacheError, match="writable by group or others"):
        cache.cache_dir()


def test_group_writable_entry_refused(fresh):
    from tdcsym.serial import decode_matrices

    path = cache.cache_dir() / "x-k.json"
    cache.store(path, {"names": [], "shapes": [], "nodes": [], "roots": []})
    assert cache.load(path, decode_matrices) == {}
    os.chmod(path, 0o666)
    with pytest.raises(cache.UnsafeCacheError, match="x-k.json"):
        cache.load(path, decode_matrices)


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0, reason="chown needs root")
def test_foreign_owner_refused(fresh):
    fresh.mkdir(mode=0o700)
    os.chown(fresh, 65534, 65534)
    with pytest.raises(cache.UnsafeCacheError, match="owned by uid 65534"):
        cache.cache_dir()


def test_planted_shared_object_refused(fresh):
    """A compiled object someone else could have written is never dlopen-ed."""
    from tdcsym.compiled import CFLAGS, compile_shared, compiler

    cc = compiler()
    if cc is None:
        pytest.skip("no C compiler")
    import casadi as ca

    x = ca.SX.sym("x")
    so = compile_shared(lambda: {"f": ca.Function("f", [x], [2 * x])}, "t", "k", cc)
    os.chmod(so, 0o666)
    with pytest.raises(cache.UnsafeCacheError):
        compile_shared(lambda: {"f": ca.Function("f", [x], [2 * x])}, "t", "k", cc)
    assert CFLAGS


def test_killed_build_folders_are_cleaned(fresh):
    folder = cache.cache_dir() / "codegen"
    folder.mkdir(mode=0o700)
    stale, live = folder / "tmpabc", folder / "tmpdef"
    stale.mkdir()
    live.mkdir()
    os.utime(stale, (0, 0))
    assert cache.clean_stale(folder) == 1
    assert not stale.exists() and live.exists()


@pytest.mark.parametrize("where", ["/proc/tdcsym-x", "/dev/null/x"])
def test_unusable_cache_degrades_with_a_warning(where, tmp_path):
    env = {**os.environ, "TDCSYM_CACHE_DIR": where}
    proc = subprocess.run([sys.executable, "-m", "tdcsym.prove", "--only", "29-30"],
                          capture_output=True, text=True, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert where in proc.stderr and "temporary cache" in proc.stderr
    assert proc.stderr.count("not usable") == 1

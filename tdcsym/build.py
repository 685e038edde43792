"""Generated C into a cached shared object: the C compiler, its flags, and ``compile_shared`` (a private cache
folder, atomic renames, a SHA-256 manifest, one build at a time per object)."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import casadi as ca

from . import cache

__all__ = ["CFLAGS", "CompileError", "compile_shared", "compiler"]

# -fno-semantic-interposition lets helpers inline; -march=native (with the CPU in the cache key) with
# -ffp-contract=off, so that no FMA changes a result: the same numbers as plain -O3, ~1.4x faster
CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-semantic-interposition", "-march=native", "-ffp-contract=off")


def compiler() -> str | None:
    """The C compiler: $CC if set, else cc/gcc/clang on PATH, else None."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def _source(functions: dict[str, ca.Function], name: str) -> str:
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for f in functions.values():
            cg.add(f)
        cg.generate(tmp + os.sep)
        return Path(tmp, f"{name}.c").read_text()


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@lru_cache(maxsize=1)
def _cpu() -> str:
    """What -march=native compiles for: the CPU model and its flags (part of every object's key)."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        import platform

        return platform.machine() + platform.processor()
    first = text.split("\n\n")[0]
    keep = [line for line in first.splitlines() if line.split(":")[0].strip() in ("model name", "flags", "Features")]
    return hashlib.sha256("\n".join(keep).encode()).hexdigest()[:16]


class CompileError(RuntimeError):
    """The C compiler failed on generated code (its last error lines in the message)."""


def compile_shared(build, name: str, key: str, cc: str, extra_c: str | Callable[[dict], str] = "", flags: tuple = (),
                   transform=None, libs: tuple = ("-lm",), announce: bool = True) -> Path:
    """The shared object ``name-key.so`` from the cache, or generated and compiled into it.

    The build goes to a private temporary folder and is renamed into place (atomic); a manifest with its SHA-256
    marks it complete and uncorrupted.

    Args:
        build: a zero-argument callable returning a dict of ``casadi.Function`` to generate.
        name: the object's name.
        key: what identifies its source (with the compiler, flags and CPU added).
        cc: the C compiler.
        extra_c: C code appended to the generated source (code that calls the functions), or a function of the
            built functions that writes it (its code is part of the caller's ``key``).
        flags: extra compiler flags.
        transform: source → source before compiling (e.g. the SIMD lanes), or None.
        libs: libraries to link.
        announce: say a cold build in one line on stderr (it can take a while).
    """
    extra = f"{extra_c.__module__}.{extra_c.__qualname__}" if callable(extra_c) else extra_c
    key = cache.digest(key, ca.__version__, CFLAGS, flags, cc, extra, _cpu(), libs,
                       None if transform is None else f"{transform.__module__}.{transform.__qualname__}")
    folder = cache.cache_dir() / "codegen"
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    cache.check_private(folder)
    so, manifest = folder / f"{name}-{key}.so", folder / f"{name}-{key}.sha256"
    if _complete(so, manifest):
        return so
    with cache.build_lock(folder / f"{name}-{key}.lock", name):
        if _complete(so, manifest):  # another process built it while this one waited
            return so
        cache.clean_stale(folder)
        if announce:
            print(f"tdcsym: compiling {name} with {Path(cc).name} (once: cached in {folder} for next time)",
                  file=sys.stderr, flush=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            c_file = Path(tmp, f"{name}.c")
            functions = build()
            code = _source(functions, name)
            c_file.write_text((code if transform is None else transform(code))
                              + (extra_c(functions) if callable(extra_c) else extra_c))
            out = Path(tmp, f"{name}.so")
            proc = subprocess.run([cc, *CFLAGS, *flags, str(c_file), "-o", str(out), *libs], capture_output=True,
                                  text=True)
            if proc.returncode != 0:
                raise CompileError(f"C compiler {cc} failed on the generated code:\n{proc.stderr[-2000:]}")
            digest = _sha256(out)
            os.replace(out, so)  # atomic: a builder without the lock still renames a complete file
            cache.atomic_write_bytes(manifest, digest.encode())
    return so


def _complete(so: Path, manifest: Path) -> bool:
    """The object is in the cache, whole: its manifest holds its SHA-256."""
    if not (so.exists() and manifest.exists()):
        return False
    # a shared object runs code when loaded: only ever one that no one else could have written
    cache.check_private(so)
    cache.check_private(manifest)
    return manifest.read_text().strip() == _sha256(so)

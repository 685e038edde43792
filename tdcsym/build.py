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

from tdcsym import derivations as _derivations

from . import cache
from .libm import own_trig

__all__ = ["CFLAGS", "CODE_HASH", "TUNING", "CompileError", "compile_flags", "compile_shared", "compiler"]

# -fno-semantic-interposition lets helpers inline; -march=native (with the CPU in the cache key) with
# -ffp-contract=off, so that no FMA changes a result: the same numbers as plain -O3, ~1.4x faster
CFLAGS = ("-O3", "-fPIC", "-shared", "-fno-semantic-interposition", "-march=native", "-ffp-contract=off")
# gcc's priority-colouring register allocator: a plant's long straight-line code spills less than with the
# default Chaitin-Briggs colouring (Panda plant 414 -> 386 ns per call, its run 0.95x; register allocation only,
# so the same numbers bit for bit). Used where the compiler takes it (not clang).
TUNING = ("-fira-algorithm=priority",)


CODE_HASH = cache.source_hash(*Path(__file__).parent.rglob("*.py"), *Path(_derivations.__file__).parent.glob("*.py"))
"""A hash of the generators' code (every module of the package, and the derivations the laws are evaluated from):
part of every generated object's key, so that an edited term, law or loop never meets a stale object."""


def compiler() -> str | None:
    """The C compiler: $CC if set, else cc/gcc/clang on PATH, else None."""
    return _compiler(os.environ.get("CC"), os.environ.get("PATH"))


@lru_cache(maxsize=8)
def _compiler(cc: str | None, path: str | None) -> str | None:
    # per ($CC, $PATH): every run asks (numeric's key), and a PATH search is ~0.25 ms
    for cand in (cc, "cc", "gcc", "clang"):
        if cand and shutil.which(cand, path=path):
            return shutil.which(cand, path=path)
    return None


def compile_flags(cc: str) -> tuple[str, ...]:
    """The flags the generated code is compiled with by ``cc``: ``CFLAGS``, and ``TUNING`` where ``cc`` takes it
    (asked once per compiler and process, and only for a build: an object's key holds ``TUNING`` and ``cc``)."""
    return CFLAGS + _takes_tuning(cc)


@lru_cache(maxsize=8)
def _takes_tuning(cc: str) -> tuple[str, ...]:
    proc = subprocess.run([cc, *TUNING, "-x", "c", "-c", "-o", os.devnull, "-"], input="", capture_output=True,
                          text=True)
    return TUNING if proc.returncode == 0 and not proc.stderr.strip() else ()


def _source(functions: dict[str, ca.Function], name: str) -> str:
    """CasADi's C of ``functions``, calling the sin and cos of ``tdcsym.libm`` (within one ulp; not libm's)."""
    with tempfile.TemporaryDirectory() as tmp:
        cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
        for f in functions.values():
            cg.add(f)
        cg.generate(tmp + os.sep)
        return own_trig(Path(tmp, f"{name}.c").read_text())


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
    key = cache.digest(key, ca.__version__, CFLAGS, TUNING, flags, cc, extra, _cpu(), libs,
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
            print(f"tdcsym: compiling {name} ({key[:8]}: one of its variants) with {Path(cc).name} (once: cached in "
                  f"{folder} for next time)",
                  file=sys.stderr, flush=True)
        with tempfile.TemporaryDirectory(dir=folder) as tmp:
            functions = build()
            extra_code = extra_c(functions) if callable(extra_c) else extra_c
            groups = _groups(functions, _jobs()) if transform is None else [functions]
            if len(groups) == 1:
                code = _source(functions, name)
                sources = [(code if transform is None else transform(code)) + extra_code]
            else:  # one translation unit per group, compiled side by side, then linked
                sources = [_source(group, f"{name}_{i}") for i, group in enumerate(groups)]
                if extra_code:
                    sources.append(_PRELUDE + "".join(_PROTOTYPE.format(f=k) for k in functions) + extra_code)
            out = Path(tmp, f"{name}.so")
            _compile(cc, sources, Path(tmp), name, flags, libs, out)
            digest = _sha256(out)
            os.replace(out, so)  # atomic: a builder without the lock still renames a complete file
            cache.atomic_write_bytes(manifest, digest.encode())
    return so


SPLIT_AT = 4000
"""Operations (CasADi instructions) from which an object's functions are compiled in parallel translation units:
below it a second compiler process costs more than it saves."""

_PRELUDE = """#include <math.h>
#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int long long int
#endif
#ifndef CASADI_SYMBOL_EXPORT
#define CASADI_SYMBOL_EXPORT
#endif
"""
_PROTOTYPE = ("int {f}(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, int mem);\n"
              "int {f}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw, casadi_int* sz_w);\n")


def _jobs() -> int:
    """The compiler processes to run at once: the cores this process may use (at most 4)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        cores = os.cpu_count() or 1
    return max(1, min(4, cores))


def _weights(f: ca.Function) -> dict[str, int]:
    """The instructions ``f`` brings into a translation unit, by function: its own and those of each function it
    calls (an MX composition, an SX call node) — generated once per unit."""
    return {f.name(): f.n_instructions()} | {g.name(): g.n_instructions() for g in f.find_functions()}


def _groups(functions: dict[str, ca.Function], jobs: int) -> list[dict[str, ca.Function]]:
    """``functions`` in at most ``jobs`` groups of about equal size, each largest function first into the group
    that keeps the largest load smallest (of equals, the one it adds least to: a unit holds a called function once,
    so a composition goes where its callees are): gcc's time grows faster than a function's size, so the largest
    unit decides the wall time."""
    weights = {k: _weights(f) for k, f in functions.items()}
    total = sum(dict(kv for w in weights.values() for kv in w.items()).values())
    if jobs < 2 or len(functions) < 2 or total < SPLIT_AT:
        return [functions]
    groups: list[dict[str, ca.Function]] = [{} for _ in range(min(jobs, len(functions)))]
    held: list[set[str]] = [set() for _ in groups]
    load = [0] * len(groups)
    for k in sorted(functions, key=lambda k: -sum(weights[k].values())):
        adds = [sum(v for name, v in weights[k].items() if name not in h) for h in held]
        # the unit that leaves the largest load smallest; of equals, the one it adds least to (no second copy)
        i = min(range(len(groups)), key=lambda i: (max(load[i] + adds[i], *load), adds[i]))
        groups[i][k] = functions[k]
        load[i] += adds[i]
        held[i] |= weights[k].keys()
    return [g for g in groups if g]


def _compile(cc: str, sources: list[str], tmp: Path, name: str, flags: tuple, libs: tuple, out: Path) -> None:
    """``sources`` into the shared object ``out``: one compiler call for one source; for several, each compiled
    to an object file at the same time, then linked."""

    def failed(stderr: str) -> CompileError:
        return CompileError(f"C compiler {cc} failed on the generated code:\n{stderr[-2000:]}")

    files = [tmp / f"{name}_{i}.c" for i in range(len(sources))]
    cflags = compile_flags(cc)
    for f, code in zip(files, sources):
        f.write_text(code)
    if len(files) == 1:
        proc = subprocess.run([cc, *cflags, *flags, str(files[0]), "-o", str(out), *libs], capture_output=True,
                              text=True)
        if proc.returncode != 0:
            raise failed(proc.stderr)
        return
    procs = [subprocess.Popen([cc, *cflags, *flags, "-c", str(f), "-o", str(f.with_suffix(".o"))],
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True) for f in files]
    errors = [p.communicate()[1] for p in procs]  # every process waited for (and its stderr read: no blocking)
    if any(p.returncode != 0 for p in procs):
        raise failed(next(e for p, e in zip(procs, errors) if p.returncode != 0))
    proc = subprocess.run([cc, *cflags, *flags, *(str(f.with_suffix(".o")) for f in files), "-o", str(out), *libs],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        raise failed(proc.stderr)


def _complete(so: Path, manifest: Path) -> bool:
    """The object is in the cache, whole: its manifest holds its SHA-256."""
    if not (so.exists() and manifest.exists()):
        return False
    # a shared object runs code when loaded: only ever one that no one else could have written
    cache.check_private(so)
    cache.check_private(manifest)
    return manifest.read_text().strip() == _sha256(so)

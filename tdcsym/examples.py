"""``python -m tdcsym.examples --out DIR``: copy the examples shipped with the package — the derivations from the
literature (``prove --derivation``), the example sweep spec (``sweep``) and the notebooks — into ``DIR``, so that an
installed wheel has them without the source tree (``--list`` names them)."""

from __future__ import annotations

import sys
from importlib import resources
from importlib.abc import Traversable
from pathlib import Path

from .cli import Parser, UsageError, guard, prog

# (package holding the files as package data, the folder they go to under --out, the files)
SHIPPED = (("tdcsym.example_files", "", ("sweep_spec.toml",)),
           ("tdcsym.example_files", "derivations", ("derivations/README.md", "derivations/joint_space_tdc.py",
                                                    "derivations/operational_space.py")),
           ("tdcsym.example_notebooks", "notebooks", ()))  # () : every .ipynb and the README


def shipped() -> list[tuple[str, Traversable]]:
    """Every shipped example as (its path under ``--out``, the file): from the installed package data, or from the
    source tree's ``examples/`` and ``notebooks/`` in a checkout (an editable install)."""
    root = Path(__file__).resolve().parents[1]
    tree = {"tdcsym.example_files": root / "examples", "tdcsym.example_notebooks": root / "notebooks"}
    out = []
    for package, folder, names in SHIPPED:
        try:
            base: Traversable = resources.files(package)
        except ModuleNotFoundError:  # a checkout: the folders themselves
            base = tree[package]
        if not names:
            names = tuple(sorted(p.name for p in base.iterdir() if p.name.endswith(".ipynb") or p.name == "README.md"))
        for name in names:
            out.append((str(Path(folder) / Path(name).name) if folder else name, base.joinpath(name)))
    return out


def copy(out: Path) -> list[Path]:
    """Copy every shipped example into ``out`` (created if missing); an existing file is left as it is.

    Args:
        out: the folder.

    Returns:
        The files written.

    Raises:
        FileNotFoundError: a shipped example is missing (a broken install).
    """
    written = []
    for rel, src in shipped():
        dest = out / rel
        if dest.exists():
            continue
        dest.parent.mkdir(parents=True, exist_ok=True)
        dest.write_bytes(src.read_bytes())
        written.append(dest)
    return written


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 copied, 2 a bad option).

    Args:
        argv: the arguments (default ``sys.argv[1:]``).
    """
    name = prog("tdcsym.examples")
    ap = Parser(prog=name, description=__doc__.splitlines()[0].split(": ", 1)[1],
                epilog="Then: python -m tdcsym.prove --derivation DIR/derivations/joint_space_tdc.py; python -m "
                       "tdcsym.sweep DIR/sweep_spec.toml --out DIR/map; jupyter lab DIR/notebooks. Exit codes: 0 "
                       "done; 2 a bad option.")
    ap.add_argument("--out", type=Path, help="the folder to copy them into (created if missing; files already "
                                             "there are kept)")
    ap.add_argument("--list", action="store_true", help="list the shipped examples and exit")
    a = ap.parse_args(argv)

    def work() -> int:
        if a.list:
            for rel, _ in shipped():
                print(rel)
            return 0
        if a.out is None:
            raise UsageError("--out DIR is required (or --list)")
        if a.out.exists() and not a.out.is_dir():
            raise UsageError(f"--out {str(a.out)!r} is a file, not a folder")
        written = copy(a.out)
        print(f"{len(written)} examples written to {a.out} ({len(shipped()) - len(written)} already there)")
        return 0

    return guard(name, work)


if __name__ == "__main__":
    sys.exit(main())

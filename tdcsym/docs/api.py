"""The API reference pages: one page per public module, found by walking the package (a new module gets a page
without anyone listing it), rendered by mkdocstrings from the docstrings.

A package's page shows its docstring and links each name of its ``__all__`` to the page of the module that
defines it (a broken link fails the strict build). Private modules (``_name``), ``__main__`` modules and the
``python -m tdcsym.simulate`` shim (``tdcsym.simulate`` is the function ``simulate``) have no page.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
from pathlib import Path

__all__ = ["ROOTS", "api_pages", "public_modules"]

#: the packages whose modules are documented (``derivations/`` and ``paper_checks/`` install inside ``tdcsym``)
ROOTS = ("tdcsym", "tdcsym.derivations", "tdcsym.paper_checks")
_SKIP = {"tdcsym.simulate"}


def _public(name: str) -> bool:
    return name not in _SKIP and not any(part.startswith("_") for part in name.split("."))


def public_modules() -> list[str]:
    """Every public module of ``ROOTS``, sorted (packages before their modules).

    Returns:
        Dotted module names, e.g. ``"tdcsym.simulator.config"``.
    """
    names = set()
    for root in ROOTS:
        package = importlib.import_module(root)
        names.add(root)
        for info in pkgutil.walk_packages(package.__path__, prefix=f"{root}."):
            names.add(info.name)
    return sorted(n for n in names if _public(n))


def _summary(module) -> str:
    doc = inspect.getdoc(module) or ""
    return doc.split("\n\n")[0].replace("\n", " ").replace("|", "\\|")


def _canonical(obj) -> str | None:
    """Where ``obj`` is documented: its defining module and qualified name, if that module has a page."""
    if inspect.ismodule(obj):
        return obj.__name__ if _public(obj.__name__) else None
    module, qualname = getattr(obj, "__module__", None), getattr(obj, "__qualname__", None)
    if not (inspect.isclass(obj) or inspect.isfunction(obj)) or not module or not qualname or "<" in qualname:
        return None
    return f"{module}.{qualname}" if _public(module) and not qualname.startswith("_") else None


def _package_page(name: str, module) -> str:
    lines = [f"::: {name}", "    options:", "      members: false", "", "## Public names", "",
             "| name | documented at |", "|---|---|"]
    for item in getattr(module, "__all__", []):
        target = _canonical(getattr(module, item))
        where = f"[`{target}`][{target}]" if target else "a value of this package (see its docstring)"
        lines.append(f"| `{item}` | {where} |")
    return "\n".join(lines) + "\n"


def api_pages(out_dir: Path) -> list[tuple[str, str]]:
    """Write the API pages into ``out_dir`` (``index.md`` and one ``MODULE.md`` per public module).

    Args:
        out_dir: the folder of the pages (created if missing).

    Returns:
        The navigation: (module name, page path relative to ``out_dir``), in order.
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    nav, rows = [], []
    for name in public_modules():
        module = importlib.import_module(name)
        is_package = hasattr(module, "__path__")
        page = _package_page(name, module) if is_package else f"::: {name}\n"
        (out_dir / f"{name}.md").write_text(page, encoding="utf-8")
        nav.append((name, f"{name}.md"))
        rows.append(f"| [`{name}`]({name}.md) | {_summary(module)} |")
    index = ["# API reference", "",
             "Every public module, generated from the docstrings. Equation numbers refer to the paper (Jung & Lee); "
             "the layers follow the data flow: robot model → symbolic terms → proofs → code generation → "
             "simulation → sweeps → paper checks.", "", "| module | what it is |", "|---|---|", *rows, ""]
    (out_dir / "index.md").write_text("\n".join(index), encoding="utf-8")
    return nav

"""The documentation site: ``python -m tdcsym.docs --out DIR`` builds it (guide, CLI and API reference, the paper's
equations, every notebook executed), strictly: a broken reference, a missing page or a failing notebook fails it.

Modules: ``notebooks`` (execute, convert) · ``cli_reference`` (from the parsers) · ``equations`` (from a derivation)
· ``api`` (one page per public module) · ``build`` (the scratch copy, mkdocs) · ``__main__`` (the command line).
"""

from .build import BuildError, build

__all__ = ["BuildError", "build"]

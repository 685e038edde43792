"""What every command line shares: one-line errors (exit 2) and output paths validated before the work.

A user error is one line on stderr, ``PROG: error: …``, naming the value, exit code 2, raised before any work
starts; never a traceback. ``Parser`` makes argparse's own errors one line too and shows every option's default in
``--help``; ``check_file`` and ``check_dir`` validate output paths; ``guard`` turns the errors a user can cause
while the work runs (an unsafe cache, a singular configuration) into one line, and Ctrl-C (exit 130) and SIGTERM
(exit 143, raised as ``Terminated`` so that the same cleanup runs) into one line too.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from collections.abc import Callable
from pathlib import Path

__all__ = ["Parser", "Terminated", "UsageError", "check_dir", "check_file", "command", "guard", "prog"]

PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg", ".eps", ".ps", ".tif", ".tiff", ".webp")


def prog(module: str) -> str:
    """The command's name as the user typed it: ``tdcsym-simulate`` (a console script) or ``python -m MODULE``.

    Args:
        module: the module run by ``python -m``.
    """
    name = os.path.basename(sys.argv[0]) if sys.argv and sys.argv[0] else ""
    return name if name.startswith("tdcsym-") else f"python -m {module}"


class UsageError(ValueError):
    """A bad value given by the user: printed as one line, exit code 2."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread: the cleanup of Ctrl-C runs (workers stopped, what is saved said)."""


class _Help(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults shown (not for flags, nor where there is none or the help already says it), descriptions and
    epilogs kept as written."""

    def _get_help_string(self, action):
        text = action.help or ""
        if action.nargs == 0 or action.default is None or "default" in text:
            return text
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and every default in ``--help``."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", _Help)
        super().__init__(*args, **kwargs)

    def error(self, message: str):  # noqa: D401 - argparse's hook
        """Print ``PROG: error: MESSAGE`` on stderr and exit with code 2 (argparse's own errors, one line).

        Args:
            message: argparse's message.
        """
        self.exit(2, f"{self.prog}: error: {message}\n")


def command(module: str, description: str, epilog: str) -> Parser:
    """The parser of ``python -m MODULE``, named as the user typed it (``prog``), every default in ``--help``.

    Args:
        module: the module run by ``python -m``.
        description: what the command does.
        epilog: its exit codes.
    """
    return Parser(prog=prog(module), description=description, epilog=epilog)


def check_file(path: str, option: str, suffixes: tuple[str, ...] | None = None) -> Path:
    """An output file path that can be written: its folder exists and is writable, it is not a
    directory, and (if ``suffixes``) it has one of them.

    Args:
        path: the path the user gave.
        option: the option's name, for the error line.
        suffixes: the allowed suffixes, or None.
    """
    p = Path(path)
    if p.is_dir():
        raise UsageError(f"{option} {path!r} is a directory, not a file")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise UsageError(f"{option} {path!r}: the folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise UsageError(f"{option} {path!r}: not writable")
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise UsageError(f"{option} {path!r}: unknown file type {p.suffix or '(none)'!r}; use one of "
                         f"{', '.join(suffixes)}")
    return p


def check_dir(path: str, option: str) -> Path:
    """An output folder: created if missing (its parent must exist), writable, not a file.

    Args:
        path: the folder the user gave.
        option: the option's name, for the error line.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise UsageError(f"{option} {path!r} is a file, not a folder")
    if not p.exists():
        if not (p.parent if str(p.parent) else Path(".")).is_dir():
            raise UsageError(f"{option} {path!r}: the parent folder {str(p.parent)!r} does not exist")
        try:
            p.mkdir()
        except OSError as exc:
            raise UsageError(f"{option} {path!r}: cannot create it ({exc.strerror})") from None
    if not os.access(p, os.W_OK):
        raise UsageError(f"{option} {path!r}: not writable")
    return p


def guard(prog: str, main: Callable[[], int]) -> int:
    """Run ``main``; a user's error becomes one line on stderr (exit 2), Ctrl-C exit 130, SIGTERM exit 143.

    Args:
        prog: the command's name, the error line's start.
        main: the command's work; returns the exit code.
    """
    from .cache import UnsafeCacheError
    from .errors import SingularConfigurationError

    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, _terminate)
    try:
        return main()
    except (UsageError, UnsafeCacheError, SingularConfigurationError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print(f"{prog}: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130


def _terminate(signum, frame):
    raise Terminated()

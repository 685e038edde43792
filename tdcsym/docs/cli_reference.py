"""The CLI reference page, generated from the commands' own argparse parsers (never copied from ``--help``)."""

from __future__ import annotations

import argparse
import importlib
from importlib.metadata import entry_points

__all__ = ["COMMANDS", "cli_reference", "console_script"]

#: (the module run by ``python -m``, the module whose ``build_parser()`` and ``main()`` it runs)
COMMANDS = (
    ("tdcsym.prove", "tdcsym.prove.cli"),
    ("tdcsym.simulate", "tdcsym.simulator.cli"),
    ("tdcsym.stability", "tdcsym.stability"),
    ("tdcsym.sweep", "tdcsym.sweep.cli"),
    ("tdcsym.codegen", "tdcsym.codegen"),
    ("tdcsym.paper_checks", "tdcsym.paper_checks.report"),
    ("tdcsym.docs", "tdcsym.docs.__main__"),
)


def console_script(implementation: str) -> str:
    """The installed console script that runs ``implementation.main`` (read from the package's entry points).

    Raises:
        LookupError: no console script runs it (``[project.scripts]`` in ``pyproject.toml`` lacks it).
    """
    for ep in entry_points(group="console_scripts"):
        if ep.value == f"{implementation}:main":
            return ep.name
    raise LookupError(f"no console script runs {implementation}:main (see [project.scripts] in pyproject.toml)")


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ").strip()


def _default(action: argparse.Action) -> str:
    if action.nargs == 0 or action.default in (None, argparse.SUPPRESS) or action.required:
        return ""
    value = action.default
    if isinstance(value, list | tuple):
        value = " ".join(map(str, value))
    return f"`{value}`" if str(value) != "" else "`''`"


def _flags(action: argparse.Action, formatter: argparse.HelpFormatter) -> tuple[str, str]:
    value = "" if action.nargs == 0 else formatter._format_args(action, formatter._get_default_metavar_for_optional(
        action) if action.option_strings else formatter._get_default_metavar_for_positional(action))
    if action.choices is not None and action.nargs != 0:
        value = " \\| ".join(f"`{c}`" for c in action.choices)
    elif value:
        value = f"`{value}`"
    names = ", ".join(f"`{o}`" for o in action.option_strings) or f"`{action.dest}`"
    return names, value


def _section(module: str, script: str, parser: argparse.ArgumentParser) -> list[str]:
    parser.prog = f"python -m {module}"  # not the name of whichever command builds the page
    plain = argparse.HelpFormatter(parser.prog)
    lines = [f"## `python -m {module}`", "", f"Also installed as the console script `{script}`.", "",
             parser.description or "", "", "```text", parser.format_usage().strip(), "```", ""]
    for group in parser._action_groups:
        actions = [a for a in group._group_actions if not isinstance(a, argparse._HelpAction)]
        if not actions:
            continue
        lines += [f"**{group.title}**", "", "| option | value | default | meaning |", "|---|---|---|---|"]
        for action in actions:
            names, value = _flags(action, plain)
            help_text = plain._expand_help(action) if action.help else ""
            lines.append(f"| {names} | {value} | {_default(action)} | {_cell(help_text)} |")
        lines.append("")
    if parser.epilog:
        lines += [parser.epilog, ""]
    return lines


def cli_reference() -> str:
    """The Markdown of the CLI reference: every command of ``COMMANDS``, every option with its value, default and
    help, read from the parser the command itself runs.

    Returns:
        The page's Markdown.
    """
    lines = ["# Command-line reference", "",
             "Generated from each command's own parser at build time. Every command validates its options before "
             "any work starts: a bad value is one line on stderr naming it, exit code 2.", ""]
    for module, implementation in COMMANDS:
        parser = importlib.import_module(implementation).build_parser()
        lines += _section(module, console_script(implementation), parser)
    return "\n".join(lines)

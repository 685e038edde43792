"""A Markdown extension for the site (``mkdocs.yml``: ``tdcsym.docs.mathstar``): the paper's starred names written in
plain text — D*, H*, α*, D̄*⁻¹ — stay stars, not emphasis.

Markdown reads ``I − D*⁻¹D̄*`` as ``I − D<em>⁻¹D̄</em>``. A star right after a one-letter name (a letter and its
combining accents, not inside a longer word) is escaped before the inline patterns run, outside code spans and
``$…$`` math; fenced code is already set aside (this runs after the snippets and the fences). Emphasis around
words (``*a title*``) and ``**bold**`` are untouched, so the README reads the same on a forge and on the site.
"""

from __future__ import annotations

import re

from markdown import Extension
from markdown.preprocessors import Preprocessor

# a one-letter name (Latin or Greek, with combining accents such as the bar of D̄) right before a star
STAR = re.compile(r"(?<![A-Za-zα-ωΑ-Ω\u0300-\u036f\\])([A-Za-zα-ωΑ-Ω][\u0300-\u036f]*)\*(?!\*)")
# what is left as it is: code spans and inline math
KEEP = re.compile(r"(`+[^`]*?`+|\$[^$\n]+\$)")


def escape_stars(line: str) -> str:
    """``line`` with each starred one-letter name's star escaped, code spans and ``$…$`` math left alone.

    Args:
        line: one line of Markdown.
    """
    parts = KEEP.split(line)
    return "".join(p if i % 2 else STAR.sub(r"\1\\*", p) for i, p in enumerate(parts))


class _Stars(Preprocessor):
    def run(self, lines: list[str]) -> list[str]:
        return [escape_stars(line) for line in lines]


class MathStarExtension(Extension):
    """Registers the preprocessor after pymdownx.snippets (32) and the fences (25)."""

    def extendMarkdown(self, md) -> None:  # noqa: N802 - Markdown's name
        """Register the preprocessor with ``md``.

        Args:
            md: the Markdown instance.
        """
        md.preprocessors.register(_Stars(md), "tdcsym_math_stars", 19)


def makeExtension(**kwargs) -> MathStarExtension:  # noqa: N802 - the name Markdown imports
    """The extension, as Markdown loads it by module name."""
    return MathStarExtension(**kwargs)

"""Markdown to HTML for the documentation pages shown in the report (markdown-it-py).

CommonMark with pipe tables. Raw HTML in a page is escaped (``html=False``), so a page
cannot inject markup into the report, and markdown-it's link validation drops
``javascript:``-style links. Every heading gets an ``id`` (a slug of its text, made unique
within the page), so that links can point at it.
"""

from __future__ import annotations

import re
import unicodedata

from markdown_it import MarkdownIt

__all__ = ["markdown_to_html", "slugify"]


def slugify(text: str) -> str:
    """A heading's text as an HTML id: lower case ASCII words joined by ``-``.

    >>> slugify("Errata of the paper (what we use instead)")
    'errata-of-the-paper-what-we-use-instead'

    Parameters
    ----------
    text : str
        A heading.

    Returns
    -------
    str
        ``section`` when nothing is left.
    """
    s = unicodedata.normalize("NFKD", text).encode("ascii", "ignore").decode("ascii")
    s = re.sub(r"[^\w\s-]", "", s.lower())
    return re.sub(r"[\s_-]+", "-", s).strip("-") or "section"


def _parser(heading_offset: int, prefix: str) -> MarkdownIt:
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    seen: dict[str, int] = {}

    def heading_open(renderer, tokens, idx, options, env):
        tok = tokens[idx]
        level = min(6, int(tok.tag[1]) + heading_offset)
        tok.tag = f"h{level}"
        tokens[idx + 2].tag = tok.tag  # the matching heading_close
        slug = prefix + slugify(tokens[idx + 1].content)
        n = seen.get(slug, 0)
        seen[slug] = n + 1
        tok.attrSet("id", slug if n == 0 else f"{slug}-{n}")
        return renderer.renderToken(tokens, idx, options, env)

    md.add_render_rule("heading_open", heading_open)
    return md


def markdown_to_html(text: str, *, heading_offset: int = 0, id_prefix: str = "") -> str:
    """Convert Markdown ``text`` to an HTML fragment.

    Parameters
    ----------
    text : str
    heading_offset : int
        Added to every heading level (a page's ``#`` becomes ``<h3>`` with offset 2); the
        level is capped at 6.
    id_prefix : str
        Put before every heading id (keeps the ids of an embedded page apart from the
        host page's).

    Returns
    -------
    str
    """
    return _parser(int(heading_offset), id_prefix).render(text)

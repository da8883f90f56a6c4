"""A small Markdown-to-HTML converter for the documentation pages shown in the report.

It covers what the project's docs use: ATX headings, paragraphs, bullet and numbered lists,
fenced code blocks, pipe tables, inline code, bold, italics and links. Everything is escaped
first, so a page cannot inject markup into the report.
"""

from __future__ import annotations

import re
from html import escape

__all__ = ["markdown_to_html"]

_CODE = re.compile(r"`([^`]+)`")
_BOLD = re.compile(r"\*\*(.+?)\*\*")
_ITALIC = re.compile(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])")
_LINK = re.compile(r"\[([^\]]+)\]\(([^)\s]+)\)")
_OL = re.compile(r"^\s*\d+[.)]\s+")
_UL = re.compile(r"^\s*[-*+]\s+")


def _inline(text: str) -> str:
    parts = _CODE.split(text)
    out = []
    for i, part in enumerate(parts):
        if i % 2:
            out.append(f"<code>{escape(part)}</code>")
            continue
        s = escape(part, quote=False)
        s = _BOLD.sub(r"<strong>\1</strong>", s)
        s = _ITALIC.sub(r"<em>\1</em>", s)
        s = _LINK.sub(
            lambda m: (
                f'<a href="{escape(m.group(2))}">{m.group(1)}</a>'
                if not m.group(2).lower().startswith("javascript:")
                else m.group(1)
            ),
            s,
        )
        out.append(s)
    return "".join(out)


def _table(lines: list[str]) -> str:
    def cells(line):
        return [c.strip() for c in line.strip().strip("|").split("|")]

    head = cells(lines[0])
    body = [cells(x) for x in lines[2:]]
    h = "".join(f"<th>{_inline(c)}</th>" for c in head)
    rows = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in body)
    return f"<table><thead><tr>{h}</tr></thead><tbody>{rows}</tbody></table>"


def markdown_to_html(text: str, *, heading_offset: int = 0) -> str:
    """Convert Markdown ``text`` to an HTML fragment.

    Parameters
    ----------
    text : str
    heading_offset : int
        Added to every heading level (a page's ``#`` becomes ``<h3>`` with offset 2).
    """
    lines = text.splitlines()
    out: list[str] = []
    para: list[str] = []
    i = 0

    def flush():
        if para:
            out.append("<p>" + _inline(" ".join(s.strip() for s in para)) + "</p>")
            para.clear()

    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("```"):
            flush()
            j = i + 1
            while j < len(lines) and not lines[j].strip().startswith("```"):
                j += 1
            out.append("<pre><code>" + escape("\n".join(lines[i + 1 : j])) + "</code></pre>")
            i = j + 1
            continue
        m = re.match(r"^(#{1,6})\s+(.*)$", stripped)
        if m:
            flush()
            level = min(6, len(m.group(1)) + heading_offset)
            out.append(f"<h{level}>{_inline(m.group(2).strip())}</h{level}>")
            i += 1
            continue
        if (
            stripped.startswith("|")
            and i + 1 < len(lines)
            and re.match(r"^\s*\|?\s*:?-{2,}", lines[i + 1])
        ):
            flush()
            j = i
            while j < len(lines) and lines[j].strip().startswith("|"):
                j += 1
            out.append(_table(lines[i:j]))
            i = j
            continue
        if _UL.match(line) or _OL.match(line):
            flush()
            ordered = bool(_OL.match(line))
            pat = _OL if ordered else _UL
            items: list[str] = []
            while i < len(lines) and lines[i].strip():
                if pat.match(lines[i]):
                    items.append(pat.sub("", lines[i], count=1).strip())
                elif items:  # a continuation line of the item
                    items[-1] += " " + lines[i].strip()
                else:
                    break
                i += 1
            tag = "ol" if ordered else "ul"
            out.append(f"<{tag}>" + "".join(f"<li>{_inline(x)}</li>" for x in items) + f"</{tag}>")
            continue
        if not stripped:
            flush()
        else:
            para.append(stripped)
        i += 1
    flush()
    return "\n".join(out)

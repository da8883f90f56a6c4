"""The report page: one HTML file beside its figure files, readable without a server."""

from __future__ import annotations

from html import escape
from pathlib import Path

from .markdown import markdown_to_html
from .paper import CONVENTIONS, ERRATA, PAPER
from .runner import StageResult

__all__ = ["report_html", "conventions_page"]

_CSS = """
body { font: 15px/1.5 system-ui, sans-serif; max-width: 1100px; margin: 2em auto;
       padding: 0 1em; color: #222; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ccc; padding-bottom: .2em;
       margin-top: 2em; }
table { border-collapse: collapse; margin: .8em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
.ok { color: #1a7f37; font-weight: bold; } .failed { color: #c62828; font-weight: bold; }
.yes { color: #1a7f37; } .no { color: #c62828; } .na { color: #777; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #555; }
pre { background: #f6f6f6; padding: .6em; overflow-x: auto; font-size: .85em; }
.error { background: #fdecea; border-left: 4px solid #c62828; padding: .5em 1em; }
"""


def conventions_page() -> tuple[str, str] | None:
    """The project's conventions page (``docs/conventions.md`` of a source checkout), as
    (path, text), or None where the package is installed without its docs."""
    root = Path(__file__).resolve().parents[3]
    page = root / "docs" / "conventions.md"
    if page.is_file():
        return str(page), page.read_text(encoding="utf-8")
    return None


def _drop_title(text: str) -> str:
    """The page without its leading ``# Title`` line (the report's section has the title)."""
    lines = text.splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    return "\n".join(lines)


def _fmt(v) -> str:
    if v is None:
        return "\u2013"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _agree(a) -> str:
    if a is None:
        return '<span class="na">\u2013</span>'
    return (
        '<span class="yes">\u2713 agrees</span>' if a else '<span class="no">\u2717 differs</span>'
    )


def _table(title, header, rows) -> str:
    h = "".join(f"<th>{escape(str(c))}</th>" for c in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{escape(str(c))}</td>" for c in r) + "</tr>" for r in rows
    )
    cap = f"<caption style='text-align:left;font-weight:bold'>{escape(title)}</caption>"
    return f"<table>{cap}<thead><tr>{h}</tr></thead><tbody>{body}</tbody></table>"


def _stage(res: StageResult) -> str:
    o = res.output
    parts = [
        f'<section id="stage-{escape(res.name)}">',
        f'<h2>{escape(res.title)} <span class="{res.status}">[{res.status}]</span></h2>',
        f"<p>Stage <code>{escape(res.name)}</code>, {res.seconds:.1f} s.</p>",
    ]
    if res.status != "ok":
        parts.append(f'<div class="error"><p><strong>Error:</strong> {escape(res.error or "")}</p>')
        if res.traceback:
            parts.append(
                f"<details><summary>traceback</summary><pre>{escape(res.traceback)}</pre></details>"
            )
        parts.append("</div>")
    for n in o.notes:
        parts.append(f"<p>{escape(n)}</p>")
    for t in o.tables:
        parts.append(_table(*t))
    for path, caption in o.figures:
        parts.append(
            f'<figure><img src="{escape(path)}" alt="{escape(caption)}">'
            f"<figcaption>{escape(caption)} (<code>{escape(path)}</code>)</figcaption></figure>"
        )
    for path, label in o.links:
        parts.append(f'<p><a href="{escape(path)}">{escape(label)}</a></p>')
    parts.append("</section>")
    return "\n".join(parts)


def report_html(results: list[StageResult], meta: dict) -> str:
    """The whole report page.

    Parameters
    ----------
    results : list of StageResult
    meta : dict
        ``version``, ``created``, ``mode``, ``duration_s``, ``status``.
    """
    status = meta["status"]
    comps = [(r, c) for r in results for c in r.output.comparisons]
    rows = "".join(
        f"<tr><td>{escape(c.quantity)}</td><td>{escape(_fmt(c.ours))} {escape(c.unit)}</td>"
        f"<td>{escape(_fmt(c.paper))} {escape(c.unit)}</td><td>{_agree(c.agrees)}</td>"
        f"<td>{escape(c.note)}</td></tr>"
        for _, c in comps
    )
    stage_rows = "".join(
        f'<tr><td><a href="#stage-{escape(r.name)}">{escape(r.title)}</a></td>'
        f'<td class="{r.status}">{r.status}</td><td>{r.seconds:.1f} s</td>'
        f"<td>{escape(r.error or '')}</td></tr>"
        for r in results
    )
    conv = conventions_page()
    if conv is not None:
        conv_html = (
            f"<p>From <code>docs/conventions.md</code>:</p>"
            f"<div class='conventions'>{markdown_to_html(_drop_title(conv[1]), heading_offset=1)}"
            "</div>"
        )
    else:
        conv_html = "<ul>" + "".join(f"<li>{escape(c)}</li>" for c in CONVENTIONS) + "</ul>"
    failed = [r.title for r in results if r.status != "ok"]
    banner = (
        '<p class="ok">Every stage completed.</p>'
        if not failed
        else f'<p class="failed">{len(failed)} stage(s) failed: {escape(", ".join(failed))}. '
        "Their sections below give the error; no number is shown for them.</p>"
    )
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>cablekit: reproduction of the CDSMG study</title>
<style>{_CSS}</style></head>
<body>
<h1>Reproduction of the CDSMG study</h1>
<p>{escape(PAPER)}. Computed by cablekit {escape(meta["version"])} on {escape(meta["created"])},
{escape(meta["mode"])} mode, in {meta["duration_s"]:.1f} s. Overall status:
<span class="{status}">{status}</span>.</p>
{banner}
<h2>Our numbers beside the paper's</h2>
<table><thead><tr><th>quantity</th><th>cablekit</th><th>paper</th><th></th><th>note</th>
</tr></thead><tbody>{rows}</tbody></table>
<h2>Stages</h2>
<table><thead><tr><th>stage</th><th>status</th><th>time</th><th>error</th></tr></thead>
<tbody>{stage_rows}</tbody></table>
<p>Every headline number is also in <a href="results.json">results.json</a>.</p>
{"".join(_stage(r) for r in results)}
<section id="errata"><h2>Errata of the paper applied here</h2>
<ol>{"".join(f"<li>{escape(e)}</li>" for e in ERRATA)}</ol></section>
<section id="conventions"><h2>Conventions</h2>{conv_html}</section>
</body></html>
"""

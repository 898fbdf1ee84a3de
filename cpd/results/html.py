"""Our Markdown outputs as standalone HTML, so Snakemake's report shows them inline.

The report embeds HTML files but offers CSV and Markdown only as downloads. The
Markdown this package writes is simple (headings, paragraphs, pipe tables from
``cpd.results.tables.to_markdown``), so a small converter covers it without a new
dependency.
"""

from __future__ import annotations

import html
import os
import re

from cpd.store.provenance import atomic_path

_STYLE = (
    "body{font-family:sans-serif;margin:1em}table{border-collapse:collapse;margin:0.5em 0}"
    "td,th{border:1px solid #bbb;padding:2px 8px;text-align:right}th{background:#eee}"
    "td:first-child,th:first-child{text-align:left}"
)


def _inline(text: str) -> str:
    """Escape, then **bold** and `code`."""
    text = html.escape(text.strip())
    text = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", text)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", text)


def _table(rows: list[str]) -> str:
    cells = [[c for c in row.strip().strip("|").split("|")] for row in rows]
    header, body = (
        cells[0],
        [r for r in cells[1:] if not all(set(c.strip()) <= set("-:") for c in r)],
    )
    out = ["<table>", "<tr>" + "".join(f"<th>{_inline(c)}</th>" for c in header) + "</tr>"]
    out += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in row) + "</tr>" for row in body]
    return "\n".join([*out, "</table>"])


def markdown_to_html(text: str, title: str) -> str:
    """A standalone HTML page for ``text`` (headings, paragraphs, pipe tables)."""
    parts, table = [], []
    for line in [*text.splitlines(), ""]:
        if line.startswith("|"):
            table.append(line)
            continue
        if table:
            parts.append(_table(table))
            table = []
        heading = re.match(r"(#{1,3}) (.*)", line)
        if heading:
            level = len(heading[1])
            parts.append(f"<h{level}>{_inline(heading[2])}</h{level}>")
        elif line.strip():
            parts.append(f"<p>{_inline(line)}</p>")
    head = f"<meta charset='utf-8'><title>{html.escape(title)}</title><style>{_STYLE}</style>"
    return (
        f"<!DOCTYPE html>\n<html><head>{head}</head><body>\n"
        + "\n".join(parts)
        + "\n</body></html>\n"
    )


def write_html(
    markdown_path: str | os.PathLike[str], html_path: str | os.PathLike[str], title: str
) -> None:
    """Render the Markdown file at ``markdown_path`` to ``html_path``, atomically."""
    with open(markdown_path, encoding="utf-8") as handle:
        text = handle.read()
    with atomic_path(html_path) as tmp:
        tmp.write_text(markdown_to_html(text, title), encoding="utf-8")

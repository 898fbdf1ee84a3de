"""Markdown outputs rendered as HTML for the report."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from cpd.results.html import markdown_to_html, write_html
from cpd.results.tables import write_markdown


def test_a_table_becomes_an_html_table(tmp_path: Path) -> None:
    table = pd.DataFrame({"experience": ["cube", "Avg"], "Naive": [242.0, 89.5]})
    write_markdown(table, tmp_path / "t.md")
    write_html(tmp_path / "t.md", tmp_path / "t.html", "Table III <M = 100>")
    page = (tmp_path / "t.html").read_text()
    assert "<th>experience</th><th>Naive</th>" in page
    assert "<td>cube</td><td>242.00</td>" in page and "---" not in page
    assert "&lt;M = 100&gt;" in page  # titles are escaped


def test_headings_paragraphs_and_bold() -> None:
    page = markdown_to_html(
        "# Findings\n\nStream **cube**, `M`.\n\n| a | b |\n|---|---|\n| 1 | 2 |\n", "x"
    )
    assert "<h1>Findings</h1>" in page and "<p>Stream <b>cube</b>, <code>M</code>.</p>" in page
    assert "<td>1</td><td>2</td>" in page

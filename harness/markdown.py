"""Markdown tables, and the little Markdown-to-HTML the reports need, without dependencies."""

from __future__ import annotations

import html
import re

import pandas as pd


def markdown_table(table: pd.DataFrame, float_format: str = "{:g}") -> str:
    """A GitHub-flavoured Markdown table of a DataFrame (index not included)."""

    def cell(value) -> str:
        if isinstance(value, float):
            return float_format.format(value)
        return str(value)

    header = "| " + " | ".join(str(c) for c in table.columns) + " |"
    rule = (
        "|"
        + "|".join("---:" if pd.api.types.is_numeric_dtype(t) else "---" for t in table.dtypes)
        + "|"
    )
    rows = ["| " + " | ".join(cell(v) for v in row) + " |" for row in table.itertuples(index=False)]
    return "\n".join([header, rule, *rows]) + "\n"


def markdown_to_html(markdown: str, title: str) -> str:
    """Enough Markdown for this report: headings, paragraphs, bold, code, tables, images."""

    def inline(text: str) -> str:
        text = html.escape(text)
        text = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", text)
        return re.sub(r"`(.+?)`", r"<code>\1</code>", text)

    body, table = [], []
    for line in markdown.splitlines() + [""]:
        if line.startswith("|"):
            table.append([c.strip() for c in line.strip("|").split("|")])
            continue
        if table:
            head, rows = table[0], [r for r in table[2:]]
            body.append(
                "<table><tr>"
                + "".join(f"<th>{inline(c)}</th>" for c in head)
                + "</tr>"
                + "".join(
                    "<tr>" + "".join(f"<td>{inline(c)}</td>" for c in r) + "</tr>" for r in rows
                )
                + "</table>"
            )
            table = []
        if line.startswith("#"):
            level = len(line) - len(line.lstrip("#"))
            body.append(f"<h{level}>{inline(line.lstrip('#').strip())}</h{level}>")
        elif match := re.match(r"!\[(.*?)\]\((.*?)\)", line):
            body.append(f'<p><img alt="{html.escape(match[1])}" src="{html.escape(match[2])}"></p>')
        elif line.strip():
            body.append(f"<p>{inline(line)}</p>")
    style = (
        "body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:"
        "collapse}td,th{border:1px solid #ccc;padding:3px 6px;font-size:13px}img{max-width:100%}"
    )
    return (
        f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}"
        f"</title><style>{style}</style></head><body>{''.join(body)}</body></html>\n"
    )

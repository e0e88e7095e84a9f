"""Markdown tables without extra dependencies."""

from __future__ import annotations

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

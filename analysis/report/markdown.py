"""The one writer of markdown tables: every markdown report (views.md, scaling.md, tables.md) writes its tables
through `md_table`, so that they are all drawn alike."""
from __future__ import annotations

from collections.abc import Iterable, Sequence

ALIGN = {"l": "---", "r": "---:"}      # a column's rule: left (markdown's default) or right-aligned


def md_table(header: Sequence[str], rows: Iterable[Sequence[str]], align: str = "") -> str:
    """A markdown table, one line a row (no final newline). `align` has a letter a column, "l" or "r", and
    columns it leaves out are left-aligned; a row of another width than the header is refused (a report's bug)."""
    if len(align) > len(header) or set(align) - set(ALIGN):
        raise ValueError(f"align {align!r}: one of {'/'.join(ALIGN)} a column, for {len(header)} columns")
    lines = ["| " + " | ".join(header) + " |", "|" + "".join(ALIGN[a] + "|" for a in align.ljust(len(header), "l"))]
    for row in rows:
        if len(row) != len(header):
            raise ValueError(f"a row of {len(row)} cells in a table of {len(header)} columns: {list(row)}")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines)

"""Markdown for the reports: tables and the cell formats they share (a leaf: it imports nothing of the package)."""

from __future__ import annotations

import math


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A pipe table: one header row, a rule, one row per entry (``|`` in a cell escaped, newlines folded)."""
    def cell(x) -> str:
        return str(x).replace("|", "\\|").replace("\n", " ")

    lines = ["| " + " | ".join(map(cell, header)) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(map(cell, row)) + " |" for row in rows]
    return "\n".join(lines)


def number(x: float | None, spec: str = ".5f") -> str:
    """``x`` formatted by ``spec``, or ``-`` when there is no finite number."""
    return "-" if x is None or not math.isfinite(x) else format(x, spec)


def percent(x: float | None) -> str:
    """A percentage with one decimal (``2.7 %``), or ``-`` when there is no finite number."""
    return "-" if x is None or not math.isfinite(x) else f"{x:.1f} %"


def first_difference(old: str, new: str) -> tuple[int, str, str] | None:
    """(1-based line number, old line, new line) of the first line where two texts differ (``(end of file)`` past
    one's end), or None when they are equal."""
    if old == new:
        return None
    a, b = old.splitlines(), new.splitlines()
    line = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
    if line == len(a) == len(b):  # equal lines, another line ending
        line = len(a) - 1
    return (line + 1, a[line] if line < len(a) else "(end of file)", b[line] if line < len(b) else "(end of file)")

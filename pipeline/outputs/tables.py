"""Tables a report can use as they are: CSV, Markdown and a LaTeX ``tabular`` to ``\\input``."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from pipeline import atomic


def csv_text(rows: list[dict], columns: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, columns, lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def markdown_text(rows: list[dict], columns: list[str]) -> str:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(r.get(c, "")) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _tex(value) -> str:
    text = str(value)
    for a, b in (("\\", r"\textbackslash{}"), ("_", r"\_"), ("%", r"\%"), ("&", r"\&"), ("#", r"\#"), ("$", r"\$")):
        text = text.replace(a, b)
    return text


def latex_text(rows: list[dict], columns: list[str]) -> str:
    """A ``tabular`` (booktabs rules) of ``rows``: text columns left, numbers right."""
    numeric = [all(isinstance(r.get(c), (int, float)) for r in rows) and rows for c in columns]
    spec = "".join("r" if n else "l" for n in numeric)
    lines = [f"\\begin{{tabular}}{{{spec}}}", r"\toprule", " & ".join(_tex(c) for c in columns) + r" \\", r"\midrule"]
    lines += [" & ".join(_tex(r.get(c, "")) for c in columns) + r" \\" for r in rows]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def write_tables(rows: list[dict], columns: list[str], stem: Path) -> list[Path]:
    """``stem``.csv, .md and .tex, atomically; the paths written."""
    made = []
    for suffix, text in ((".csv", csv_text), (".md", markdown_text), (".tex", latex_text)):
        path = stem.with_suffix(suffix)
        atomic.write_text(path, text(rows, columns))
        made.append(path)
    return made

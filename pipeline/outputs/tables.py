"""Tables a report can use as they are: CSV, Markdown, a LaTeX ``tabular`` to ``\\input``, HTML."""

from __future__ import annotations

import csv
import html
import io
from pathlib import Path

from pipeline import atomic


def csv_text(rows: list[dict], columns: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, columns, lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _md(value) -> str:
    """A Markdown table cell: ``|`` escaped, a line break as a space (a cell is one line)."""
    return " ".join(str(value).splitlines()).replace("\\", "\\\\").replace("|", "\\|")


def markdown_text(rows: list[dict], columns: list[str]) -> str:
    lines = ["| " + " | ".join(_md(c) for c in columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(_md(r.get(c, "")) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


# LaTeX's special characters in text, and those the default (OT1) font encoding prints as others
_TEX = {"\\": r"\textbackslash{}", "_": r"\_", "%": r"\%", "&": r"\&", "#": r"\#", "$": r"\$", "{": r"\{",
        "}": r"\}", "^": r"\textasciicircum{}", "~": r"\textasciitilde{}", "<": r"\textless{}",
        ">": r"\textgreater{}", "|": r"\textbar{}"}


def _tex(value) -> str:
    return "".join(_TEX.get(ch, ch) for ch in " ".join(str(value).splitlines()))


def latex_text(rows: list[dict], columns: list[str]) -> str:
    """A ``tabular`` (booktabs rules) of ``rows``: text columns left, numbers right."""
    numeric = [all(isinstance(r.get(c), (int, float)) for r in rows) and rows for c in columns]
    spec = "".join("r" if n else "l" for n in numeric)
    lines = [f"\\begin{{tabular}}{{{spec}}}", r"\toprule", " & ".join(_tex(c) for c in columns) + r" \\", r"\midrule"]
    lines += [" & ".join(_tex(r.get(c, "")) for c in columns) + r" \\" for r in rows]
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def html_table(rows: list[dict], columns: list[str]) -> str:
    """A ``<table>`` of ``rows`` (values escaped); cells that read as numbers get ``class="num"``."""
    def cell(value) -> str:
        text = html.escape(str(value if value is not None else ""))
        return f"<td class=\"num\">{text}</td>" if _is_number(text) else f"<td>{text}</td>"

    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(cell(r.get(c)) for c in columns) + "</tr>\n" for r in rows)
    return f"<table><tr>{head}</tr>\n{body}</table>"


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def write_tables(rows: list[dict], columns: list[str], stem: Path) -> list[Path]:
    """``stem``.csv, .md and .tex, atomically; the paths written."""
    made = []
    for suffix, text in ((".csv", csv_text), (".md", markdown_text), (".tex", latex_text)):
        path = stem.with_suffix(suffix)
        atomic.write_text(path, text(rows, columns))
        made.append(path)
    return made

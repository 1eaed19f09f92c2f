"""Decoding mocap text files: bytes to lines, whatever the encoding and line ends."""

from __future__ import annotations

import re

_LINE_SPLIT = re.compile(r"\r\n|\r|\n")


def decode(data: bytes) -> tuple[str, str]:
    """Text of a file and the encoding that read it.

    UTF-8 when the bytes are valid UTF-8, else Latin-1 (which reads any byte; HDM05 headers carry
    a Latin-1 ``ü``). A leading UTF-8 byte-order mark is dropped.
    """
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8"), "utf-8"
    except UnicodeDecodeError:
        return data.decode("latin-1"), "latin-1"


def split_lines(text: str) -> list[str]:
    """Lines of ``text`` for LF, CRLF and CR line ends alike (no final empty line)."""
    lines = _LINE_SPLIT.split(text)
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def parse_float(token: str) -> float | None:
    """``float(token)`` for finite decimal numbers (``inf`` allowed), else ``None``."""
    try:
        value = float(token)
    except ValueError:
        return None
    return None if value != value else value  # reject NaN

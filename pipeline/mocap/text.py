"""Decoding mocap text files: bytes to lines, whatever the encoding and line ends."""

from __future__ import annotations

import re

from pipeline.errors import InputError

_LINE_SPLIT = re.compile(r"\r\n|\r|\n")


UTF8_BOM = b"\xef\xbb\xbf"
_CONTROL = re.compile(rb"[\x00-\x08\x0e-\x1f\x7f]")  # bytes no text file of ours holds (tab, CR, LF, VT, FF do)
_ALLOWED = bytes(b for b in range(256) if not _CONTROL.match(bytes([b])))


def text_bytes(data: bytes, path) -> bytes:
    """``data`` if it can be a text file of ours (any ASCII-compatible encoding), without a
    UTF-8 byte-order mark; an :class:`InputError` for UTF-16 or UTF-32 and for binary data."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")) or (len(data) > 3 and data[1:4:2] == b"\0\0"):
        raise InputError("UTF-16 (or UTF-32) is not supported: convert the file to UTF-8", path, 1)
    data = data.removesuffix(b"\x1a")  # DOS's end-of-file mark
    odd = data.translate(None, _ALLOWED) and _CONTROL.search(data)  # the first a C loop, the second where it matters
    if odd:
        at = odd.start()
        what = "a NUL byte" if data[at] == 0 else f"a control byte 0x{data[at]:02x}"
        raise InputError(f"{what}: expected a text file", path, data.count(b"\n", 0, at) + 1)
    return data[len(UTF8_BOM) :] if data.startswith(UTF8_BOM) else data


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

"""Whether an image file on disk is whole: what resume checks before it reuses a frame.

Writes are atomic, so a file under its final name was complete when it was renamed; a disk that
lost data since (a power cut before the data reached it, a bad sector, a hand-truncated file)
can still leave a damaged one. A PNG is checked chunk by chunk against its CRCs up to ``IEND``
(cheap: one read and a CRC-32 of the file); other formats are decoded in full.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import OpenImageIO as oiio

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def png_is_whole(data: bytes) -> bool:
    """``data`` is a PNG file whose every chunk is complete and matches its CRC, ending at IEND."""
    if not data.startswith(PNG_SIGNATURE):
        return False
    at = len(PNG_SIGNATURE)
    while at + 12 <= len(data):
        length, kind = struct.unpack_from(">I4s", data, at)
        end = at + 12 + length
        if end > len(data):
            return False
        (crc,) = struct.unpack_from(">I", data, end - 4)
        if zlib.crc32(data[at + 4:end - 4]) != crc:
            return False
        if kind == b"IEND":
            return end == len(data)
        at = end
    return False


def is_whole(path: str | Path) -> bool:
    """Whether the image file at ``path`` reads back complete (see the module docstring)."""
    path = Path(path)
    try:
        if path.suffix.lower() == ".png":
            return png_is_whole(path.read_bytes())
        buf = oiio.ImageBuf(str(path))
        return not buf.has_error and buf.read(force=True) and not buf.has_error
    except OSError:
        return False

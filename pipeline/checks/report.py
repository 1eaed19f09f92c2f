"""Diffing two images or two folders of frames, with an HTML report and a JSON summary.

The report folder holds ``index.html``, ``summary.json`` and ``images/``; the page refers only to
files in ``images/``, so the folder can be zipped, attached to a CI run or opened anywhere.
Failing images get their reference, candidate, scaled difference and heat map side by side.
"""

from __future__ import annotations

import html
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import quote

import numpy as np
import OpenImageIO as oiio

from pipeline import atomic, limits
from pipeline.checks.compare import (
    Metrics,
    Sums,
    Thresholds,
    as_float,
    compare,
    difference_image,
    heat_colors,
    heat_map,
)
from pipeline.colors import linear_to_srgb
from pipeline.errors import InputError
from pipeline.outputs.images import write_png
from pipeline.outputs.integrity import is_whole
from pipeline.raster.compose import resize
from pipeline.raster.srgb import to_uint8

MAGENTA = np.array([1.0, 0.0, 1.0], np.float32)  # pixels that are not finite numbers, in the report's pictures
IMAGE_SUFFIXES = (".png", ".exr", ".jpg", ".jpeg", ".tif", ".tiff")
THUMB_WIDTH = 480


@dataclass
class Entry:
    name: str
    metrics: Metrics
    images: dict[str, str] = field(default_factory=dict)  # role -> path relative to the report
    note: str = ""  # how the pair was compared, when not as it is (a linear EXR against a PNG)


@dataclass
class Summary:
    reference: str
    candidate: str
    thresholds: Thresholds
    entries: list[Entry]
    report_dir: Path | None = None

    @property
    def passed(self) -> bool:
        return all(e.metrics.passed for e in self.entries)

    @property
    def failed(self) -> list[Entry]:
        return [e for e in self.entries if not e.metrics.passed]

    def as_dict(self) -> dict:
        return {
            "passed": self.passed,
            "reference": self.reference,
            "candidate": self.candidate,
            "thresholds": self.thresholds.model_dump(),
            "images": [
                {"name": e.name, **e.metrics.as_dict(), "files": e.images, "note": e.note} for e in self.entries
            ],
            "failed": [e.name for e in self.failed],
        }


def pair_images(reference: Path, candidate: Path) -> list[tuple[str, Path, Path]]:
    """``(name, reference file, candidate file)``: two files, or two folders matched by name.

    Raises :class:`InputError` for missing paths and for frames present on one side only.
    """
    reference, candidate = Path(reference), Path(candidate)
    for p, role in ((reference, "reference"), (candidate, "candidate")):
        if not p.exists():
            raise InputError(f"{role} not found", p)
    if reference.is_file() and candidate.is_file():
        return [(candidate.name, reference, candidate)]
    if reference.is_dir() and candidate.is_dir():

        def listing(d):
            return {p.name: p for p in sorted(d.iterdir()) if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()}

        ref, cand = listing(reference), listing(candidate)
        missing = sorted(set(ref) - set(cand))
        extra = sorted(set(cand) - set(ref))
        if missing:
            raise InputError(
                f"missing in the candidate: {', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''} "
                f"({len(missing)} of {len(ref)} reference images)",
                candidate,
            )
        if extra:
            raise InputError(
                f"not in the reference: {', '.join(extra[:5])}{' ...' if len(extra) > 5 else ''} "
                "(new images? update the references)",
                candidate,
            )
        if not ref:
            raise InputError("no images to compare", reference)
        return [(name, ref[name], cand[name]) for name in ref]
    raise InputError("expected two image files or two folders", candidate)


def diff_images(
    pairs: list[tuple[str, np.ndarray, np.ndarray]],
    thresholds: Thresholds,
    reference: str,
    candidate: str,
    report_dir: Path | None = None,
) -> Summary:
    """Compare in-memory images ``(name, reference, candidate)``; write the report if asked."""
    entries = [Entry(name, compare(ref, cand, thresholds, name)) for name, ref, cand in pairs]
    summary = Summary(reference, candidate, thresholds, entries, report_dir)
    if report_dir is not None:
        images = {name: (ref, cand) for name, ref, cand in pairs}
        write_report(summary, lambda name: views(*images[name], thresholds.fail), Path(report_dir))
    return summary


@dataclass(frozen=True)
class ImageFile:
    """An image file's header: its size, channels and whether its pixels are linear light
    (floating point, as in an EXR) rather than sRGB-encoded (8- or 16-bit)."""

    path: Path
    width: int
    height: int
    channels: int
    linear: bool

    def band_rows(self) -> int:
        """Rows per band: each band's float pixels within :data:`BAND_BYTES`."""
        return max(1, BAND_BYTES // (self.width * max(self.channels, 3) * 4))


BAND_BYTES = 64 * 2**20  # float pixels of one band of rows of one image


def image_header(path: Path) -> ImageFile:
    """The :class:`ImageFile` of ``path``, from its header, without decoding its pixels. A PNG
    is checked whole first (its chunks' CRCs), so that a torn one is refused in one line, not
    after libpng's own messages."""
    if Path(path).suffix.lower() == ".png" and not is_whole(path):
        raise InputError(
            "the PNG file is damaged or cut short (a chunk is missing or fails its CRC): expected a whole PNG", path
        )
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise InputError(f"cannot read image: {oiio.geterror().strip() or 'unknown format'}", path)
    try:
        spec = inp.spec()
        linear = spec.format.basetype in (oiio.HALF, oiio.FLOAT, oiio.DOUBLE)
        return ImageFile(Path(path), spec.width, spec.height, spec.nchannels, linear)
    finally:
        inp.close()


def bands(f: ImageFile, srgb: bool, rows: int | None = None) -> Iterator[tuple[int, np.ndarray]]:
    """``(y0, rows)`` of the file in bands of ``rows`` (default :meth:`ImageFile.band_rows`)
    rows, float RGB ``(h, W, 3)``; a linear file's values encoded as sRGB with ``srgb``."""
    inp = oiio.ImageInput.open(str(f.path))
    if inp is None:
        raise InputError(f"cannot read image: {oiio.geterror().strip() or 'unknown format'}", f.path)
    try:
        step = rows or f.band_rows()
        for y0 in range(0, f.height, step):
            rows = inp.read_scanlines(0, 0, y0, min(y0 + step, f.height), 0, 0, f.channels, oiio.FLOAT)
            if rows is None or inp.has_error:
                raise InputError(f"cannot read image: {inp.geterror().strip() or 'corrupt data'}", f.path)
            rows = as_float(rows)
            yield y0, (linear_to_srgb(rows) if srgb else rows)
    finally:
        inp.close()


def _comparable(ref_path: Path, cand_path: Path) -> tuple[ImageFile, ImageFile, str]:
    """Refuse a pair before decoding it: an image over the pixel budget (a 1 MB PNG can hold
    20000x20000 pixels, 10 GB decoded), other sizes, or grey against colour (alpha is ignored).
    Returns both headers and how the pair is compared when one is linear and the other not."""
    ref, cand = image_header(ref_path), image_header(cand_path)
    for f in (ref, cand):
        if max(f.width, f.height) > limits.IMAGE_SIDE or f.width * f.height > limits.IMAGE_PIXELS:
            raise InputError(
                f"the image is {f.width}x{f.height}; expected at most {limits.IMAGE_SIDE} pixels "
                f"either way and {limits.IMAGE_PIXELS} in all",
                f.path,
            )
    if (ref.width, ref.height) != (cand.width, cand.height):
        raise InputError(
            f"size mismatch: reference {ref.width}x{ref.height}, candidate {cand.width}x{cand.height}", cand_path
        )
    if min(ref.channels, 3) != min(cand.channels, 3):
        raise InputError(
            f"channel mismatch: reference has {ref.channels} channel(s), candidate {cand.channels} "
            "(grey against colour); expected the same kind of image",
            cand_path,
        )
    note = ""
    if ref.linear != cand.linear:
        which = "reference" if ref.linear else "candidate"
        note = (
            f"the {which} holds linear light (floating point) and the other sRGB levels: the {which} was "
            "encoded as sRGB to compare them as displayed"
        )
    return ref, cand, note


def compare_files(ref: ImageFile, cand: ImageFile, thresholds: Thresholds) -> Metrics:
    """Metrics of two image files, read band by band (see :func:`_comparable`)."""
    mixed = ref.linear != cand.linear
    sums = Sums()
    for (y0, a), (_, b) in zip(bands(ref, mixed and ref.linear), bands(cand, mixed and cand.linear), strict=True):
        sums.add(a, b, y0, thresholds.fail)
    return sums.metrics(thresholds)


def diff_paths(reference: Path, candidate: Path, thresholds: Thresholds, report_dir: Path | None = None) -> Summary:
    """Compare two images or two folders of frames (see :func:`pair_images`), a band of rows at a
    time; the report's pictures of a failing pair are made in a second pass."""
    pairs = [(name, *_comparable(r, c)) for name, r, c in pair_images(reference, candidate)]
    entries = [Entry(name, compare_files(ref, cand, thresholds), note=note) for name, ref, cand, note in pairs]
    summary = Summary(str(reference), str(candidate), thresholds, entries, report_dir)
    if report_dir is not None:
        files = {name: (ref, cand) for name, ref, cand, _ in pairs}
        write_report(summary, lambda name: _views_of_files(*files[name], thresholds.fail), Path(report_dir))
    return summary


def _views_of_files(ref: ImageFile, cand: ImageFile, fail: float) -> dict[str, np.ndarray]:
    """The report's four pictures of a pair of files (:func:`views`): at most
    :data:`THUMB_WIDTH` wide. A pair larger than one band is reduced band by band in blocks of
    ``f`` x ``f`` pixels: the images by their mean, the difference and heat map by their
    largest error, so that a difference of one pixel still shows."""
    mixed = ref.linear != cand.linear
    read = [bands(f, mixed and f.linear) for f in (ref, cand)]
    if ref.height <= ref.band_rows():
        (_, a), (_, b) = (next(r) for r in read)
        return {k: _thumb(v) for k, v in views(a, b, fail).items()}
    f = -(-ref.width // THUMB_WIDTH)
    read = [bands(x, mixed and x.linear, rows=max(f, ref.band_rows() // f * f)) for x in (ref, cand)]
    parts = [_reduced_views(a, b, fail, f) for (_, a), (_, b) in zip(*read, strict=True)]
    return {k: np.concatenate([p[k] for p in parts], axis=0) for k in parts[0]}


def _blocks(img: np.ndarray, f: int) -> np.ndarray:
    """``(h, w, c)`` as ``(h/f, w/f, f*f, c)`` blocks, edges padded by repeating the last pixels."""
    h, w, c = img.shape
    pad = ((0, -h % f), (0, -w % f), (0, 0))
    img = np.pad(img, pad, mode="edge") if any(p[1] for p in pad) else img
    hh, ww = img.shape[0] // f, img.shape[1] // f
    return img.reshape(hh, f, ww, f, c).transpose(0, 2, 1, 3, 4).reshape(hh, ww, f * f, c)


def _reduced_views(ref: np.ndarray, cand: np.ndarray, fail: float, f: int) -> dict[str, np.ndarray]:
    """:func:`views` of a band, each ``f`` times smaller (see :func:`_views_of_files`)."""
    ref, cand = _shown(ref, cand)
    worst = _blocks(np.abs(cand - ref), f).max(axis=2)  # as views(): a pixel magenta in both shows in those two
    return {
        "reference": _blocks(ref, f).mean(axis=2),
        "candidate": _blocks(cand, f).mean(axis=2),
        "difference": np.clip(worst * (0.5 / fail), 0.0, 1.0).astype(np.float32),
        "heat": heat_colors(worst.max(axis=-1), fail),
    }


def _shown(ref: np.ndarray, cand: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Both as float RGB, every pixel that is not a finite number in either made magenta in both."""
    ref, cand = as_float(ref), as_float(cand)
    bad = ~np.isfinite(ref).all(axis=-1) | ~np.isfinite(cand).all(axis=-1)
    if bad.any():
        ref, cand = (np.where(bad[..., None], MAGENTA, a) for a in (ref, cand))
    return ref, cand


def views(ref: np.ndarray, cand: np.ndarray, fail: float) -> dict[str, np.ndarray]:
    """Reference, candidate, scaled difference and heat map of a pair (or of a band of rows of
    it); pixels that are not finite numbers shown magenta in every view, not cast into noise."""
    ref, cand = _shown(ref, cand)
    return {
        "reference": ref,
        "candidate": cand,
        "difference": difference_image(ref, cand, fail),
        "heat": heat_map(ref, cand, fail),
    }


def _thumb(img: np.ndarray, width: int | None = None, height: int | None = None) -> np.ndarray:
    """``img`` at most :data:`THUMB_WIDTH` wide; a band of rows of a ``width`` x ``height`` image
    scaled as the whole image would be."""
    h, w = img.shape[:2]
    width, height = width or w, height or h
    if width <= THUMB_WIDTH:
        return img
    return resize(img, THUMB_WIDTH, max(1, round(h * THUMB_WIDTH / width)))


def write_report(summary: Summary, views_of, folder: Path) -> Path:
    """``index.html`` + ``summary.json`` + ``images/`` for ``summary``: the pictures of each
    failing entry, from ``views_of(name)`` (its :func:`views`), named after the whole file name
    (``frame.png`` and ``frame.exr`` in one folder each get their own)."""
    folder.mkdir(parents=True, exist_ok=True)
    for e in summary.entries:
        if e.metrics.passed:
            continue
        for role, img in views_of(e.name).items():
            rel = f"images/{e.name}.{role}.png"
            write_png(folder / rel, to_uint8(_thumb(img)))
            e.images[role] = rel
    atomic.write_text(folder / "summary.json", json.dumps(summary.as_dict(), indent=2, allow_nan=False) + "\n")
    atomic.write_text(folder / "index.html", _html(summary))
    return folder / "index.html"


def _psnr(m: Metrics) -> str:
    return "identical" if m.identical else f"{m.psnr:.1f}"


def _html(s: Summary) -> str:
    t = s.thresholds
    rows = []
    for e in s.entries:
        m = e.metrics
        status = "PASS" if m.passed else "FAIL"
        cls = "pass" if m.passed else "fail"
        rows.append(
            f"<tr class='{cls}'><td>{html.escape(e.name)}</td><td>{status}</td><td>{_psnr(m)}</td>"
            f"<td>{m.fail_percent:.3f}</td><td>{m.max_error:.3f} at {m.max_at[0]},{m.max_at[1]}</td>"
            f"<td>{m.mean_error:.4f}</td><td>{m.rms_error:.4f}</td><td>{html.escape('; '.join(m.reasons))}</td></tr>"
        )
    panels = []
    for e in s.failed:
        cells = "".join(
            f"<figure><img src='{html.escape(quote(e.images[r]))}' alt='{r}'><figcaption>{r}</figcaption></figure>"
            for r in ("reference", "candidate", "difference", "heat")
            if r in e.images
        )
        note = f"<p>{html.escape(e.note)}</p>" if e.note else ""
        panels.append(
            f"<section><h2>{html.escape(e.name)}</h2><p>{html.escape('; '.join(e.metrics.reasons))}</p>"
            f"{note}<div class='row'>{cells}</div></section>"
        )
    verdict = "all images match" if s.passed else f"{len(s.failed)} of {len(s.entries)} images differ"
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Image diff: {html.escape(verdict)}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em; color: #222; }}
table {{ border-collapse: collapse; }} td, th {{ padding: 4px 10px; border-bottom: 1px solid #ddd; text-align: left; }}
tr.fail td:nth-child(2) {{ color: #b00; font-weight: bold; }} tr.pass td:nth-child(2) {{ color: #070; }}
.row {{ display: flex; gap: 12px; flex-wrap: wrap; }} figure {{ margin: 0; }}
img {{ max-width: 480px; image-rendering: pixelated; border: 1px solid #ccc; }}
figcaption {{ font-size: 0.85em; color: #555; }}
</style></head><body>
<h1>Image diff: {html.escape(verdict)}</h1>
<p>Reference: <code>{html.escape(s.reference)}</code><br>Candidate: <code>{html.escape(s.candidate)}</code></p>
<p>An image fails when more than <b>{t.failpercent:g}%</b> of its pixels differ by more than <b>{t.fail:g}</b>
(sRGB, 0 to 1) in a channel, or when its PSNR is below <b>{t.psnr:g} dB</b>. The difference image shows
|candidate - reference| with an error of {t.fail:g} at half brightness; the heat map runs from black (equal) to
yellow (twice the threshold).</p>
<table><tr><th>image</th><th>result</th><th>PSNR dB</th><th>% over {t.fail:g}</th><th>max error</th><th>mean</th>
<th>RMS</th><th>why</th></tr>
{"".join(rows)}
</table>
{"".join(panels)}
</body></html>
"""

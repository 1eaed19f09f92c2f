"""Diffing two images or two folders of frames, with an HTML report and a JSON summary.

The report folder holds ``index.html``, ``summary.json`` and ``images/``; the page refers only to
files in ``images/``, so the folder can be zipped, attached to a CI run or opened anywhere.
Failing images get their reference, candidate, scaled difference and heat map side by side.
"""

from __future__ import annotations

import html
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from pipeline import atomic, limits
from pipeline.checks.compare import Metrics, Thresholds, as_float, compare, difference_image, heat_map
from pipeline.errors import InputError
from pipeline.outputs.images import read_image, write_png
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
            "images": [{"name": e.name, **e.metrics.as_dict(), "files": e.images} for e in self.entries],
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
            raise InputError(f"missing in the candidate: {', '.join(missing[:5])}{' ...' if len(missing) > 5 else ''} "
                             f"({len(missing)} of {len(ref)} reference images)", candidate)
        if extra:
            raise InputError(f"not in the reference: {', '.join(extra[:5])}{' ...' if len(extra) > 5 else ''} "
                             "(new images? update the references)", candidate)
        if not ref:
            raise InputError("no images to compare", reference)
        return [(name, ref[name], cand[name]) for name in ref]
    raise InputError("expected two image files or two folders", candidate)


def diff_images(pairs: list[tuple[str, np.ndarray, np.ndarray]], thresholds: Thresholds, reference: str, candidate: str,
                report_dir: Path | None = None) -> Summary:
    """Compare in-memory images ``(name, reference, candidate)``; write the report if asked."""
    entries = [Entry(name, compare(ref, cand, thresholds, name)) for name, ref, cand in pairs]
    summary = Summary(reference, candidate, thresholds, entries, report_dir)
    if report_dir is not None:
        images = {name: (ref, cand) for name, ref, cand in pairs}
        write_report(summary, images, Path(report_dir))
    return summary


def image_header(path: Path) -> tuple[int, int, int]:
    """``(width, height, channels)`` from an image file's header, without decoding its pixels."""
    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise InputError(f"cannot read image: {oiio.geterror().strip() or 'unknown format'}", path)
    try:
        spec = inp.spec()
        return spec.width, spec.height, spec.nchannels
    finally:
        inp.close()


def _comparable(ref_path: Path, cand_path: Path) -> None:
    """Refuse a pair before decoding it: an image over the pixel budget (a 1 MB PNG can hold
    20000x20000 pixels, 10 GB decoded), other sizes, or grey against colour (alpha is ignored)."""
    (rw, rh, rc), (cw, ch, cc) = image_header(ref_path), image_header(cand_path)
    for path, w, h in ((ref_path, rw, rh), (cand_path, cw, ch)):
        if max(w, h) > limits.IMAGE_SIDE or w * h > limits.IMAGE_PIXELS:
            raise InputError(f"the image is {w}x{h}; expected at most {limits.IMAGE_SIDE} pixels either way and "
                             f"{limits.IMAGE_PIXELS} in all", path)
    if (rw, rh) != (cw, ch):
        raise InputError(f"size mismatch: reference {rw}x{rh}, candidate {cw}x{ch}", cand_path)
    if min(rc, 3) != min(cc, 3):
        raise InputError(f"channel mismatch: reference has {rc} channel(s), candidate {cc} "
                         "(grey against colour); expected the same kind of image", cand_path)


def diff_paths(reference: Path, candidate: Path, thresholds: Thresholds, report_dir: Path | None = None) -> Summary:
    """Compare two images or two folders of frames (see :func:`pair_images`)."""
    pairs = pair_images(reference, candidate)
    for _, ref_path, cand_path in pairs:
        _comparable(ref_path, cand_path)
    pairs = [(name, read_image(r), read_image(c)) for name, r, c in pairs]
    return diff_images(pairs, thresholds, str(reference), str(candidate), report_dir)


def _thumb(img: np.ndarray) -> np.ndarray:
    h, w = img.shape[:2]
    if w <= THUMB_WIDTH:
        return img
    return resize(img, THUMB_WIDTH, max(1, round(h * THUMB_WIDTH / w)))


def write_report(summary: Summary, images: dict[str, tuple[np.ndarray, np.ndarray]], folder: Path) -> Path:
    """``index.html`` + ``summary.json`` + ``images/`` for ``summary`` (images of failing entries)."""
    folder.mkdir(parents=True, exist_ok=True)
    for e in summary.entries:
        if e.metrics.passed:
            continue
        ref, cand = (as_float(x) for x in images[e.name])
        bad = ~np.isfinite(ref).all(axis=-1) | ~np.isfinite(cand).all(axis=-1)
        if bad.any():  # shown, not cast into noise: magenta in every view
            ref, cand = (np.where(bad[..., None], MAGENTA, a) for a in (ref, cand))
        stem = Path(e.name).stem
        fail = summary.thresholds.fail
        views = {"reference": ref, "candidate": cand, "difference": difference_image(ref, cand, fail),
                 "heat": heat_map(ref, cand, fail)}
        for role, img in views.items():
            rel = f"images/{stem}.{role}.png"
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
            f"<td>{m.mean_error:.4f}</td><td>{m.rms_error:.4f}</td><td>{html.escape('; '.join(m.reasons))}</td></tr>")
    panels = []
    for e in s.failed:
        cells = "".join(
            f"<figure><img src='{html.escape(e.images[r])}' alt='{r}'><figcaption>{r}</figcaption></figure>"
            for r in ("reference", "candidate", "difference", "heat") if r in e.images)
        panels.append(f"<section><h2>{html.escape(e.name)}</h2><p>{html.escape('; '.join(e.metrics.reasons))}</p>"
                      f"<div class='row'>{cells}</div></section>")
    verdict = "all images match" if s.passed else f"{len(s.failed)} of {len(s.entries)} images differ"
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Image diff: {html.escape(verdict)}</title>
<style>
body {{ font-family: system-ui, sans-serif; margin: 2em; color: #222; }}
table {{ border-collapse: collapse; }} td, th {{ padding: 4px 10px; border-bottom: 1px solid #ddd; text-align: left; }}
tr.fail td:nth-child(2) {{ color: #b00; font-weight: bold; }} tr.pass td:nth-child(2) {{ color: #070; }}
.row {{ display: flex; gap: 12px; flex-wrap: wrap; }} figure {{ margin: 0; }} img {{ max-width: 480px; image-rendering: pixelated; border: 1px solid #ccc; }}
figcaption {{ font-size: 0.85em; color: #555; }}
</style></head><body>
<h1>Image diff: {html.escape(verdict)}</h1>
<p>Reference: <code>{html.escape(s.reference)}</code><br>Candidate: <code>{html.escape(s.candidate)}</code></p>
<p>An image fails when more than <b>{t.failpercent:g}%</b> of its pixels differ by more than <b>{t.fail:g}</b>
(sRGB, 0 to 1) in a channel, or when its PSNR is below <b>{t.psnr:g} dB</b>. The difference image shows
|candidate - reference| with an error of {t.fail:g} at half brightness; the heat map runs from black (equal) to
yellow (twice the threshold).</p>
<table><tr><th>image</th><th>result</th><th>PSNR dB</th><th>% over {t.fail:g}</th><th>max error</th><th>mean</th><th>RMS</th><th>why</th></tr>
{''.join(rows)}
</table>
{''.join(panels)}
</body></html>
"""

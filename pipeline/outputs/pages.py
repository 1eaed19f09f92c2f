"""HTML pages a reader opens: ``report.html`` of one run and ``index.html`` of an output root.

Both are single files with their style inline and only relative links to the files beside them,
so a run folder (or the whole output root) can be zipped, attached to a CI run or served as it is.
A page is built from what the run wrote: its manifest data and the analysis tables on disk.
"""

from __future__ import annotations

import csv
import html
import json
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

from pipeline import atomic
from pipeline.analysis.contacts import HEIGHT_M, SPEED_MS
from pipeline.outputs.manifest import MANIFEST, RunSummary, read_batch, read_summary, safe_relative
from pipeline.outputs.tables import html_table

REPORT = "report.html"
INDEX = "index.html"
STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1320px; padding: 0 1em; color: #222; }
h1 { margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ddd; }
.lead { color: #555; margin-top: 0; } a { color: #2a5db0; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.88em; } .wide { overflow-x: auto; }
td, th { padding: 3px 10px; border-bottom: 1px solid #e4e4e4; text-align: left; vertical-align: top; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
img, video { max-width: 100%; height: auto; border: 1px solid #ddd; }
.figs { display: flex; flex-wrap: wrap; gap: 14px; } .figs figure { margin: 0; flex: 1 1 460px; }
figcaption { font-size: 0.85em; color: #555; }
pre { background: #f6f6f6; padding: 0.8em; overflow: auto; font-size: 0.85em; }
.done { color: #070; } .reused { color: #070; } .failed { color: #b00; font-weight: bold; } .incomplete { color: #a60; }
.unreadable { color: #a60; }
"""
FIGURES = {  # stem in figures/ -> caption, in the report's order
    "warp_curve": "The time map: the input time each output frame shows, and the playback speed.",
    "joint_speed": "A joint's speed, original vs warped, keys marked; bars below: each foot on the ground.",
    "gait": "Foot contacts over time, original above warped.",
    "contact_sheet": "Contact sheet: original above, warped below.",
    "onion_skin": "Onion skin: several poses of each motion, earlier ones paler.",
}


def _page(title: str, body: str) -> str:
    return (f"<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title>\n<style>{STYLE}</style></head>\n<body>\n{body}\n</body></html>\n")


def url(path: str) -> str:
    """A relative link to ``path`` (POSIX, relative: :func:`~pipeline.outputs.manifest.safe_relative`)
    with every segment percent-encoded, so no name reads as a scheme (``javascript:``), a query
    or a fragment; escaped for an attribute."""
    return html.escape("/".join(quote(part, safe="") for part in path.split("/")))


def _link(path: str, text: str | None = None) -> str:
    return f"<a href=\"{url(path)}\">{html.escape(text or path)}</a>"


def _read_csv(path: Path) -> tuple[list[str], list[dict]]:
    if not path.is_file():
        return [], []
    with path.open(newline="") as f:
        reader = csv.DictReader(f)
        return list(reader.fieldnames or []), list(reader)


# --- one run: report.html ---------------------------------------------------------------------

def write_report(folder: Path, manifest: dict) -> Path:
    """``report.html`` in a run's ``folder`` from its manifest data (before or after it is written)."""
    atomic.write_text(folder / REPORT, report_html(folder, manifest))
    return folder / REPORT


def report_html(folder: Path, manifest: dict) -> str:
    """The page of one run: clip, figures, tables, time map, config and the manifest's key facts."""
    files = {o["path"] for o in manifest["outputs"]}
    name = manifest["name"]
    sections = [f"<h1>{html.escape(name)}</h1>\n<p class=\"lead\">{html.escape(headline(manifest))}</p>",
                _clip_section(name, files, manifest), _numbers_section(folder, files),
                _figures_section(files), _timemap_section(folder, files, manifest),
                _facts_section(manifest), _config_section(manifest)]
    sections.append(f"<p>Everything about the run: {_link(MANIFEST)}</p>")
    return _page(f"{name}: report", "\n".join(s for s in sections if s))


def headline(manifest: dict) -> str:
    """One line: how long the clip is, of what input, warped how, rendered how."""
    fr, mo, warp = manifest["frames"], manifest["motion"], manifest["config"]["warp"]
    seconds = fr["count"] / fr["video_fps"]
    keys = ", ".join(f"{a}→{b}" for a, b in warp.get("keys") or []) or "none"
    how = f"DTW onto {warp['align_to']}" if warp.get("align_to") else f"keys {keys} ({warp['curve']})"
    if warp.get("speed", 1.0) != 1.0:
        how += f", speed ×{warp['speed']:g}"
    return (f"{fr['count']} frames at {fr['video_fps']:g} fps ({seconds:.2f} s) from {mo['frames']} input frames at "
            f"{mo['fps']:g} Hz ({mo['format']}); warp: {how}; {fr['resolution'][0]}×{fr['resolution'][1]}, "
            f"{fr['spp']} spp, {manifest['variant']['variant']}.")


def _clip_section(name: str, files: set[str], manifest: dict) -> str:
    frames = manifest["frames"]["files"]
    poster = frames[0]["path"] if frames else None
    parts = []
    if f"{name}.mp4" in files:
        poster_attr = f" poster=\"{url(poster)}\"" if poster else ""
        parts.append(f"<video controls loop muted playsinline preload=\"metadata\"{poster_attr} "
                     f"src=\"{url(name + '.mp4')}\"></video>")
    if f"{name}.gif" in files:
        parts.append(f"<figure><img src=\"{url(name + '.gif')}\" alt=\"{html.escape(name)}: the clip as a GIF\">"
                     f"<figcaption>{_link(name + '.gif')} (looping, for slides)</figcaption></figure>")
    if not parts and poster:  # a still, or a run without video and GIF
        parts.append(f"<img src=\"{url(poster)}\" alt=\"{html.escape(name)}: frame\">")
    return "<h2>Clip</h2>\n" + "\n".join(parts) if parts else ""


def _numbers_section(folder: Path, files: set[str]) -> str:
    """The summary table (contacts, skate, peak speed, angular acceleration and jerk) and its files."""
    columns, rows = _read_csv(folder / "analysis/summary.csv")
    if not rows:
        return ""
    downloads = " · ".join(_link(p) for p in sorted(files) if p.startswith("analysis/"))
    return (f"<h2>What the warp did</h2>\n<ul>{''.join(f'<li>{html.escape(s)}</li>' for s in quotable(rows))}</ul>\n"
            f"<div class=\"wide\">{html_table(rows, columns)}</div>\n<p>Contacts: a foot within {100 * HEIGHT_M:g} cm of the local ground and slower "
            f"than {SPEED_MS:g} m/s; skate: how far it slid meanwhile. Files: {downloads}</p>")


def quotable(rows: list[dict]) -> list[str]:
    """Sentences a report can quote, from the summary rows (strings, as read from the CSV)."""
    by = {}
    for r in rows:
        by.setdefault(r["motion"], []).append(r)
    if not {"original", "warped"} <= set(by):
        return []
    (o, *_), (w, *_) = by["original"], by["warped"]
    lines = [f"Peak speed: {o['peak_bone']} {o['peak_speed_ms']} m/s at {o['peak_at_s']} s, warped "
             f"{w['peak_bone']} {w['peak_speed_ms']} m/s at {w['peak_at_s']} s.",
             f"Largest angular acceleration {o['max_angular_accel']} → {w['max_angular_accel']} rad/s², "
             f"jerk {o['max_angular_jerk']} → {w['max_angular_jerk']} rad/s³ (original → warped)."]
    feet = [(ro, rw) for ro in by["original"] for rw in by["warped"] if ro["foot"] == rw["foot"] and ro["foot"] != "-"]
    if feet:
        lines.append("Contacts: " + "; ".join(f"{ro['foot']} {ro['contacts']} → {rw['contacts']}" for ro, rw in feet)
                     + ". Skate: " + "; ".join(f"{ro['foot']} {ro['skate_cm']} → {rw['skate_cm']} cm" for ro, rw in feet)
                     + ".")
    return lines


def _figures_section(files: set[str]) -> str:
    cells = []
    for stem, caption in FIGURES.items():
        made = sorted(p for p in files if p.startswith(f"figures/{stem}."))
        if not made:
            continue
        png = f"figures/{stem}.png"
        shown = f"<img src=\"{html.escape(png)}\" alt=\"{html.escape(caption)}\">" if png in files else ""
        links = " · ".join(_link(p, Path(p).suffix[1:].upper()) for p in made)
        cells.append(f"<figure>{shown}<figcaption>{html.escape(caption)} {links}</figcaption></figure>")
    return "<h2>Figures</h2>\n<div class=\"figs\">" + "\n".join(cells) + "</div>" if cells else ""


def _timemap_section(folder: Path, files: set[str], manifest: dict) -> str:
    """Where the ends and the keys land (the course grades both) and the time map's files."""
    columns, keys = _read_csv(folder / "analysis/keys.csv")
    _, times = _read_csv(folder / "warp/timemap.csv")
    tm = manifest["timemap"]
    ends = ""
    if times:
        a, b = times[0], times[-1]
        ends = (f"<p>{tm['n_output']} output frames from {tm['n_input']} input frames: output frame "
                f"{a['output_frame']} shows input frame {a['input_frame']}, the last, {b['output_frame']}, shows input "
                f"frame {b['input_frame']}.</p>")
    table = html_table(keys, columns) if keys else ""
    downloads = " · ".join(_link(p) for p in sorted(files) if p.startswith("warp/"))
    return f"<h2>Time map</h2>\n{ends}\n{table}\n<p>Files: {downloads}</p>" if ends or downloads else ""


def _facts_section(manifest: dict) -> str:
    t, v, fr = manifest["timings_s"], manifest["versions"], manifest["frames"]
    rows = [("config", f"{manifest.get('config_file') or '(none)'}, hash {manifest['config_hash']}"),
            ("render key", manifest["render_key"]),
            ("frames", f"{fr['count']} ({fr['rendered']} rendered, {fr['reused']} reused)"),
            ("variant", f"{manifest['variant']['variant']}: {manifest['variant'].get('reason', '')}"),
            ("workers", str(manifest.get("workers"))),
            ("background", _plate_fact(manifest.get("plate"))),
            ("time", f"{t.get('total_s', 0):.1f} s in all, {t.get('frames_s', 0):.1f} s for the frames"),
            ("versions", ", ".join(f"{k} {v[k]}" for k in ("mocap-pipeline", "mitsuba", "drjit", "numpy", "python")
                                   if k in v)),
            ("motion", "; ".join(manifest["motion"].get("notes") or []) or manifest["motion"]["format"])]
    rows += [("input", f"{i['path']} (sha256 {i['sha256'][:16]}…)") for i in manifest["inputs"]]
    cells = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(str(val))}</td></tr>" for k, val in rows)
    return f"<h2>Run</h2>\n<table>{cells}</table>"


def _plate_fact(plate: dict | None) -> str:
    if not plate:
        return "full frames"
    if not plate["used"]:
        return f"full frames: {plate['reason']}"
    sizes = ", ".join("×".join(map(str, s)) for s in plate["window_sizes"])
    made = ""
    if "strips_rendered" in plate:
        made = (f"; {plate['strips_rendered']} plate strip(s) of {plate['strips']} rendered, the plates took "
                f"{plate['seconds']:.1f} s" if plate["strips_rendered"] else "; the plate read from the store")
    return f"a plate at {plate['spp']} spp ({plate['reason']}), frames rendered in windows of {sizes}{made}"


def _config_section(manifest: dict) -> str:
    command = " ".join(manifest.get("command") or [])
    resolved = json.dumps(manifest["config"], indent=1)
    return (f"<h2>Config</h2>\n<p>Command: <code>{html.escape(command)}</code></p>\n"
            f"<details><summary>Every value, defaults included (JSON)</summary><pre>{html.escape(resolved)}</pre>"
            f"</details>")


# --- an output root: index.html ---------------------------------------------------------------

@dataclass(frozen=True)
class RunRow:
    """One run under an output root, as the index lists it."""

    name: str  # its folder relative to the root ("demo", "sweep/warp.keys-160-150")
    status: str  # done, reused, failed, incomplete
    duration_s: float | None = None
    warp: str = ""
    thumbnail: str | None = None  # relative to the root
    report: str | None = None  # relative to the root
    error: str = ""


def write_index(out_root: Path) -> Path:
    """``index.html`` listing every run under ``out_root`` (see :func:`scan_runs`)."""
    atomic.write_text(out_root / INDEX, index_html(scan_runs(out_root)))
    return out_root / INDEX


def scan_runs(out_root: Path) -> list[RunRow]:
    """Every run folder under ``out_root`` (one level, or two for sweeps): done where its
    manifest is, incomplete where frames are but no manifest; the last batch's ``index.json``
    adds the status it gave (reused, failed and why), and clips that failed before a folder."""
    batch = _last_batch(out_root)
    rows, seen = [], set()
    for folder in sorted({p.parent for pattern in ("*/manifest.json", "*/*/manifest.json", "*/frames", "*/*/frames")
                          for p in out_root.glob(pattern)}):
        rel = folder.relative_to(out_root).as_posix()
        seen.add(rel)
        rows.append(_run_row(folder, rel, batch.get(rel, {})))
    rows += [RunRow(c["name"], "failed", error=c.get("error") or "") for c in batch.values()
             if c.get("status") == "failed" and (c.get("out_dir") or c["name"]) not in seen]
    return rows


def _last_batch(out_root: Path) -> dict[str, dict]:
    """The last batch's clips by folder; none when there is no ``index.json`` or it is not one."""
    try:
        clips = read_batch(out_root).clips
    except (OSError, ValueError):
        return {}
    return {c.out_dir or c.name: c.model_dump() for c in clips}


def _run_row(folder: Path, rel: str, batch: dict) -> RunRow:
    try:
        manifest = read_summary(folder)
    except FileNotFoundError:
        return RunRow(rel, batch.get("status") if batch.get("status") == "failed" else "incomplete",
                      error=batch.get("error") or "")
    except ValueError as exc:
        return RunRow(rel, "unreadable", error=f"{MANIFEST}: {exc}")
    fr, warp = manifest.frames, manifest.config.warp
    keys = ", ".join(f"{a}→{b}" for a, b in warp.keys or [])
    how = f"{keys} {warp.curve}" if keys else ("DTW" if warp.align_to else "none")
    thumb = _thumbnail(folder, rel, manifest)
    has_report = (folder / REPORT).is_file()
    return RunRow(rel, batch.get("status", "done"), fr.count / fr.video_fps, how, thumb,
                  f"{rel}/{REPORT}" if has_report else None, batch.get("error") or "")


def _thumbnail(folder: Path, rel: str, manifest: RunSummary) -> str | None:
    """The middle frame, relative to the root, if the manifest names one that is a file inside
    the run's folder (a foreign manifest may name anything)."""
    files = manifest.frames.files
    path = safe_relative(files[len(files) // 2].path) if files else None
    if path is None or not path.startswith("frames/"):
        return None
    try:
        atomic.inside(folder, folder / path)
    except ValueError:
        return None
    return f"{rel}/{path}" if (folder / path).is_file() else None


def index_html(runs: list[RunRow]) -> str:
    """The table of runs: thumbnail, name, duration, warp, status, link to the report."""
    rows = []
    for r in runs:
        thumb = (f"<img src=\"{url(r.thumbnail)}\" width=\"240\" loading=\"lazy\" alt=\"{html.escape(r.name)}\">"
                 if r.thumbnail else "")
        name = _link(r.report, r.name) if r.report else html.escape(r.name)
        duration = f"{r.duration_s:.2f} s" if r.duration_s is not None else ""
        status = html.escape(r.status) + (f": {html.escape(r.error)}" if r.error else "")
        rows.append(f"<tr><td>{thumb}</td><td>{name}</td><td class=\"num\">{duration}</td><td>{html.escape(r.warp)}</td>"
                    f"<td class=\"{html.escape(r.status)}\">{status}</td></tr>")
    table = ("<table><tr><th></th><th>run</th><th>duration</th><th>warp</th><th>status</th></tr>\n"
             + "\n".join(rows) + "</table>") if rows else "<p>No runs yet.</p>"
    return _page("Runs", f"<h1>Runs</h1>\n<p class=\"lead\">{len(runs)} under this folder.</p>\n{table}")

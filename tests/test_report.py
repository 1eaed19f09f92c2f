"""report.html and index.html: what they hold, and that a real browser shows them whole.

The browser tests drive Debian's Chromium (``apt-get install chromium``, which the set-up does as
root) through Playwright. Where Chromium is missing they skip, saying so, except in CI
(``$CI`` set), where a missing browser is a failure: these tests must run there.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path
from urllib.parse import unquote

import pytest

from pipeline.cli import main
from pipeline.outputs import pages

CHROMIUM = os.environ.get("MOCAP_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")
# the flags a closed network needs: no background fetches, no first-run or sync traffic
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
DEMO = Path(__file__).resolve().parents[1] / "configs" / "demo.yaml"
SMALL = [
    "--set",
    "render.resolution=[96,48]",
    "--set",
    "render.spp=1",
    "--set",
    "frames.stride=6",
    "--set",
    "outputs.onion_skin.resolution=[96,48]",
    "--set",
    "outputs.onion_skin.spp=1",
]


def render(tmp_path: Path, *args: str) -> int:
    return main(["render", *args, "--out-dir", str(tmp_path / "out"), "--workers", "1", "--no-progress", *SMALL])


@pytest.fixture(scope="module")
def browser():
    """A headless Chromium, or a skip (a failure in CI) saying what is missing."""
    why = None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        why = "Playwright is not installed (pip install -e '.[dev]')"
    if CHROMIUM is None:
        why = "Chromium not found (as root, scripts/setup.sh installs Debian's chromium)"
    if why:
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the browser tests: {why}")
        pytest.skip(why)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def open_page(browser, path: Path):
    """The page at ``path`` loaded, with every console error, page error and failed request."""
    page = browser.new_page(viewport={"width": 1280, "height": 900})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.on("requestfailed", lambda r: problems.append(f"failed request: {r.url}"))
    page.goto(path.as_uri())
    page.wait_for_load_state("networkidle")
    page.evaluate("Promise.all([...document.images].map(i => i.decode().catch(() => null)))")
    return page, problems


def image_sizes(page) -> list[tuple[str, int, int]]:
    return page.evaluate("[...document.images].map(i => [i.getAttribute('src'), i.naturalWidth, i.naturalHeight])")


@pytest.mark.render
def test_a_runs_report_shows_in_a_browser_whole(tmp_path, browser):
    """The demo's report: no console errors, every image decoded, the video as long as the clip,
    and a screenshot (tests/…/report.png, to look at)."""
    assert render(tmp_path) == 0
    run = tmp_path / "out" / "demo"
    manifest = json.loads((run / "manifest.json").read_text())
    assert "report.html" in {o["path"] for o in manifest["outputs"]}
    page, problems = open_page(browser, run / "report.html")
    assert problems == []
    sizes = image_sizes(page)
    shown = {src for src, _, _ in sizes}
    assert {
        "demo.gif",
        "figures/warp_curve.png",
        "figures/joint_speed.png",
        "figures/gait.png",
        "figures/contact_sheet.png",
        "figures/onion_skin.png",
    } <= shown
    assert all(w > 0 and h > 0 for _, w, h in sizes), sizes
    page.wait_for_function("document.querySelector('video').readyState >= 1")
    duration = page.evaluate("document.querySelector('video').duration")
    frames = manifest["frames"]
    assert duration == pytest.approx(frames["count"] / frames["video_fps"], abs=0.5 / frames["video_fps"])
    assert page.locator("table").first.inner_text().count("original") == 2  # the summary: two feet each
    page.screenshot(path=str(tmp_path / "report.png"), full_page=True)
    assert (tmp_path / "report.png").stat().st_size > 50_000


@pytest.mark.render
def test_the_index_lists_every_run_and_links_to_each_report(tmp_path, browser):
    """Two runs into one root, then a batch with a bad config: the index has a row for each run
    (thumbnail, duration, warp, status) and one for the clip that failed, with its reason."""
    assert render(tmp_path) == 0
    assert render(tmp_path, "--warp", "110:100", "--set", "name=later") == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nwarp: {keys: ['400:10']}\n")
    assert render(tmp_path, str(bad), str(DEMO)) == 2  # a batch: the demo is reused, the bad one fails
    page, problems = open_page(browser, tmp_path / "out" / "index.html")
    assert problems == []
    assert all(w > 0 for _, w, _ in image_sizes(page))
    rows = page.locator("tr").all_inner_texts()[1:]
    assert [r.split("\t")[1].strip() for r in rows[:2]] == ["demo", "later"]
    assert "110→100" in rows[1] and "done" in rows[1] and "reused" in rows[0]
    assert any("bad" in r and "failed" in r for r in rows)
    for href in page.eval_on_selector_all("a", "as => as.map(a => a.getAttribute('href'))"):
        assert (tmp_path / "out" / href).is_file(), href


def test_a_still_has_no_video_and_says_why_in_its_report(tmp_path, mocap_dir, variant):
    """A one-frame motion: the report shows the frame where the video would be."""
    assert (
        render(
            tmp_path,
            "--skeleton",
            str(mocap_dir / "nycu_ca2024_lab2/skeleton.asf"),
            "--motion",
            str(mocap_dir / "nycu_ca2024_lab2/IK.amc"),
            "--set",
            "name=still",
        )
        == 0
    )
    text = (tmp_path / "out/still/report.html").read_text()
    assert "<video" not in text and "frames/frame_00000.png" in text


def test_the_index_marks_a_run_without_manifest_incomplete(tmp_path):
    (tmp_path / "half" / "frames").mkdir(parents=True)
    (tmp_path / "index.json").write_text(
        json.dumps({"clips": [{"name": "gone", "status": "failed", "error": "no file"}]})
    )
    rows = pages.scan_runs(tmp_path)
    assert [(r.name, r.status, r.error) for r in rows] == [("half", "incomplete", ""), ("gone", "failed", "no file")]
    page = pages.index_html(rows)
    assert "gone" in page and "no file" in page and "<a " not in page


def test_report_text_is_escaped():
    rows = [{"motion": "<script>", "foot": "left", "contacts": "1"}]
    assert "<script>" not in pages.index_html([pages.RunRow("<script>", "done")])
    from pipeline.outputs.tables import html_table

    table = html_table(rows, ["motion", "foot", "contacts"])
    assert "&lt;script&gt;" in table and '<td class="num">1</td>' in table


FOREIGN = {
    "empty": "{}",
    "list": "[]",
    "zero-fps": json.dumps({"frames": {"count": 3, "video_fps": 0, "files": []}}),
    "not-json": "{",
    "string-keys": json.dumps({"frames": {"count": "x", "video_fps": 30}}),
}


def test_foreign_manifests_in_the_root_are_listed_unreadable_with_the_reason(tmp_path):
    """A sibling's manifest of ``{}``, ``[]``, ``video_fps: 0``, ... made every run into the root
    exit 4 once its own outputs were done; an ``index.json`` with a list for a name likewise."""
    for name, text in FOREIGN.items():
        (tmp_path / name).mkdir()
        (tmp_path / name / "manifest.json").write_text(text)
    (tmp_path / "index.json").write_text(json.dumps({"clips": [{"name": ["a", "list"], "status": "failed"}]}))
    rows = {r.name: r for r in pages.scan_runs(tmp_path)}
    assert set(rows) == set(FOREIGN)
    assert all(r.status == "unreadable" and r.error.startswith("manifest.json: ") for r in rows.values())
    assert "video_fps" in rows["zero-fps"].error and "not JSON" in rows["not-json"].error
    assert "unreadable" in pages.index_html(list(rows.values()))


@pytest.mark.render
def test_a_run_into_a_root_with_foreign_manifests_succeeds(tmp_path):
    for name, text in FOREIGN.items():
        (tmp_path / "out" / name).mkdir(parents=True)
        (tmp_path / "out" / name / "manifest.json").write_text(text)
    (tmp_path / "out" / "index.json").write_text(json.dumps({"clips": [{"name": ["a", "list"]}]}))
    assert render(tmp_path, "--set", "frames.stop=2") == 0
    assert render(tmp_path, str(DEMO), str(DEMO.parent / "preview.yaml"), "--set", "frames.stop=2") == 0  # a batch


def hostile_root(root: Path) -> None:
    """A root holding a run folder whose name is a ``javascript:`` URL and a run whose manifest
    points its thumbnail out of the root."""
    evil = root / "javascript:document.title='PWNED';x"
    (evil / "frames").mkdir(parents=True)
    (evil / "report.html").write_text("<p>a report</p>")
    frame = {"count": 1, "video_fps": 30, "files": [{"path": "frames/frame_00000.png"}]}
    (evil / "manifest.json").write_text(json.dumps({"frames": frame}))
    shutil.copy(
        Path(__file__).parent
        / "goldens"
        / "demo_side_by_side"
        / sorted(p.name for p in (Path(__file__).parent / "goldens" / "demo_side_by_side").glob("*.png"))[0],
        evil / "frames" / "frame_00000.png",
    )
    out = root / "escape"
    out.mkdir()
    (out / "manifest.json").write_text(
        json.dumps({"frames": {"count": 1, "video_fps": 30, "files": [{"path": "../../../../etc/hostname"}]}})
    )


def test_index_links_stay_in_the_root_and_run_no_script(tmp_path):
    hostile_root(tmp_path)
    page = pages.index_html(pages.scan_runs(tmp_path))
    assert 'href="javascript:' not in page and "etc/hostname" not in page
    assert "javascript%3Adocument.title%3D%27PWNED%27%3Bx/report.html" in page


def test_hostile_index_links_in_a_browser(tmp_path, browser):
    """Clicked in Chromium, the ``javascript:`` folder's link opens its report, not a script;
    every link and image resolves to a file inside the root."""
    hostile_root(tmp_path)
    pages.write_index(tmp_path)
    page, problems = open_page(browser, tmp_path / "index.html")
    assert problems == []
    for src, w, _ in image_sizes(page):
        target = (tmp_path / unquote(src)).resolve()
        assert tmp_path.resolve() in target.parents and w > 0, src
    hrefs = page.eval_on_selector_all("a", "as => as.map(a => a.href)")
    assert hrefs and all(h.startswith(tmp_path.resolve().as_uri()) for h in hrefs), hrefs
    page.click("text=javascript:document.title='PWNED';x")
    page.wait_for_load_state()
    assert page.title() != "PWNED" and page.url.endswith("/report.html")

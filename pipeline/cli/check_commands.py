"""Image checks for CI: ``diff`` (two images or folders) and ``check`` (a config's goldens)."""

from __future__ import annotations

from pathlib import Path

import click

from pipeline.cli.render_commands import config_options, load_from_cli

_path = click.Path(path_type=Path)


def _thresholds(fail, failpercent, psnr):
    from pipeline.config.models import Thresholds  # pydantic's models wait until a command runs (fast --help)

    given = {"fail": fail, "failpercent": failpercent, "psnr": psnr}
    return Thresholds(**{k: v for k, v in given.items() if v is not None})


def _print(summary, limit: int = 20) -> None:
    for note in dict.fromkeys(e.note for e in summary.entries if e.note):
        click.echo(f"note: {note}")
    for e in summary.failed[:limit]:
        click.echo(f"FAIL {e.name}: " + "; ".join(e.metrics.reasons))
    if len(summary.failed) > limit:
        click.echo(f"... and {len(summary.failed) - limit} more")
    n = len(summary.entries)
    click.echo(
        f"{n - len(summary.failed)}/{n} images match"
        + (f"; report: {summary.report_dir / 'index.html'}" if summary.report_dir else "")
    )


@click.command()
@click.argument("reference", type=_path)
@click.argument("candidate", type=_path)
@click.option(
    "--fail",
    type=click.FloatRange(min=0, min_open=True, max=1),
    help="Per-pixel error that fails a pixel (default 0.1).",
)
@click.option(
    "--failpercent", type=click.FloatRange(min=0, max=100), help="Largest share of failing pixels, % (default 0.05)."
)
@click.option("--psnr", type=click.FloatRange(min=0), help="Smallest PSNR in dB (default 42).")
@click.option(
    "--report",
    "report_dir",
    type=_path,
    default=Path("diff-report"),
    show_default=True,
    help="Folder for index.html, summary.json and the difference images.",
)
def diff(reference, candidate, fail, failpercent, psnr, report_dir):
    """Compare two images, or two folders of frames matched by name.

    Exit status: 0 all match, 1 some differ (see the report), 2 bad input (a missing file or
    frame, different sizes, an unreadable image).
    """
    from pipeline.checks.report import diff_paths  # a stage's imports wait until its command runs (fast --help)

    summary = diff_paths(reference, candidate, _thresholds(fail, failpercent, psnr), report_dir)
    _print(summary)
    return 0 if summary.passed else 1


@click.command()
@config_options
@click.option(
    "--golden",
    "golden_dir",
    type=click.Path(path_type=Path, file_okay=False),
    required=True,
    help="Folder of goldens; the config's are in <folder>/<name>/.",
)
@click.option(
    "--update",
    is_flag=True,
    help="Rewrite goldens that differ (and create missing ones) after reporting; the same as MOCAP_UPDATE_GOLDENS=1.",
)
@click.option(
    "--report",
    "report_dir",
    type=_path,
    default=None,
    help="Folder for the report (default: outputs/<name>/check-report).",
)
def check(config, sets, data_root, skeleton_file, motion_file, warp_keys, golden_dir, update, report_dir):
    """Render CONFIG's check frames and compare them with its goldens (exit 1 when they differ)."""
    from pipeline.checks.golden import run_check  # a stage's imports wait until its command runs (fast --help)
    from pipeline.checks.update import update_requested

    loaded = load_from_cli(config, sets, data_root, skeleton_file, motion_file, warp_keys)
    report_dir = report_dir or Path("outputs") / loaded.name / "check-report"
    upd = update_requested(update)
    result = run_check(loaded, golden_dir, update=upd, report_dir=report_dir)
    _print(result.summary)
    if result.elsewhere:
        click.echo(f"note: exact pixels are not expected here ({'; '.join(result.elsewhere)}): the thresholds decide")
    for verb, names in (("updated", result.updated), ("created", result.created), ("removed", result.removed)):
        if names:
            click.echo(f"{verb} {len(names)} golden(s) in {result.golden_dir}: {', '.join(names)}")
    return 0 if result.passed or upd else 1

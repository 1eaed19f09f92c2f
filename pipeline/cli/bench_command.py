"""``mocap bench``: speed and memory figures, each against a baseline measured in the same run."""

from __future__ import annotations

import os
import platform
from pathlib import Path

import click

from pipeline.bench.timing import CpuLoad, Result
from pipeline.config.paths import data_root
from pipeline.mocap.demo import demo_paths

CASES = (
    "parse",
    "bvh-parse",
    "fk",
    "warp",
    "export-memory",
    "startup",
    "render",
    "memory",
    "e2e",
    "workers",
    "batch",
    "ray",
)


def _default_pair() -> tuple[Path, Path]:
    """walk_fwd_circle (the issue's reference clip) when the shared data is there, else the demo."""

    data = data_root()
    if data is not None:
        asf, amc = data / "nycu_ca2024_lab3" / "walker.ASF", data / "nycu_ca2024_lab3" / "walk_fwd_circle.AMC"
        if asf.exists() and amc.exists():
            return asf, amc

    return demo_paths()


def _fmt(v: float | None, unit: str) -> str:
    if v is None:
        return "-"
    if unit in ("bone-frames/s",) and v >= 1e5:
        return f"{v / 1e6:.2f} M"
    return f"{v:.3g}"


def print_results(results: list[Result]) -> None:
    click.echo(f"{'case':8s} {'what':52s} {'ours':>10s} {'baseline':>10s} {'ratio':>7s}  {'unit':14s} target")
    for r in results:
        ratio = "-" if r.ratio is None else f"{r.ratio:.2f}x"
        verdict = "" if r.passed is None else ("  ok" if r.passed else "  MISSED")
        click.echo(
            f"{r.case:8s} {r.metric[:52]:52s} {_fmt(r.ours, r.unit):>10s} {_fmt(r.baseline, r.unit):>10s} "
            f"{ratio:>7s}  {r.unit:14s} {r.target}{verdict}"
        )
        if r.note:
            click.echo(f"{'':8s}   {r.note}")


@click.command()
@click.option("--case", "cases", multiple=True, type=click.Choice(CASES), help="Run only these cases (repeatable).")
@click.option("--skeleton", type=click.Path(path_type=Path, dir_okay=False), help="ASF for the motion cases.")
@click.option("--motion", type=click.Path(path_type=Path, dir_okay=False), help="AMC for the motion cases.")
@click.option("--repeat", type=click.IntRange(min=1), default=5, show_default=True, help="Timed rounds per case.")
@click.option(
    "--variant",
    type=click.Choice(["auto", "llvm_ad_rgb", "scalar_rgb"]),
    default="auto",
    show_default=True,
    help="Mitsuba variant for the render cases.",
)
@click.option(
    "--reference-spp",
    type=click.IntRange(min=16),
    default=1024,
    show_default=True,
    help="Samples per pixel of the PSNR reference render.",
)
def bench(
    cases: tuple[str, ...], skeleton: Path | None, motion: Path | None, repeat: int, variant: str, reference_spp: int
) -> None:
    """Measure speed against baselines in the same run; print ratios and targets.

    Cases: parse, fk, warp (motion stages, on walk_fwd_circle when the data root, $MOCAP_DATA, holds it),
    bvh-parse (the largest BVH file under the data root's bvh/, against a per-line reader and bvhio),
    export-memory (peak RSS of exporting a 300 MB AMC made of that clip), startup (mocap --help,
    the pytest plugin and mocap export as whole processes, against plain Python processes),
    render (side-by-side frames of the demo, punch_kick and a walk with a fixed and a follow
    camera: plates vs full frames), memory (1000 frames), e2e (the demo config from scratch, as
    `mocap render`; the median of up to 3 runs, --repeat 1 for one),
    workers (1 vs 2 render processes), batch (8 small clips as one command vs 8
    commands), ray (the ray backend vs the local one on the same batch, after the cluster is up).
    """
    from pipeline.bench import mocap_bench  # a stage's imports wait until its command runs (fast --help)

    if (skeleton is None) != (motion is None):
        raise click.UsageError("give both --skeleton and --motion, or neither")
    asf, amc = (skeleton, motion) if skeleton else _default_pair()
    cases = cases or CASES
    click.echo(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, Python "
        f"{platform.python_version()}"
    )
    click.echo(f"motion:  {amc}")
    results: list[Result] = []
    with CpuLoad() as load:
        if "parse" in cases:
            results.append(mocap_bench.bench_parse(asf, amc, repeat))
        if "bvh-parse" in cases:
            bvh_file = mocap_bench.largest_bvh(data_root())
            if bvh_file is None:
                click.echo("bvh-parse: no BVH files under the data root's bvh/ ($MOCAP_DATA); skipped")
            else:
                results.append(mocap_bench.bench_bvh_parse(bvh_file, repeat))
        if "fk" in cases:
            results.append(mocap_bench.bench_fk(asf, amc, repeat))
        if "warp" in cases:
            results.append(mocap_bench.bench_warp(asf, amc, max(repeat, 9)))
        if "export-memory" in cases:
            results.append(mocap_bench.bench_export_memory(asf, amc))
        if "startup" in cases:
            from pipeline.bench.startup_bench import bench_startup

            results.extend(bench_startup(asf, amc, repeat))
        if {"render", "memory", "e2e", "workers", "batch", "ray"} & set(cases):
            from pipeline.bench import render_bench  # a stage's imports wait until its command runs (fast --help)
            from pipeline.rendering.variant import select_variant

            choice = select_variant(variant)
            click.echo(f"variant: {choice.variant} ({choice.reason})")
        if "render" in cases:
            results.extend(render_bench.bench_render("demo", [], choice, reference_spp=reference_spp, target=True))
            pk = Path(asf).parent.parent / "nycu_ca2022_hw2"
            if (pk / "punch_kick.amc").exists():
                results.extend(
                    render_bench.bench_render(
                        "punch_kick",
                        [
                            f"motion.asf={pk / 'skeleton.asf'}",
                            f"motion.amc={pk / 'punch_kick.amc'}",
                            "warp.keys=['160:150']",
                            "warp.fps=30",
                        ],
                        choice,
                        reference_spp=reference_spp,
                    )
                )
            walk = Path(asf).parent.parent / "cmu_02"
            if (walk / "02_01.amc").exists():
                clip = [f"motion.asf={walk / '02.asf'}", f"motion.amc={walk / '02_01.amc'}", "warp.keys=['120:90']"]
                results.extend(
                    render_bench.bench_render(
                        "walk 02_01 side", [*clip, "camera.preset=side"], choice, reference_spp=reference_spp
                    )
                )
                results.extend(
                    render_bench.bench_render(
                        "walk 02_01 follow", [*clip, "camera.preset=follow"], choice, reference_spp=reference_spp
                    )
                )
        if "memory" in cases:
            results.append(render_bench.bench_memory())
        if "e2e" in cases:
            results.append(render_bench.bench_e2e(choice.variant, runs=min(repeat, 3)))
        if "workers" in cases:
            results.append(render_bench.bench_workers(choice.variant))
        if "batch" in cases:
            results.append(render_bench.bench_batch(choice.variant))
        if "ray" in cases:
            results.append(render_bench.bench_ray(choice.variant))
    print_results(results)
    if load.other is not None:
        click.echo(f"other processes used {100 * load.other:.0f}% of the CPU during the run")

"""Benchmarks of the renderer, each against a baseline measured in the same run.

- ``render``: side-by-side frames at the config's size and spp, end to end (geometry, scene
  update, render, sRGB, labels, PNG write), two ways: in one process using both cores (frame
  after frame, PNGs written in a thread, as the job does) and as the job renders by default
  (one worker process per core, one thread each), in steady state, with plates and windows
  against full frames (the baseline), the plates' one-off cost apart. Seconds per frame, PSNR
  against a 1024-spp full frame, the share of the one-process time outside Mitsuba's render
  call, and the ratio against rebuilding the scene with ``mi.load_dict`` every frame.
- ``memory``: resident memory over 1000 small frames with the update-in-place renderer, beside
  the load_dict baseline over fewer frames.
- ``e2e`` and ``workers``: ``mocap render`` of the demo run as a user runs it (a process of its
  own, which starts its workers as it does for a user), timed and read back from its manifest.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from pipeline.bench.accounting import cpu_split, outside_render_share
from pipeline.bench.timing import Result, parallel_ceiling
from pipeline.checks.compare import compare
from pipeline.colors import linear_to_srgb
from pipeline.config.load import load_config
from pipeline.jobs.plan import make_plan
from pipeline.jobs.workers import FrameFiles, RenderPool
from pipeline.jobs.writer import FrameWriter
from pipeline.outputs.manifest import MANIFEST

CYCLES_PANEL_S = 0.27  # Blender Cycles, same scene, 2 threads, ~42 dB: timed once on another machine (rendering-notes)
TARGET_FPS = 10.0  # side-by-side demo frames with plates, at >= 40 dB
TARGET_PSNR = 40.0


def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    """PSNR in dB of two linear images, compared as sRGB in [0, 1] (the golden checks' metric)."""

    return compare(linear_to_srgb(a), linear_to_srgb(b)).psnr


def _plan(sets: list[str]):
    return make_plan(load_config(None, sets))


def bench_render(
    label: str,
    sets: list[str],
    choice,
    n_frames: int = 24,
    baseline_frames: int = 6,
    reference_spp: int = 1024,
    workers: int = 2,
    target: bool = False,
) -> list[Result]:
    """End-to-end side-by-side frames, in-place updates vs load_dict per frame; and the job's
    ``workers`` processes in steady state on twice the frames, with plates (when the camera
    allows them) against full frames, the plates' one-off cost apart; ``target``: the demo's
    case, also timed at equal quality (:func:`bench_equal_quality`, judged by :data:`TARGET_FPS`)."""
    from pipeline.rendering.views import FrameRenderer  # loads Mitsuba: after the case has chosen the variant

    plan, full_plan = _plan(sets), _plan([*sets, "render.plate=off"])
    frames = np.linspace(0, plan.n_output - 1, n_frames).astype(int)
    fr = FrameRenderer(plan.job)
    fr.frame(int(frames[0]))  # JIT compile (and the plates) outside the timing, one-offs per run
    plate_s = fr.plates.spent.wall
    tmp = Path(tempfile.mkdtemp(prefix="mocap-bench-"))  # the frames' PNGs, written as the job writes them
    try:
        total, inside = _timed_frames(fr.frame, frames, tmp / "one")
        steady = np.linspace(0, plan.n_output - 1, 2 * n_frames).astype(int)
        job_per_frame = _steady_state(plan, choice, steady, workers, tmp)
        full_per_frame = (
            _steady_state(full_plan, choice, steady, workers, tmp) if plan.job.plate.used else job_per_frame
        )
        # baseline: a fresh scene (load_dict) for every frame, same work otherwise
        base = frames[:baseline_frames]
        base_per_frame = _timed_frames(lambda j: FrameRenderer(full_plan.job).frame(j), base, tmp / "base")[0] / len(
            base
        )
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    per_frame = total / len(frames)
    outside = 1.0 - inside / total
    quality = _quality(plan, fr, int(frames[len(frames) // 2]), reference_spp)

    w, h = plan.resolution
    fps, job_fps = 1.0 / per_frame, 1.0 / job_per_frame
    panel_s = per_frame / len(plan.scenes)
    what = f"{label} {w}x{h} side by side, {plan.settings.spp} spp"
    one = Result(
        "render",
        f"{what}, 1 process",
        per_frame,
        base_per_frame,
        "s/frame",
        "-",
        None,
        f"{fps:.2f} frames/s on both cores ({1000 * per_frame:.0f} ms: {100 * outside:.0f}% outside mi.render); "
        f"full frames with load_dict every frame {1000 * base_per_frame:.0f} ms "
        f"({base_per_frame / per_frame:.2f}x slower); Cycles took ~{CYCLES_PANEL_S:.2f} s/panel for 42 dB "
        f"on another machine (the rendering notes; not timed here) vs {panel_s:.3f} s here "
        f"({CYCLES_PANEL_S / panel_s:.1f}x)",
        {
            "fps": fps,
            "outside_share": outside,
            "loaddict_ratio": base_per_frame / per_frame,
            "cycles_ratio": CYCLES_PANEL_S / panel_s,
        },
    )
    plates = plan.job.plate
    how = (
        f"plates ({plates.spp} spp, {plate_s:.1f} s once per clip, {plate_s / plan.n_output * 1000:.0f} ms per "
        f"frame over its {plan.n_output}), windows "
        f"{', '.join('x'.join(map(str, s)) for s in plates.as_dict()['window_sizes'])}"
        if plates.used
        else f"full frames: {plates.reason}"
    )
    job = Result(
        "render",
        f"{what}, as the job",
        job_per_frame,
        full_per_frame,
        "s/frame",
        "-",
        None,
        f"{job_fps:.2f} frames/s with the job's default {workers} worker processes x 1 thread, in steady "
        f"state ({2 * n_frames} frames), {how}; full frames {1 / full_per_frame:.2f} frames/s "
        f"({full_per_frame / job_per_frame:.2f}x); PSNR {quality:.1f} dB vs {reference_spp} spp",
        {"fps": job_fps, "psnr": quality, "full_fps": 1 / full_per_frame, "plate_s": plate_s},
    )
    out = [one, job]
    if target:
        out.append(bench_equal_quality(label, sets, choice, n_frames, reference_spp, workers))
    return out


SPP_LADDER = (2, 4, 6, 8, 12, 16, 24, 32)  # counts multijitter takes as they are


def bench_equal_quality(
    label: str, sets: list[str], choice, n_frames: int = 24, reference_spp: int = 1024, workers: int = 2
) -> Result:
    """Frames per second at equal quality: for plates and for full frames, the fewest samples
    per pixel (of :data:`SPP_LADDER`) whose frames reach :data:`TARGET_PSNR` against
    ``reference_spp`` full frames, on every one of a few frames (the worst counts), and the
    job's steady state at that count. A plate's clean background lifts a frame's PSNR, so it
    needs fewer samples than a full frame for the same quality: the rendering comparison at
    equal error, which the issue's target (frames/s at >= 40 dB) asks for."""
    from pipeline.rendering.views import FrameRenderer  # loads Mitsuba: after the case has chosen the variant

    base = _plan(sets)
    picks = base.n_output * np.array([1, 2]) // 3
    refs = _references(base, picks, reference_spp)
    found = {}
    for mode in ("auto", "off"):
        for spp in SPP_LADDER:
            plan = _plan([*sets, f"render.spp={spp}", f"render.plate={mode}"])
            fr = FrameRenderer(plan.job)
            worst = min(_psnr_of(fr, plan, j, ref) for j, ref in zip(picks, refs))
            if worst >= TARGET_PSNR:
                found[mode] = (plan, spp, worst)
                break
    if len(found) < 2:
        return Result(
            "render",
            f"{label} at >= {TARGET_PSNR:g} dB",
            float("nan"),
            None,
            "frames/s",
            "",
            None,
            f"no sample count up to {SPP_LADDER[-1]} reaches {TARGET_PSNR:g} dB",
        )
    tmp = Path(tempfile.mkdtemp(prefix="mocap-bench-"))
    try:
        steady = np.linspace(0, found["auto"][0].n_output - 1, 2 * n_frames).astype(int)
        fps = {mode: 1.0 / _steady_state(plan, choice, steady, workers, tmp) for mode, (plan, _, _) in found.items()}
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    (_, spp_p, db_p), (_, spp_f, db_f) = found["auto"], found["off"]
    note = (
        f"the fewest spp reaching {TARGET_PSNR:g} dB on frames {', '.join(map(str, picks))} (worst of them): plates "
        f"{spp_p} spp ({db_p:.1f} dB) {fps['auto']:.2f} frames/s, full frames {spp_f} spp ({db_f:.1f} dB) "
        f"{fps['off']:.2f} frames/s ({fps['auto'] / fps['off']:.2f}x at equal quality), as the job, steady state"
    )
    return Result(
        "render",
        f"{label} at >= {TARGET_PSNR:g} dB, plates vs full frames",
        fps["auto"],
        fps["off"],
        "frames/s",
        f">= {TARGET_FPS:g} fps",
        fps["auto"] >= TARGET_FPS,
        note,
        {
            "plate_spp": spp_p,
            "plate_psnr": db_p,
            "full_spp": spp_f,
            "full_psnr": db_f,
            "full_fps": fps["off"],
            "fps": fps["auto"],
        },
    )


def _references(plan, frames, spp: int) -> list[np.ndarray]:
    """Full frames of ``plan`` at ``spp`` (side by side, linear), one per frame of ``frames``."""
    from pipeline.rendering.views import FrameRenderer  # loads Mitsuba: after the case has chosen the variant

    job = dataclasses.replace(plan.job, plate=None, settings=dataclasses.replace(plan.job.settings, spp=spp))
    fr = FrameRenderer(job, denoise=False)
    return [np.concatenate(fr.render_panels(int(j), 987654 + int(j))[0], axis=1) for j in frames]


def _psnr_of(fr, plan, j: int, ref: np.ndarray) -> float:
    """PSNR of frame ``j`` of ``plan`` as ``fr`` (its frame renderer) renders it, against ``ref``."""
    return psnr(np.concatenate(fr.render_panels(int(j), plan.config.render.seed + int(j))[0], axis=1), ref)


def _quality(plan, fr, j: int, reference_spp: int) -> float:
    """PSNR of frame ``j`` as ``fr`` renders it against a ``reference_spp`` full frame."""
    return _psnr_of(fr, plan, j, _references(plan, [j], reference_spp)[0])


def _writer(folder: Path):
    """The job's frame writer (a thread writing each frame's PNG while the next renders) into ``folder``."""

    folder.mkdir(parents=True, exist_ok=True)
    return FrameWriter(FrameFiles(folder, exr=False), "bench", sink=None)


def _timed_frames(render, frames: np.ndarray, folder: Path) -> tuple[float, float]:
    """Wall seconds to make ``render(j)`` (a :class:`~pipeline.rendering.views.Frame`) of every
    frame with its PNG written by the job's writer, and the seconds inside mi.render."""
    writer, inside = _writer(folder), 0.0
    t0 = time.perf_counter()
    for j in frames:
        f = render(int(j))
        inside += f.render.wall
        writer.save(int(j), f.image, None)
    writer.close()
    return time.perf_counter() - t0, inside


def _steady_state(plan, choice, frames: np.ndarray, workers: int, tmp: Path) -> float:
    """Seconds per frame of ``workers`` render processes (one thread each) with this process
    writing the PNGs, as the job does, from the moment every worker has delivered its first
    frame (start-up over, the e2e case measures it) to the last frame. The kernels of every
    window size are compiled first (:func:`_compile_kernels`)."""
    _compile_kernels(plan)

    arrived, writer = [], _writer(tmp / "job")
    with RenderPool(plan, choice, workers, False, [int(j) for j in frames], threads=1) as pool:
        for r in pool.results():
            writer.save(r.task, r.image, None)
            arrived.append(time.perf_counter())
    writer.close()
    n = pool.size
    return (arrived[-1] - arrived[n - 1]) / (len(arrived) - n)


def _compile_kernels(plan) -> None:
    """Render, in this process, a frame of each window size ``plan``'s clip uses: Dr.Jit compiles
    a kernel per film size, once per machine (its disk cache keeps them for every later process),
    so a steady state that met a new size would time a one-off compile."""
    from pipeline.rendering.views import FrameRenderer  # loads Mitsuba: after the case has chosen the variant

    if plan.job.plate is None or not plan.job.plate.used:
        return  # full frames: one size, compiled by each worker's first frame
    fr, seen = FrameRenderer(plan.job), set()
    for j in range(plan.n_output):
        sizes = {(k, *w.at(j)[2:]) for k, w in enumerate(plan.job.plate.windows)}
        if sizes - seen:
            fr.frame(j)
            seen |= sizes


def bench_memory(n_frames: int = 1000, baseline_frames: int = 100) -> Result:
    """Resident memory growth over many frames: update in place vs load_dict per frame."""
    from pipeline.rendering.views import FrameRenderer  # loads Mitsuba: after the case has chosen the variant

    plan = _plan(["render.resolution=[160,90]", "render.spp=1"])
    fr = FrameRenderer(plan.job)
    n = plan.n_output
    for j in range(20):
        fr.frame(j % n)
    rss = []
    for j in range(n_frames):
        fr.frame(j % n)
        if j % 100 == 0 or j == n_frames - 1:
            rss.append(_rss_mb())
    growth = rss[-1] - rss[1] if len(rss) > 2 else rss[-1] - rss[0]
    del fr
    base = []
    for j in range(baseline_frames):
        FrameRenderer(plan.job).frame(j % n)
        if j in (10, baseline_frames - 1):
            base.append(_rss_mb())
    base_growth = (base[-1] - base[0]) * (n_frames - 100) / max(baseline_frames - 11, 1)
    note = (
        f"RSS {rss[1]:.0f} -> {rss[-1]:.0f} MB from frame 100 to {n_frames}; load_dict per frame grew "
        f"{base[-1] - base[0]:.1f} MB over {baseline_frames - 11} frames (~{base_growth:.0f} MB per {n_frames - 100})"
    )
    # no ratio column: both growths are near zero here, and a ratio of two noises means nothing
    return Result(
        "memory",
        f"RSS growth over {n_frames} frames (160x90, 1 spp)",
        growth,
        None,
        "MB",
        "flat (< 10 MB)",
        growth < 10.0,
        note,
        {"baseline_growth": base_growth},
    )


def _cli_render(out: Path, variant: str, sets=(), *args: str) -> tuple[float, dict]:
    """``mocap render`` (the demo with ``sets`` overrides, ``args`` added) as a user runs it, in
    a process of its own (which has not loaded Mitsuba, so its workers start as they do for a
    user): its wall seconds and its manifest."""

    cmd = [
        sys.executable,
        "-m",
        "pipeline",
        "-q",
        "render",
        "--out-dir",
        str(out),
        "--force",
        "--no-progress",
        *[a for s in (f"render.variant={variant}", *sets) for a in ("--set", s)],
        *args,
    ]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {done.stderr.strip()}")
    return wall, json.loads((out / "demo" / MANIFEST).read_text())


def bench_e2e(variant: str, runs: int = 3, sets: tuple[str, ...] = ()) -> Result:
    """``configs/demo.yaml`` at its defaults (``sets`` overrides them, for a quick check of the
    case itself), from scratch, as ``mocap render``, ``runs`` times: wall time and where the
    machine's time went in the median run (by wall time), with the range over the runs (the
    host's speed drifts by several per cent between runs).

    The target, outside rendering <= 10 %, is judged on the stages that are not rendering
    (parse, FK, warp, geometry, encoding, figures): the pipeline's share of the machine's CPU
    time (:func:`~pipeline.bench.accounting.cpu_split`). Mitsuba's scene updates and set-up, and
    idle cores, are printed beside it, as is the strictest reading (each worker's wall time
    outside its ``mi.render`` calls)."""
    out = Path(tempfile.mkdtemp(prefix="mocap-e2e-"))
    try:
        done = sorted(
            (_cli_render(out, variant, sets) for _ in range(runs)), key=lambda r: r[1]["timings_s"]["total_s"]
        )
    finally:
        shutil.rmtree(out, ignore_errors=True)
    wall, m = done[len(done) // 2]
    t, n = m["timings_s"], m["workers"]
    split = cpu_split(t)
    strict, loose = outside_render_share(t, n), outside_render_share(t, n, with_updates=True)
    setup = t.get("worker_setup_s", 0.0) / max(n, 1)
    cpu_s = (os.cpu_count() or 1) * t["total_s"]
    note = (
        f"{m['frames']['count']} frames in {t['total_s']:.1f} s with {n} {m['worker_start']}ed worker(s) "
        f"({t['frames_s'] / max(m['frames']['rendered'], 1):.3f} s/frame); the command took {wall:.1f} s "
        f"(Python start, imports and exit {wall - t['total_s']:.2f} s); "
        f"of the machine's {cpu_s:.1f} CPU-s: render calls {100 * split['render']:.1f}%, Mitsuba's scene updates "
        f"and set-up {100 * split['mitsuba_other']:.1f}%, the pipeline's own stages {100 * split['pipeline']:.1f}% "
        f"(this process {t['cpu_this_process_s']:.1f} CPU-s: plan, encoders, plots; start {t['startup_s']:.2f} s and "
        f"finish {t['finish_s']:.2f} s with the other cores idle), idle {100 * split['idle']:.1f}%; each worker's "
        f"wall time outside mi.render {100 * strict:.0f}%, outside mi.render and the scene updates {100 * loose:.0f}%; "
        f"worker set-up {setup:.2f} s each"
    )
    if runs > 1:

        def span(get, fmt: str = ".0f") -> str:
            vals = sorted(get(r[1]) for r in done)
            return f"{vals[0]:{fmt}}-{vals[-1]:{fmt}}"

        note = (
            f"median of {runs} runs: "
            + note
            + f"; over the runs: {span(lambda m: m['timings_s']['total_s'], '.1f')} s, "
            f"pipeline {span(lambda m: 100 * cpu_split(m['timings_s'])['pipeline'], '.1f')}%, "
            f"outside mi.render {span(lambda m: 100 * outside_render_share(m['timings_s'], m['workers']))}%"
        )
    return Result(
        "e2e",
        f"configs/demo.yaml, {m['frames']['count']} frames",
        t["total_s"],
        None,
        "s",
        "pipeline <= 10% of CPU",
        split["pipeline"] <= 0.10,
        note,
        {
            "split": split,
            "outside": strict,
            "outside_mitsuba": loose,
            "command_s": wall,
            "own_cpu_s": t["cpu_this_process_s"],
            "workers_cpu_s": t["cpu_workers_s"],
        },
    )


def bench_workers(variant: str, frames: int = 60) -> Result:
    """Frames only (no video or figures), 1 vs 2 workers on the same frames, as ``mocap render``."""
    sets = [
        "outputs.video=false",
        "outputs.gif=false",
        "outputs.contact_sheet=false",
        "outputs.onion_skin=false",
        "outputs.warp_curve=false",
        "outputs.joint_speed=false",
        f"frames.stop={frames}",
    ]
    out = Path(tempfile.mkdtemp(prefix="mocap-workers-"))
    runs = {}
    before = parallel_ceiling(2)
    try:
        for label, w, th in (
            ("1 worker x 1 thread", 1, 1),
            ("1 worker x 2 threads", 1, 2),
            ("2 workers x 1 thread", 2, 1),
        ):
            runs[label] = _cli_render(out, variant, sets, "--workers", str(w), "--threads", str(th))[1]["timings_s"][
                "total_s"
            ]
    finally:
        shutil.rmtree(out, ignore_errors=True)
    two = runs["2 workers x 1 thread"]
    one1, one2 = runs["1 worker x 1 thread"], runs["1 worker x 2 threads"]
    ceiling = (before + parallel_ceiling(2)) / 2  # before and after the runs: the host's load varies
    note = (
        f"{frames} frames: "
        + ", ".join(f"{k} {v:.1f} s" for k, v in runs.items())
        + f"; 2 workers are {one1 / two:.2f}x faster than 1 single-thread worker, {one2 / two:.2f}x than 1 worker "
        "using both cores; "
        f"this machine's 2 CPUs do {ceiling:.2f}x the work of one (2 processes of pure-Python arithmetic, before and "
        "after)"
    )
    return Result(
        "workers",
        "2 workers vs 1 (same frames)",
        one1 / two,
        None,
        "x faster",
        ">= 1.6x",
        one1 / two >= 1.6,
        note,
        {"vs_two_threads": one2 / two, "ceiling": ceiling},
    )


BATCH_TARGET = 1.3
BATCH_CONFIG = """name: batch
warp: {{fps: 30}}
render: {{resolution: [320, 96], spp: 2, variant: {variant}}}
frames: {{stop: 16}}
outputs: {{gif: false, onion_skin: false}}
sweep:
  warp.keys: [{keys}]
"""


def bench_batch(variant: str, clips: int = 8) -> Result:
    """A sweep of ``clips`` small clips of the demo (16 frames each) as one ``mocap render``,
    against one command per clip (each paying Python's start, the plan and the workers' start,
    and idling cores at its ends)."""
    keys = ", ".join(f'["{100 + 2 * i}:80"]' for i in range(clips))
    out = Path(tempfile.mkdtemp(prefix="mocap-batch-"))
    try:
        sweep = out / "batch.yaml"
        sweep.write_text(BATCH_CONFIG.format(variant=variant, keys=keys))
        one = _timed_command([str(sweep), "--out-dir", str(out / "one")])
        separate = 0.0
        for i in range(clips):
            separate += _timed_command(
                [
                    str(sweep),
                    "--out-dir",
                    str(out / "sep" / str(i)),
                    "--set",
                    "sweep={}",
                    "--set",
                    f'warp.keys=["{100 + 2 * i}:80"]',
                ]
            )
    finally:
        shutil.rmtree(out, ignore_errors=True)
    ratio = separate / one
    note = f"{clips} clips x 16 frames at 320x96: one command {one:.1f} s, {clips} commands {separate:.1f} s"
    return Result(
        "batch",
        f"{clips} clips as one command vs {clips}",
        ratio,
        None,
        "x faster",
        f">= {BATCH_TARGET:g}x",
        ratio >= BATCH_TARGET,
        note,
        {"one_s": one, "separate_s": separate},
    )


def _timed_command(args: list[str]) -> float:
    """Wall seconds of ``mocap render ARGS`` in a process of its own."""
    cmd = [sys.executable, "-m", "pipeline", "-q", "render", "--force", "--no-progress", *args]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {done.stderr.strip()}")
    return time.perf_counter() - t0


RAY_OVERHEAD_TARGET = 0.10


def bench_ray(variant: str, clips: int = 2, frames: int = 72) -> Result:
    """The same batch (``clips`` clips of ``frames`` frames at 640x180, 4 spp) on the local backend and as
    Ray tasks on an in-process cluster of this machine, once the cluster is up (its start is
    reported beside): Ray's overhead as a share of the local wall time."""
    try:
        import ray  # optional: only this case and --backend ray use it
    except ImportError:
        return Result("ray", "ray vs local backend", float("nan"), None, "", "", None, "ray is not installed")
    from pipeline.config.sweep import expand
    from pipeline.jobs.batch import run_batch

    out = Path(tempfile.mkdtemp(prefix="mocap-ray-"))
    try:
        sweep = out / "batch.yaml"
        keys = ", ".join(f'["{100 + 2 * i}:80"]' for i in range(clips))
        text = BATCH_CONFIG.format(variant=variant, keys=keys).replace("stop: 16", f"stop: {frames}")
        sweep.write_text(text.replace("resolution: [320, 96], spp: 2", "resolution: [640, 180], spp: 4"))
        batch = expand(sweep)
        t0 = time.perf_counter()
        os.environ["RAY_TMPDIR"] = str(out / "ray")  # Ray's public setting for its session folder
        ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
        start = time.perf_counter() - t0
        times = {}
        for backend in ("local", "ray", "local", "ray"):
            t = time.perf_counter()
            result = run_batch(batch, out / backend, force=True, show_progress=False, backend=backend)
            if result.failed:
                raise RuntimeError(f"the {backend} batch failed: {result.failed[0].error}")
            times.setdefault(backend, []).append(time.perf_counter() - t)
        ray.shutdown()
    finally:
        shutil.rmtree(out, ignore_errors=True)
    local, on_ray = min(times["local"]), min(times["ray"])
    overhead = on_ray / local - 1
    note = (
        f"{clips} clips x {frames} frames at 640x180: local {local:.1f} s, ray {on_ray:.1f} s (best of 2 each); "
        f"the cluster took {start:.1f} s to start"
    )
    return Result(
        "ray",
        "ray vs local backend, same batch",
        overhead * 100,
        None,
        "% slower",
        f"<= {RAY_OVERHEAD_TARGET:.0%}",
        overhead <= RAY_OVERHEAD_TARGET,
        note,
        {"local_s": local, "ray_s": on_ray, "start_s": start},
    )

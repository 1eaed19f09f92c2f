"""Benchmarks of the motion stages: AMC and BVH parsing, forward kinematics, warps, export memory.

Each figure is printed beside a simple implementation (:mod:`pipeline.bench.baselines`)
measured in the same run, interleaved round by round.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
import time
from importlib import metadata
from pathlib import Path

import numpy as np

from pipeline.bench.baselines import fk_per_frame, parse_amc_per_line, parse_bvh_per_line
from pipeline.bench.timing import Result, interleaved, median
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap.amc import parse_amc
from pipeline.mocap.asf import read_asf
from pipeline.mocap.bvh import parse_bvh
from pipeline.timewarp.resample import resample
from pipeline.timewarp.timemap import from_keys

PARSE_TARGET_MBS = 45.0
FK_TARGET_BFS = 3e6


def bench_parse(asf: Path, amc: Path, repeat: int = 5) -> Result:
    """Parse throughput in MB/s, ours vs the per-line reader."""
    skel = read_asf(asf)
    data = Path(amc).read_bytes()
    times = interleaved(
        {"ours": lambda: parse_amc(data, skel), "baseline": lambda: parse_amc_per_line(data, skel)},
        repeat=repeat,
    )
    mb = len(data) / 1e6
    ours, base = mb / median(times["ours"]), mb / median(times["baseline"])
    return Result(
        "parse",
        f"AMC parse ({Path(amc).name}, {mb:.1f} MB)",
        ours,
        base,
        "MB/s",
        f">= {PARSE_TARGET_MBS:g} MB/s",
        ours >= PARSE_TARGET_MBS,
    )


def bench_fk(asf: Path, amc: Path, repeat: int = 5, baseline_frames: int = 300) -> Result:
    """FK throughput in bone-frames per second, ours (all frames) vs per-frame matrices.

    The per-frame baseline runs on ``baseline_frames`` evenly spaced frames (its rate does not
    depend on how many).
    """
    skel = read_asf(asf)
    motion = parse_amc(Path(amc).read_bytes(), skel)
    frames = np.linspace(0, motion.n_frames - 1, min(baseline_frames, motion.n_frames)).astype(int)
    times = interleaved(
        {"ours": lambda: forward_kinematics(motion), "baseline": lambda: fk_per_frame(motion, frames)},
        repeat=repeat,
    )
    ours = motion.n_frames * skel.n_bones / median(times["ours"])
    base = len(frames) * skel.n_bones / median(times["baseline"])
    return Result(
        "fk",
        f"FK ({motion.n_frames} frames x {skel.n_bones} bones)",
        ours,
        base,
        "bone-frames/s",
        f">= {FK_TARGET_BFS / 1e6:g} M/s",
        ours >= FK_TARGET_BFS,
    )


def bench_warp(asf: Path, amc: Path, repeat: int = 5) -> Result:
    """Seconds for a smooth two-key warp plus FK of the result, beside FK alone.

    The ratio column is warp / FK (the target: warping costs less than FK itself).
    """

    skel = read_asf(asf)
    motion = parse_amc(Path(amc).read_bytes(), skel)
    n = motion.n_frames
    keys = [(int(0.4 * n), int(0.3 * n)), (int(0.75 * n), int(0.8 * n))]

    def warp_and_fk():
        tm = from_keys(keys, n, curve="smooth")
        return forward_kinematics(resample(motion, tm))

    times = interleaved({"warp+fk": warp_and_fk, "fk": lambda: forward_kinematics(motion)}, repeat=repeat)
    both, fk = median(times["warp+fk"]), median(times["fk"])
    warp = both - fk
    return Result(
        "warp",
        f"warp+FK vs FK ({n} frames, smooth 2-key warp)",
        warp / fk,
        None,
        "warp / FK",
        "< 1",
        warp < fk,
        note=f"warp+FK {1e3 * both:.1f} ms, FK {1e3 * fk:.1f} ms, warp {1e3 * warp:.1f} ms",
    )


EXPORT_MEMORY_TARGET = 3.0  # peak RSS of parse + FK + export, in file sizes


def long_amc(amc: Path, size_mb: float, out: Path) -> Path:
    """An AMC of about ``size_mb`` MB: ``amc``'s frames over and over, renumbered."""

    data = Path(amc).read_bytes()
    first = re.search(rb"(?m)^[ \t]*1[ \t]*\r?$", data)
    header, body = data[: first.start()], data[first.start() :]
    frames = re.split(rb"(?m)^[ \t]*[0-9]+[ \t]*\r?\n", body)[1:]
    with open(out, "wb") as f:
        f.write(header)
        k, written = 1, len(header)
        while written < size_mb * 1e6:
            for frame in frames:
                line = b"%d\n" % k + frame
                f.write(line)
                written += len(line)
                k += 1
    return out


def bench_export_memory(asf: Path, amc: Path, size_mb: float = 300.0) -> Result:
    """Peak RSS of ``mocap export`` (parse, FK, .npz) of a long AMC, in multiples of its size;
    the child's own peak (``wait4``), so nothing this process did counts. The baseline column
    note names the peak of the same command on the original clip (Python, numpy, the imports)."""

    def peak(motion: Path, folder: Path) -> tuple[int, float]:
        t0 = time.perf_counter()
        p = subprocess.Popen(
            [sys.executable, "-m", "pipeline", "-q", "export", str(asf), str(motion), "-o", str(folder / "joints.npz")],
            stderr=subprocess.PIPE,
        )
        _, status, usage = os.wait4(p.pid, 0)
        if status:
            raise RuntimeError(f"mocap export failed: {p.stderr.read().decode(errors='replace')}")
        return usage.ru_maxrss * 1024, time.perf_counter() - t0

    with tempfile.TemporaryDirectory(prefix="mocap-bench-") as tmp:
        folder = Path(tmp)
        big = long_amc(amc, size_mb, folder / "long.amc")
        size = big.stat().st_size
        base, _ = peak(Path(amc), folder)
        rss, seconds = peak(big, folder)
    ratio = rss / size
    return Result(
        "export-memory",
        f"export of a {size / 1e6:.0f} MB AMC (parse, FK, .npz)",
        rss / 1e6,
        None,
        "MB peak",
        f"<= {EXPORT_MEMORY_TARGET:g}x the file",
        ratio <= EXPORT_MEMORY_TARGET,
        note=f"{ratio:.2f}x the file; {seconds:.1f} s; the same command on {Path(amc).name}: {base / 1e6:.0f} MB",
    )


def largest_bvh(root: Path | None) -> Path | None:
    """The largest BVH file under ``root`` (the data root's ``bvh/``), if any."""
    files = sorted((root / "bvh").rglob("*.bvh"), key=lambda p: p.stat().st_size) if root else []
    return files[-1] if files else None


def bench_bvh_parse(path: Path, repeat: int = 5) -> Result:
    """BVH parse throughput in MB/s (file read included): ours vs a per-line reader, and beside
    them the bvhio package (a test and bench dependency), when installed."""
    size_mb = path.stat().st_size / 1e6
    fns = {
        "ours": lambda: parse_bvh(path.read_bytes(), path),
        "baseline": lambda: parse_bvh_per_line(path.read_bytes()),
    }
    times = interleaved(fns, repeat=repeat)
    ours, base = size_mb / median(times["ours"]), size_mb / median(times["baseline"])
    note = "bvhio is not installed (pip install bvhio)"
    try:
        import bvhio  # optional: only this case compares against it
    except ImportError:
        pass
    else:
        peer = interleaved({"bvhio": lambda: bvhio.readAsHierarchy(str(path))}, repeat=min(repeat, 3), warmup=0)
        peer_mbs = size_mb / median(peer["bvhio"])
        note = f"bvhio {metadata.version('bvhio')}: {peer_mbs:.2f} MB/s, {ours / peer_mbs:.0f}x slower than ours"
    return Result(
        "bvh-parse",
        f"BVH parse ({path.name}, {size_mb:.1f} MB)",
        ours,
        base,
        "MB/s",
        f">= {PARSE_TARGET_MBS:g} MB/s",
        ours >= PARSE_TARGET_MBS,
        note,
    )

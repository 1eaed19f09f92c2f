"""Stage 1: reading and writing Acclaim motion capture (ASF skeletons, AMC motions)."""

from pipeline.mocap.amc import parse_amc, read_amc
from pipeline.mocap.amc_writer import format_amc, write_amc
from pipeline.mocap.asf import parse_asf, read_asf
from pipeline.mocap.demo import demo_paths, load_demo
from pipeline.mocap.motion import DEFAULT_FPS, Motion
from pipeline.mocap.skeleton import Skeleton

__all__ = [
    "DEFAULT_FPS",
    "Motion",
    "Skeleton",
    "demo_paths",
    "format_amc",
    "load_demo",
    "parse_amc",
    "parse_asf",
    "read_amc",
    "read_asf",
    "write_amc",
]

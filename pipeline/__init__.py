"""Motion capture to rendered comparison clips.

The Python API mirrors the pipeline's stages::

    import pipeline as mp
    skel = mp.read_asf("02.asf")                 # Skeleton, metres and radians
    motion = mp.read_amc("02_01.amc", skel)      # Motion: channels (F, C), frame_ids, fps
    poses = mp.forward_kinematics(motion)        # Poses: start/end (F, J, 3) m, orientation (F, J, 4)

Importing the package does not import Mitsuba; rendering modules load it when used.
"""

from pipeline.errors import InputError
from pipeline.kinematics import Poses, forward_kinematics, motion_quats
from pipeline.mocap import (
    DEFAULT_FPS,
    Motion,
    Skeleton,
    demo_paths,
    format_amc,
    load_demo,
    parse_amc,
    parse_asf,
    read_amc,
    read_asf,
    write_amc,
)

__version__ = "0.1.0"

__all__ = [
    "DEFAULT_FPS",
    "InputError",
    "Motion",
    "Poses",
    "Skeleton",
    "__version__",
    "demo_paths",
    "forward_kinematics",
    "format_amc",
    "load_demo",
    "motion_quats",
    "parse_amc",
    "parse_asf",
    "read_amc",
    "read_asf",
    "write_amc",
]

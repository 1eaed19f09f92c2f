"""Writing a :class:`~pipeline.mocap.motion.Motion` as an AMC file.

The file is ``:FULLY-SPECIFIED`` and ``:DEGREES``: one frame number line, then one line per
bone that has dofs, in skeleton order, values in each bone's dof order and in the skeleton
file's units (degrees, ASF length units). Values keep nine significant digits, which
reproduces six-digit CMU values exactly and positions to well under a micrometre. Any Acclaim
reader, ours included, loads it with the skeleton the motion was read with.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline import atomic
from pipeline.mocap.motion import Motion


def format_amc(motion: Motion, comment: str | None = None) -> str:
    """AMC text of ``motion`` (see the module docstring for the layout)."""
    skel = motion.skeleton
    scale = np.where(skel.is_angle_channel, 180.0 / np.pi, 1.0 / skel.unit_m)
    values = motion.channels * scale
    lines = []
    if comment:
        lines.extend(f"# {c}" for c in comment.splitlines())
    lines.extend([":FULLY-SPECIFIED", ":DEGREES"])
    bones = [(name, skel.channel_slice(j)) for j, name in enumerate(skel.bone_names) if skel.dofs[j]]
    for f in range(motion.n_frames):
        row = values[f]
        lines.append(str(int(motion.frame_ids[f])))
        for name, sl in bones:
            lines.append(name + " " + " ".join(f"{v:.9g}" for v in row[sl]))
    return "\n".join(lines) + "\n"


def write_amc(motion: Motion, path: str | Path, comment: str | None = None) -> Path:
    """Write ``motion`` to ``path`` atomically; returns the path."""
    path = Path(path)
    atomic.write_text(path, format_amc(motion, comment))
    return path

"""Checks of capsule meshes shared by the geometry and real-data tests."""

from __future__ import annotations

import numpy as np

from pipeline.geometry.capsules import CapsuleRig, inradius


def open_rims(rig: CapsuleRig) -> list[tuple[int, int, np.ndarray]]:
    """``(capsule, end, vertex indices)`` of every open capsule end, from the templates' layout."""
    out, base, c = [], 0, 0
    for t, n in rig.shapes:
        for _ in range(n):
            for which in (0, 1):
                if not rig.caps[c, which]:
                    local = np.flatnonzero((t.end == which) & (np.abs(t.normal[:, 2]) < 1e-12))
                    out.append((c, which, base + local))
            base += t.n_vertices
            c += 1
    return out


def assert_open_ends_buried(rig: CapsuleRig, poses, pos: np.ndarray) -> int:
    """Every open capsule end's rim (in ``pos`` (F, V, 3), the mesh of ``poses``) lies inside the
    mesh of a joint sphere at that end, in every frame; returns how many ends were checked."""
    inner = inradius(rig.sphere)
    centres = poses.end[:, rig.joints]  # (F, S, 3)
    rims = open_rims(rig)
    for c, which, idx in rims:
        bone = int(rig.bones[c])
        point = (poses.start if which == 0 else poses.end)[:, bone]  # (F, 3)
        here = np.flatnonzero(np.linalg.norm(centres - point[:, None], axis=-1).max(axis=0) < 1e-9)
        assert len(here), f"the open end {which} of bone {bone} has no joint sphere"
        assert len(idx) == rig.segments, f"bone {bone}: an open end is one ring of {rig.segments}"
        depth = np.linalg.norm(pos[:, idx] - point[:, None], axis=-1)
        assert depth.max() < inner * rig.joint_radii[here].max(), f"bone {bone}'s rim sticks out of its joint"
    return len(rims)

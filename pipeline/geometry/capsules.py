"""Capsule meshes of skeletons: one triangle mesh per skeleton, fixed topology, vectorised.

Every bone with a length becomes a capsule (a cylinder closed by two hemispheres) from its start
to its end; every joint where bones meet gets a sphere a little larger than the capsules there,
and so does the root. Zero-length bones add nothing (their joint is their parent's sphere).
Capsules of different radii meet inside the larger cap or the joint sphere, so there are no
cracks.

A capsule's frame is carried by its bone: ``D`` runs along the bone and ``U``, ``V`` are the
bone's world rotation applied to two fixed perpendiculars of its rest direction, so no frame
degenerates (a bone pointing straight up or down included) and the tessellation turns with the
bone instead of flipping. Normals are analytic (the unit offset from the axis), so shading is
smooth. Vertex and face counts depend only on the skeleton, so a renderer updates positions and
normals in place.

Template: a unit capsule with ``segments`` vertices around and ``rings`` rings per hemisphere,
``2 + 2 * rings * segments`` vertices. The default 16 x 6 (194 vertices) is smooth at video
sizes with analytic normals, and halves the per-frame update of 24 x 8 (6.7 vs 12.3 ms per
skeleton with its acceleration structure rebuild) at the same render time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeline.kinematics.fk import Poses
from pipeline.mocap.skeleton import Skeleton


@dataclass(frozen=True)
class Template:
    """A unit shape: ``normal`` (V, 3) in the local frame (U, V, D), ``end`` (V,) 0 or 1 (which
    end of the axis the vertex hangs off), ``faces`` (T, 3) uint32, counter-clockwise outside."""

    normal: NDArray[np.float64]
    end: NDArray[np.float64]
    faces: NDArray[np.uint32]

    @property
    def n_vertices(self) -> int:
        return len(self.normal)


def capsule_template(segments: int = 24, rings: int = 8, cylinder: bool = True) -> Template:
    """A unit capsule along +z (from end 0 to end 1); ``cylinder=False`` gives a unit sphere."""
    if segments < 3 or rings < 1:
        raise ValueError("a capsule needs at least 3 segments and 1 ring per hemisphere")
    alpha = 2.0 * np.pi * np.arange(segments) / segments
    # ring latitudes from the bottom pole up; a capsule repeats the equator at its top end
    bottom = -np.pi / 2 + (np.pi / 2) * np.arange(1, rings + 1) / rings  # ... up to 0
    top = (np.pi / 2) * np.arange(0 if cylinder else 1, rings) / rings  # (0,) ... below the pole
    lats = np.concatenate([bottom, top])
    ring_end = np.concatenate([np.zeros(rings), np.full(len(top), 1.0 if cylinder else 0.0)])
    cos_lat, sin_lat = np.cos(lats)[:, None], np.sin(lats)[:, None]
    ring_normals = np.stack(
        [cos_lat * np.cos(alpha), cos_lat * np.sin(alpha), np.repeat(sin_lat, segments, axis=1)], axis=-1
    ).reshape(-1, 3)
    normals = np.concatenate([[[0.0, 0.0, -1.0]], ring_normals, [[0.0, 0.0, 1.0]]])
    end = np.concatenate([[0.0], np.repeat(ring_end, segments), [1.0 if cylinder else 0.0]])

    i = np.arange(segments)
    nxt = (i + 1) % segments
    ring = lambda r: 1 + r * segments + i  # noqa: E731 - vertex indices of ring r
    pole_top = len(normals) - 1
    faces = [np.stack([np.zeros(segments, dtype=int), ring(0)[nxt], ring(0)], axis=1)]  # bottom fan
    for r in range(len(lats) - 1):
        a, b = ring(r), ring(r + 1)
        faces += [np.stack([a, a[nxt], b[nxt]], axis=1), np.stack([a, b[nxt], b], axis=1)]
    last = ring(len(lats) - 1)
    faces.append(np.stack([last, last[nxt], np.full(segments, pole_top)], axis=1))  # top fan
    return Template(normals, end, np.concatenate(faces).astype(np.uint32))


def _perpendicular(d: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit vector perpendicular to each unit ``d`` ``(..., 3)`` (Duff et al. 2017, no branches
    that can degenerate)."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    sign = np.where(z >= 0.0, 1.0, -1.0)
    a = -1.0 / (sign + z)
    b = x * y * a
    return np.stack([1.0 + sign * x * x * a, sign * b, -sign * x], -1)


@dataclass(frozen=True)
class CapsuleRig:
    """Which capsules and spheres make one skeleton's mesh.

    Attributes
    ----------
    bones : (B,) int64
        Bone of each capsule (bones with a rest length > 0).
    radii : (B,) float64
        Capsule radii, metres.
    rest_u, rest_v : (B, 3) float64
        Unit perpendiculars of each capsule's rest direction (carried by the bone's rotation).
    joints : (S,) int64
        Bone whose end each sphere sits at (0: the root position).
    joint_radii : (S,) float64
    faces : (T, 3) uint32
        The whole mesh's triangles (capsules first, then spheres).
    """

    bones: NDArray[np.int64]
    radii: NDArray[np.float64]
    rest_u: NDArray[np.float64]
    rest_v: NDArray[np.float64]
    joints: NDArray[np.int64]
    joint_radii: NDArray[np.float64]
    capsule: Template
    sphere: Template
    faces: NDArray[np.uint32]

    @property
    def n_vertices(self) -> int:
        return len(self.bones) * self.capsule.n_vertices + len(self.joints) * self.sphere.n_vertices


def build_rig(
    skeleton: Skeleton,
    radii: NDArray[np.float64],
    joint_scale: float = 1.15,
    segments: int = 16,
    rings: int = 6,
) -> CapsuleRig:
    """The mesh layout of ``skeleton`` with per-bone ``radii`` (J,) in metres.

    ``joint_scale`` sizes each joint sphere relative to the largest capsule meeting there;
    0 leaves the joints to the capsules' own round ends.
    """
    radii = np.asarray(radii, dtype=np.float64)
    bones = np.flatnonzero(skeleton.lengths_m > 0)
    bones = bones[bones > 0]
    d = skeleton.directions[bones]
    u = _perpendicular(d)
    v = np.cross(d, u)
    joints, joint_r = [], []
    if joint_scale > 0:
        for j in range(skeleton.n_bones):
            if j > 0 and skeleton.lengths_m[j] == 0:
                continue  # no capsule of its own; its joint is its parent's
            kids = _visible_children(skeleton, j)
            if not kids:
                continue  # a tip: the capsule's round end is the joint
            meeting = kids + ([j] if j > 0 else [])
            joints.append(j)
            joint_r.append(joint_scale * max(radii[k] for k in meeting))
    capsule = capsule_template(segments, rings)
    sphere = capsule_template(segments, rings, cylinder=False)
    faces = [capsule.faces + i * capsule.n_vertices for i in range(len(bones))]
    base = len(bones) * capsule.n_vertices
    faces += [sphere.faces + base + i * sphere.n_vertices for i in range(len(joints))]
    faces = np.concatenate(faces).astype(np.uint32) if faces else np.zeros((0, 3), np.uint32)
    return CapsuleRig(bones, radii[bones], u, v, np.array(joints, dtype=np.int64), np.array(joint_r), capsule, sphere, faces)


def _visible_children(skeleton: Skeleton, j: int) -> list[int]:
    """Children of ``j``, looking through zero-length bones (which add no capsule)."""
    out = []
    for k in skeleton.children[j]:
        if skeleton.lengths_m[k] > 0:
            out.append(k)
        else:
            out.extend(_visible_children(skeleton, k))
    return out


def rig_mesh(rig: CapsuleRig, poses: Poses) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """Vertex positions and unit normals ``(F, V, 3)`` float32 for every frame of ``poses``."""
    start = poses.start[:, rig.bones]  # (F, B, 3)
    end = poses.end[:, rig.bones]
    axis = end - start
    length = np.linalg.norm(axis, axis=-1, keepdims=True)
    rot = poses.rotation[:, rig.bones]  # (F, B, 3, 3)
    u = np.einsum("fbij,bj->fbi", rot, rig.rest_u)
    v = np.einsum("fbij,bj->fbi", rot, rig.rest_v)
    d = np.where(length > 1e-12, axis / np.maximum(length, 1e-300), np.einsum("fbij,bj->fbi", rot, np.cross(rig.rest_u, rig.rest_v)))
    t = rig.capsule
    n = (t.normal[None, None, :, 0, None] * u[:, :, None] + t.normal[None, None, :, 1, None] * v[:, :, None]
         + t.normal[None, None, :, 2, None] * d[:, :, None])  # (F, B, Vc, 3)
    pos = start[:, :, None] + rig.radii[None, :, None, None] * n + (t.end[None, None, :, None] * length[:, :, None]) * d[:, :, None]

    s = rig.sphere
    centre = poses.end[:, rig.joints]  # the root's end is its position
    spos = centre[:, :, None] + rig.joint_radii[None, :, None, None] * s.normal[None, None]
    snrm = np.broadcast_to(s.normal[None, None], spos.shape)
    f = poses.n_frames
    positions = np.concatenate([pos.reshape(f, -1, 3), spos.reshape(f, -1, 3)], axis=1)
    normals = np.concatenate([n.reshape(f, -1, 3), snrm.reshape(f, -1, 3)], axis=1)
    return positions.astype(np.float32), normals.astype(np.float32)


def mesh_bounds(rig: CapsuleRig, poses: Poses) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(lo, hi)`` (3,) corners of the box holding the mesh in every frame (without building it)."""
    pts = np.concatenate([poses.start[:, rig.bones], poses.end[:, rig.bones]], axis=1)
    r = np.concatenate([rig.radii, rig.radii])
    if len(rig.joints):
        pts = np.concatenate([pts, poses.end[:, rig.joints]], axis=1)
        r = np.concatenate([r, rig.joint_radii])
    lo = (pts - r[None, :, None]).min(axis=(0, 1))
    hi = (pts + r[None, :, None]).max(axis=(0, 1))
    return lo, hi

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
sizes with analytic normals, and about halves the per-frame update (the acceleration structure
is rebuilt over every triangle) of 24 x 8 at the same render time.

A capsule end that lies inside a joint sphere is never seen on an opaque figure, so an opaque rig
leaves it open (an open tube end, or a tube with one cap at a tip): the demo's mesh drops from
17 728 to 9 456 triangles and its acceleration-structure rebuild with it, for the same picture.
A see-through rig (overlay, transparent onion skin) keeps every cap, since the inside shows.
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


def capsule_template(
    segments: int = 24, rings: int = 8, cylinder: bool = True, caps: tuple[bool, bool] = (True, True)
) -> Template:
    """A unit capsule along +z (from end 0 to end 1); ``cylinder=False`` gives a unit sphere.

    ``caps`` says which ends of a capsule get their hemisphere; an end without one is an open rim
    of ``segments`` vertices on the end's circle (for ends buried in a joint sphere).
    """
    if segments < 3 or rings < 1:
        raise ValueError("a capsule needs at least 3 segments and 1 ring per hemisphere")
    cap0, cap1 = (True, True) if not cylinder else (bool(caps[0]), bool(caps[1]))
    alpha = 2.0 * np.pi * np.arange(segments) / segments
    # ring latitudes from the bottom pole up; a capsule repeats the equator at its top end
    bottom = -np.pi / 2 + (np.pi / 2) * np.arange(1, rings + 1) / rings if cap0 else np.zeros(1)  # ... up to 0
    if not cylinder:
        top = (np.pi / 2) * np.arange(1, rings) / rings  # below the pole
    else:
        top = (np.pi / 2) * np.arange(0, rings) / rings if cap1 else np.zeros(1)  # (0,) ... below the pole
    lats = np.concatenate([bottom, top])
    ring_end = np.concatenate([np.zeros(len(bottom)), np.full(len(top), 1.0 if cylinder else 0.0)])
    cos_lat, sin_lat = np.cos(lats)[:, None], np.sin(lats)[:, None]
    ring_normals = np.stack(
        [cos_lat * np.cos(alpha), cos_lat * np.sin(alpha), np.repeat(sin_lat, segments, axis=1)], axis=-1
    ).reshape(-1, 3)
    first = 1 if cap0 else 0  # index of ring 0's first vertex (after the bottom pole)
    normals = [ring_normals]
    end = [np.repeat(ring_end, segments)]
    if cap0:
        normals.insert(0, [[0.0, 0.0, -1.0]])
        end.insert(0, [0.0])
    if cap1:
        normals.append([[0.0, 0.0, 1.0]])
        end.append([1.0 if cylinder else 0.0])
    normals, end = np.concatenate(normals), np.concatenate(end)

    i = np.arange(segments)
    nxt = (i + 1) % segments
    ring = lambda r: first + r * segments + i  # noqa: E731 - vertex indices of ring r
    faces = []
    if cap0:
        faces.append(np.stack([np.zeros(segments, dtype=int), ring(0)[nxt], ring(0)], axis=1))  # bottom fan
    for r in range(len(lats) - 1):
        a, b = ring(r), ring(r + 1)
        faces += [np.stack([a, a[nxt], b[nxt]], axis=1), np.stack([a, b[nxt], b], axis=1)]
    if cap1:
        last = ring(len(lats) - 1)
        faces.append(np.stack([last, last[nxt], np.full(segments, len(normals) - 1)], axis=1))  # top fan
    return Template(normals, end, np.concatenate(faces).astype(np.uint32))


def inradius(t: Template) -> float:
    """Distance from the centre of unit sphere template ``t`` to its nearest face: a point closer
    than this times the sphere's radius is inside the mesh (the mesh is convex: its vertices lie
    on the sphere and each ring-to-ring quad is a planar trapezoid)."""
    tri = t.normal[t.faces]  # a sphere's vertices are its normals
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    return float(np.min(np.abs(np.einsum("ij,ij->i", n, tri[:, 0])) / np.linalg.norm(n, axis=1)))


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
        Bone of each capsule (bones with a rest length > 0), grouped by shape (see ``shapes``).
    radii : (B,) float64
        Capsule radii, metres.
    rest_u, rest_v : (B, 3) float64
        Unit perpendiculars of each capsule's rest direction (carried by the bone's rotation).
    caps : (B, 2) bool
        Whether each capsule's start and end are closed (False: open, inside a joint sphere).
    joints : (S,) int64
        Bone whose end each sphere sits at (0: the root position).
    joint_radii : (S,) float64
    segments, rings : int
        Tessellation: vertices around, rings per hemisphere.
    shapes : tuple of (Template, int)
        The capsules' templates in mesh order, each with how many consecutive ``bones`` use it.
    sphere : Template
    faces : (T, 3) uint32
        The whole mesh's triangles (capsules first, then spheres).
    """

    bones: NDArray[np.int64]
    radii: NDArray[np.float64]
    rest_u: NDArray[np.float64]
    rest_v: NDArray[np.float64]
    caps: NDArray[np.bool_]
    joints: NDArray[np.int64]
    joint_radii: NDArray[np.float64]
    segments: int
    rings: int
    shapes: tuple[tuple[Template, int], ...]
    sphere: Template
    faces: NDArray[np.uint32]

    @property
    def n_capsule_vertices(self) -> int:
        return sum(t.n_vertices * n for t, n in self.shapes)

    @property
    def n_vertices(self) -> int:
        return self.n_capsule_vertices + len(self.joints) * self.sphere.n_vertices

    @property
    def vertex_capsule(self) -> NDArray[np.int64]:
        """``(n_capsule_vertices,)`` index into ``bones`` of the capsule each vertex belongs to."""
        out, b = [], 0
        for t, n in self.shapes:
            out.append(np.repeat(np.arange(b, b + n), t.n_vertices))
            b += n
        return np.concatenate(out) if out else np.zeros(0, np.int64)

    @property
    def see_through(self) -> bool:
        """Every capsule closed: the mesh may be drawn see-through."""
        return bool(self.caps.all())

    def closed(self) -> CapsuleRig:
        """The same rig with every capsule end closed (for see-through figures)."""
        if self.see_through:
            return self
        return _assemble(
            self.bones,
            self.radii,
            self.rest_u,
            self.rest_v,
            np.ones_like(self.caps),
            self.joints,
            self.joint_radii,
            self.segments,
            self.rings,
        )


def build_rig(
    skeleton: Skeleton,
    radii: NDArray[np.float64],
    joint_scale: float = 1.15,
    segments: int = 16,
    rings: int = 6,
    see_through: bool = False,
) -> CapsuleRig:
    """The mesh layout of ``skeleton`` with per-bone ``radii`` (J,) in metres.

    ``joint_scale`` sizes each joint sphere relative to the largest capsule meeting there;
    0 leaves the joints to the capsules' own round ends. Unless the rig is to be drawn
    ``see_through``, capsule ends buried in a joint sphere (its mesh, not only the ideal
    sphere, around the end's whole rim) are left open.
    """
    radii = np.asarray(radii, dtype=np.float64)
    bones = np.flatnonzero(skeleton.lengths_m > 0)
    bones = bones[bones > 0]
    slot = {int(b): i for i, b in enumerate(bones)}
    d = skeleton.directions[bones]
    u = _perpendicular(d)
    v = np.cross(d, u)
    caps = np.ones((len(bones), 2), dtype=bool)
    inner = inradius(capsule_template(segments, rings, cylinder=False))
    joints, joint_r = [], []
    if joint_scale > 0:
        for j in range(skeleton.n_bones):
            if j > 0 and skeleton.lengths_m[j] == 0:
                continue  # no capsule of its own; its joint is its parent's
            kids = _visible_children(skeleton, j)
            if not kids:
                continue  # a tip: the capsule's round end is the joint
            meeting = kids + ([j] if j > 0 else [])
            r = joint_scale * max(radii[k] for k in meeting)
            joints.append(j)
            joint_r.append(r)
            if not see_through:
                for k in kids:  # these capsules start at the sphere
                    caps[slot[k], 0] = radii[k] >= r * inner
                if j > 0:
                    caps[slot[j], 1] = radii[j] >= r * inner
    return _assemble(
        bones, radii[bones], u, v, caps, np.array(joints, dtype=np.int64), np.array(joint_r), segments, rings
    )


def _assemble(bones, radii, u, v, caps, joints, joint_r, segments: int, rings: int) -> CapsuleRig:
    """A rig with its capsules grouped by which ends are closed, and its faces."""
    kinds = [(True, True), (False, True), (True, False), (False, False)]
    code = [kinds.index((bool(a), bool(b))) for a, b in caps]
    order = np.argsort(code, kind="stable").astype(np.int64)
    shapes = tuple((capsule_template(segments, rings, caps=k), code.count(i)) for i, k in enumerate(kinds) if i in code)
    sphere = capsule_template(segments, rings, cylinder=False)
    faces, base = [], 0
    for t, n in shapes:
        faces += [t.faces + base + i * t.n_vertices for i in range(n)]
        base += n * t.n_vertices
    faces += [sphere.faces + base + i * sphere.n_vertices for i in range(len(joints))]
    faces = np.concatenate(faces).astype(np.uint32) if faces else np.zeros((0, 3), np.uint32)
    return CapsuleRig(
        np.asarray(bones)[order],
        np.asarray(radii)[order],
        u[order],
        v[order],
        caps[order],
        joints,
        joint_r,
        segments,
        rings,
        shapes,
        sphere,
        faces,
    )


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
    d = np.where(
        length > 1e-12,
        axis / np.maximum(length, 1e-300),
        np.einsum("fbij,bj->fbi", rot, np.cross(rig.rest_u, rig.rest_v)),
    )
    parts, normals, b = [], [], 0
    for t, count in rig.shapes:
        g = slice(b, b + count)
        b += count
        n = (
            t.normal[None, None, :, 0, None] * u[:, g, None]
            + t.normal[None, None, :, 1, None] * v[:, g, None]
            + t.normal[None, None, :, 2, None] * d[:, g, None]
        )  # (F, count, Vt, 3)
        parts.append(
            start[:, g, None]
            + rig.radii[None, g, None, None] * n
            + (t.end[None, None, :, None] * length[:, g, None]) * d[:, g, None]
        )
        normals.append(n)

    s = rig.sphere
    centre = poses.end[:, rig.joints]  # the root's end is its position
    spos = centre[:, :, None] + rig.joint_radii[None, :, None, None] * s.normal[None, None]
    snrm = np.broadcast_to(s.normal[None, None], spos.shape)
    f = poses.n_frames
    positions = np.concatenate([p.reshape(f, -1, 3) for p in parts] + [spos.reshape(f, -1, 3)], axis=1)
    normals = np.concatenate([n.reshape(f, -1, 3) for n in normals] + [snrm.reshape(f, -1, 3)], axis=1)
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

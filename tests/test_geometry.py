"""Capsule meshes: on the surface, outward, closed, fixed topology, no degenerate frames."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from asf_text import amc, asf, bone
from mesh_checks import assert_open_ends_buried

from pipeline.geometry.capsules import build_rig, capsule_template, inradius, mesh_bounds, rig_mesh
from pipeline.geometry.radii import bone_radii, standing_height
from pipeline.kinematics.fk import forward_kinematics
from pipeline.mocap import load_demo
from pipeline.mocap.amc import parse_amc
from pipeline.mocap.asf import parse_asf


def _segment_distance(p, a, b):
    ab = b - a
    t = np.clip(np.einsum("...i,...i", p - a, ab) / np.maximum(np.einsum("...i,...i", ab, ab), 1e-300), 0, 1)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1), closest


@pytest.fixture(scope="module")
def demo_mesh():
    skel, motion = load_demo()
    poses = forward_kinematics(motion)[[0, 100, 200]]
    rig = build_rig(skel, bone_radii(skel))
    pos, nrm = rig_mesh(rig, poses)
    return rig, poses, pos.astype(np.float64), nrm.astype(np.float64)


def test_every_vertex_is_on_its_capsule_or_sphere_and_normals_point_out(demo_mesh):
    rig, poses, pos, nrm = demo_mesh
    owner = rig.vertex_capsule  # index into rig.bones of each capsule vertex
    n_caps = rig.n_capsule_vertices
    caps, cn = pos[:, :n_caps], nrm[:, :n_caps]
    a = poses.start[:, rig.bones[owner]]
    b = poses.end[:, rig.bones[owner]]
    dist, closest = _segment_distance(caps, a, b)
    np.testing.assert_allclose(dist, np.broadcast_to(rig.radii[owner][None], dist.shape), atol=2e-6)
    np.testing.assert_allclose(np.linalg.norm(cn, axis=-1), 1.0, atol=1e-6)
    outward = (caps - closest) / rig.radii[owner][None, :, None]
    np.testing.assert_allclose(cn, outward, atol=5e-6)

    ns = rig.sphere.n_vertices
    spheres = pos[:, n_caps:].reshape(3, len(rig.joints), ns, 3)
    centres = poses.end[:, rig.joints][:, :, None]
    r = np.linalg.norm(spheres - centres, axis=-1)
    np.testing.assert_allclose(r, np.broadcast_to(rig.joint_radii[None, :, None], r.shape), atol=2e-6)


def test_open_capsule_ends_are_buried_inside_a_joint_sphere_mesh(demo_mesh):
    """An opaque rig leaves a capsule end open only where the joint sphere's mesh (not only the
    ideal sphere) holds the end's whole rim, in every frame; tips stay closed."""
    rig, poses, pos, _ = demo_mesh
    assert not rig.see_through and (~rig.caps).sum() > len(rig.bones)  # most ends are open
    assert 0.95 < inradius(rig.sphere) < 1.0
    assert assert_open_ends_buried(rig, poses, pos) == (~rig.caps).sum()
    tips = [c for c, b in enumerate(rig.bones) if b not in set(rig.joints.tolist())]
    assert tips and all(rig.caps[c, 1] for c in tips)  # nothing to hide a tip's end


def test_see_through_rig_is_closed_everywhere():
    skel, _ = load_demo()
    radii = bone_radii(skel)
    opaque, clear = build_rig(skel, radii), build_rig(skel, radii, see_through=True)
    assert clear.see_through and clear.caps.all() and not opaque.see_through
    closed = opaque.closed()
    assert closed.see_through and len(closed.faces) == len(clear.faces) > 1.5 * len(opaque.faces)
    assert sorted(closed.bones.tolist()) == sorted(opaque.bones.tolist())
    # a sphere whose mesh cannot hide the end stays beside a closed end: here every bone as thick
    # as every other, the spheres 1 % larger (their mesh reaches only 97 % of the radius)
    same = np.full(skel.n_bones, 0.03)
    assert build_rig(skel, same, joint_scale=1.01).caps.all()
    buried = build_rig(skel, same, joint_scale=1.05)
    tips = ~np.isin(buried.bones, buried.joints)
    assert not buried.caps[:, 0].any() and (buried.caps[:, 1] == tips).all()  # only the tips' ends closed

    assert build_rig(skel, radii, joint_scale=0).caps.all()


def test_topology_is_fixed_and_faces_wind_outward(demo_mesh):
    rig, poses, pos, nrm = demo_mesh
    assert pos.shape == (3, rig.n_vertices, 3) and nrm.shape == pos.shape
    assert rig.faces.max() == rig.n_vertices - 1 and rig.faces.dtype == np.uint32
    for f in range(3):
        tri = pos[f][rig.faces]
        cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        assert np.all(np.linalg.norm(cross, axis=1) > 0)  # no degenerate triangles
        assert np.all(np.einsum("ij,ij->i", cross, nrm[f][rig.faces].mean(axis=1)) > 0)


@pytest.mark.parametrize("cylinder", [True, False])
def test_templates_are_closed_surfaces(cylinder):
    t = capsule_template(16, 6, cylinder)
    assert t.n_vertices == 2 + (2 * 6 if cylinder else 2 * 6 - 1) * 16
    edges = _edge_uses(t)
    assert set(edges.values()) == {2}  # every edge shared by exactly two triangles: watertight
    euler = t.n_vertices - len(edges) + len(t.faces)
    assert euler == 2  # a sphere's topology, no holes


@pytest.mark.parametrize("caps", [(False, True), (True, False), (False, False)])
def test_open_ended_templates_have_one_rim_per_open_end(caps):
    t = capsule_template(16, 6, caps=caps)
    edges = _edge_uses(t)
    rim = [e for e, n in edges.items() if n == 1]
    assert len(rim) == 16 * caps.count(False) and set(edges.values()) <= {1, 2}
    rim_vertices = np.unique(np.array(rim))
    np.testing.assert_allclose(t.normal[rim_vertices, 2], 0.0, atol=1e-12)  # on the end's circle
    assert set(t.end[rim_vertices]) == {float(k) for k, closed in enumerate(caps) if not closed}
    full = capsule_template(16, 6)
    assert t.n_vertices == full.n_vertices - (16 * 6 - 16 + 1) * caps.count(False)


def _edge_uses(t) -> Counter:
    edges = Counter()
    for a, b, c in t.faces:
        for e in ((a, b), (b, c), (c, a)):
            edges[tuple(sorted(e))] += 1
    return edges


def test_joints_are_covered_by_spheres_at_least_as_thick_as_their_bones():
    skel, _ = load_demo()
    radii = bone_radii(skel)
    rig = build_rig(skel, radii, joint_scale=1.15)
    for j, r in zip(rig.joints, rig.joint_radii):
        meeting = [k for k in range(skel.n_bones) if skel.parents[k] == j] + ([j] if j else [])
        assert r >= max(radii[k] for k in meeting if skel.lengths_m[k] > 0 or k == j)
    assert len(build_rig(skel, radii, joint_scale=0).joints) == 0


def test_bones_straight_up_and_down_have_valid_frames():
    text = asf(
        [
            bone("up", "0 1 0", "1", dof="rx ry rz"),
            bone("down", "0 -1 0", "1", dof="rx"),
            bone("zero", "0 0 0", "0", dof="rx"),
            bone("tip", "0 0 1", "1"),
        ],
        ["root up down", "down zero", "zero tip"],
    )
    skel = parse_asf(text)
    m = parse_amc(
        amc(
            [
                (1, ["root 0 0 0 0 0 0", "up 0 0 0", "down 0", "zero 0"]),
                (2, ["root 0 0 0 0 0 0", "up 180 0 0", "down 90", "zero 45"]),
            ]
        ),
        skel,
    )
    poses = forward_kinematics(m)
    rig = build_rig(skel, np.full(skel.n_bones, 0.01))
    assert skel.index["zero"] not in rig.bones  # zero-length bones add no capsule
    pos, nrm = rig_mesh(rig, poses)
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(nrm))
    owner = rig.bones[rig.vertex_capsule]
    caps = pos[:, : rig.n_capsule_vertices].astype(np.float64)
    d, _ = _segment_distance(caps, poses.start[:, owner], poses.end[:, owner])
    np.testing.assert_allclose(d, 0.01, atol=1e-6)


def test_radii_defaults_overrides_and_errors():
    from pipeline.errors import InputError

    skel, _ = load_demo()
    h = standing_height(skel)
    assert 1.5 < h < 1.8
    r = bone_radii(skel)
    assert r[skel.index["head"]] > r[skel.index["lfemur"]] > r[skel.index["lradius"]] > r[skel.index["lhand"]]
    r2 = bone_radii(skel, {"l*": 0.05, "lhand": 0.01}, scale=2.0)
    assert r2[skel.index["lfemur"]] == 0.05 and r2[skel.index["lhand"]] == 0.01  # exact names win
    assert r2[skel.index["rfemur"]] == pytest.approx(2 * r[skel.index["rfemur"]])
    with pytest.raises(InputError, match="no bone matches 'tail'"):
        bone_radii(skel, {"tail": 0.1})


def test_mesh_bounds_hold_the_mesh(demo_mesh):
    rig, poses, pos, _ = demo_mesh
    lo, hi = mesh_bounds(rig, poses)
    assert np.all(pos.min(axis=(0, 1)) >= lo - 1e-6) and np.all(pos.max(axis=(0, 1)) <= hi + 1e-6)
    np.testing.assert_allclose(pos.min(axis=(0, 1)), lo, atol=0.02)

"""Stage 4: bones to capsule geometry: a :class:`CapsuleRig` per skeleton, one triangle mesh per
pose (:func:`rig_mesh`)."""

from pipeline.geometry.capsules import CapsuleRig, build_rig, capsule_template, mesh_bounds, rig_mesh
from pipeline.geometry.radii import bone_radii

__all__ = ["CapsuleRig", "bone_radii", "build_rig", "capsule_template", "mesh_bounds", "rig_mesh"]

# A BVH file: the PyMO demo walk (../shared/mocap/bvh/pymo, MIT), its stride slowed around the
# middle of the clip. BVH has no unit and no stated up axis: both are guessed (inches and Y here;
# the log line and the manifest say so) unless motion.units and motion.up are given.
# Run it with:  mocap render configs/bvh_walk.yaml --data-root ../shared/mocap
name: bvh_walk
motion:
  bvh: data:bvh/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh
warp:
  keys: ["400:400", "600:700"]   # input frames 400..600 take 300 frames (at 120 fps) instead of 200
  curve: smooth
  fps: 30
camera:
  preset: follow
outputs:
  joint_speed: {joint: LeftFoot}

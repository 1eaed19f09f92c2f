# The seed report's warp, done right: punch_kick's median frame (225 of 450) shows at output
# frame 180, so the punch lands faster and the rest slows down; original and warped side by side.
# The homework's version never interpolated and dropped the last frame; this one does neither.
# Needs the course data: mocap render configs/punch_kick_seed.yaml --data-root ../shared/mocap
name: punch_kick_seed
motion:
  asf: data:nycu_ca2022_hw2/skeleton.asf
  amc: data:nycu_ca2022_hw2/punch_kick.amc
  fps: 120
warp:
  keys: ["225:180"]
  curve: linear
  fps: 30
view: {layout: side_by_side}
camera: {preset: three_quarter}
render: {resolution: [1280, 360], spp: 8}
outputs:
  joint_speed: {joint: rwrist}

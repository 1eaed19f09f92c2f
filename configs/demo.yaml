# The built-in demo: the boxer's right cross, warped so the punch lands 0.25 s earlier and the
# follow-through slows down; original and warped side by side at 30 fps.
# Run it with:  mocap render   (or: mocap render configs/demo.yaml)
name: demo
motion:
  asf: builtin:demo
  amc: builtin:demo
  fps: 120
warp:
  keys: ["110:80"]        # input frame 110 (the punch's peak) shows at output frame 80
  curve: smooth           # monotone cubic: the speed changes without kinks
  fps: 30                 # 120 Hz resampled to 30 fps
view:
  layout: side_by_side
camera:
  preset: three_quarter
scene:
  template: studio
render:
  resolution: [1280, 360]
  spp: 8
outputs:
  joint_speed: {joint: rwrist}

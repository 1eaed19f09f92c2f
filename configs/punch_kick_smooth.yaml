# A smooth multi-key warp: the first punch comes 30 frames early, the kick 10 frames late, and
# the ending catches up; a monotone cubic keeps the speed changes free of kinks.
name: punch_kick_smooth
motion:
  asf: data:nycu_ca2022_hw2/skeleton.asf
  amc: data:nycu_ca2022_hw2/punch_kick.amc
warp:
  keys: ["160:130", "250:260", "350:335"]
  curve: smooth
  fps: 30
view: {layout: side_by_side}
camera: {preset: follow}
scene: {template: grid}
render: {resolution: [1280, 360], spp: 8}

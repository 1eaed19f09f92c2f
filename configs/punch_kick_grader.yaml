# The course grader's three warps of punch_kick (motionWarp(punch_kick, old, new), piecewise
# linear in time), one clip and one report page each: outputs/punch_kick_grader/<point>/report.html.
# Needs the course data: mocap render configs/punch_kick_grader.yaml --data-root ../shared/mocap
name: punch_kick_grader
motion:
  asf: data:nycu_ca2022_hw2/skeleton.asf
  amc: data:nycu_ca2022_hw2/punch_kick.amc
  fps: 120
warp:
  curve: linear
  fps: 30
sweep:
  warp.keys: [["160:150"], ["175:135"], ["200:100"]]
view: {layout: side_by_side}
camera: {preset: three_quarter}
render: {resolution: [1280, 360], spp: 8}
outputs:
  joint_speed: {joint: rwrist}

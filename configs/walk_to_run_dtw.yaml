# DTW: the walk retimed so its steps fall in time with the run (same skeleton). The time map is
# found by dynamic time warping over root-relative joint positions; the output has the run's
# length, resampled to 30 fps.
name: walk_to_run_dtw
motion:
  asf: data:nycu_ca2022_hw2/skeleton.asf
  amc: data:nycu_ca2022_hw2/walk.amc
warp:
  align_to: data:nycu_ca2022_hw2/running.amc
  dtw: {max_slope: 3, heading_invariant: true}
  fps: 30
view:
  layout: side_by_side
  labels: {original: walk, warped: "walk aligned to run"}
camera: {preset: follow_side}
render: {resolution: [1280, 360], spp: 8}

# Golden check: a real clip (the course's punch_kick, grader warp 175:135), one skeleton,
# tracking camera, white figure scene.
name: punch_kick_track
motion: {asf: "data:nycu_ca2022_hw2/skeleton.asf", amc: "data:nycu_ca2022_hw2/punch_kick.amc"}
warp: {keys: ["175:135"], fps: 30}
view: {layout: single}
camera: {preset: follow}
scene: {template: white}
check: {frames: [34, 80]}

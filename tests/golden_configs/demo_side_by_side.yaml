# Golden check: the demo side by side, fixed camera, studio.
name: demo_side_by_side
warp: {keys: ["110:80"], curve: smooth, fps: 30}
view: {layout: side_by_side}
camera: {preset: three_quarter}
check: {frames: [20, 50]}

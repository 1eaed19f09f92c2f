# Golden check: the demo overlaid (the original see-through), orbiting camera.
name: demo_overlay_orbit
warp: {keys: ["110:80"], curve: smooth, fps: 30}
view: {layout: overlay}
camera: {preset: turntable}
check: {frames: [30]}

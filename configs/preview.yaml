# A quick preview of the demo: quarter size, 2 spp, every 3rd frame, no GIF or onion skin.
# Frames already rendered are reused when you change the stride or range (that choice does not
# change a frame's pixels).
name: preview
warp: {keys: ["110:80"], curve: smooth, fps: 30}
render: {resolution: [640, 180], spp: 2}
frames: {stride: 3}
outputs:
  gif: false
  onion_skin: false

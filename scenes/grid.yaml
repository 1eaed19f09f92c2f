# A dark floor with a metre grid, for judging distances and speeds.
description: Dark floor with a 1 m grid, sky light and sun.
environment:
  sky: {color: [0.62, 0.68, 0.78], intensity: 1.0}
  sun: {azimuth: -40, elevation: 55, irradiance: 2.0}
  exposure: 0.9
ground:
  pattern: grid
  colors: [[0.30, 0.31, 0.33], [0.62, 0.63, 0.66]]
  tile: 1.0
  size: 400
material: {type: roughplastic, roughness: 0.5}

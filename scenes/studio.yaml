# Studio: a large floor with a subtle checker, a blue-grey sky and a warm sun.
description: Large checker floor, sky light and sun, soft contact shadows.
environment:
  sky: {color: [0.74, 0.80, 0.90], intensity: 1.0}
  sun: {azimuth: 35, elevation: 52, irradiance: 2.2}
  exposure: 0.85
ground:
  pattern: checker
  colors: [[0.55, 0.55, 0.53], [0.48, 0.48, 0.47]]
  tile: 0.5
  size: 400
material: {type: roughplastic, roughness: 0.5}

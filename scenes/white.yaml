# Plain white for figures in papers: white floor and background, mostly sky light from above,
# so shadows are soft and light.
description: White floor and background, soft light, for figures.
environment:
  sky: {color: [1.0, 1.0, 1.0], intensity: 1.0}
  sun: {azimuth: 30, elevation: 65, irradiance: 0.9, color: [1.0, 1.0, 1.0]}
  exposure: 1.0
ground:
  pattern: plain
  colors: [[0.93, 0.93, 0.93]]
  size: 400
material: {type: roughplastic, roughness: 0.5}

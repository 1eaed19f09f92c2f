# Camera presets: pick one with `camera: {preset: NAME}` and override any field.
# Angles in degrees. azimuth 0 looks at the subject from +Z (the front of a CMU figure),
# 90 from +X (its left side); elevation is above the horizon.
front:         {mode: fixed, azimuth: 0, elevation: 8, fov: 30}
three_quarter: {mode: fixed, azimuth: 35, elevation: 12, fov: 30}
side:          {mode: fixed, azimuth: 90, elevation: 6, fov: 30}
top:           {mode: fixed, azimuth: 0, elevation: 75, fov: 35}
follow:        {mode: track, azimuth: 35, elevation: 12, fov: 30, smoothing: 0.5}
follow_side:   {mode: track, azimuth: 90, elevation: 6, fov: 30, smoothing: 0.5}
turntable:     {mode: orbit, azimuth: 0, elevation: 14, fov: 30, orbit: 360}
blueprint:     {mode: fixed, azimuth: 90, elevation: 0.1, projection: orthographic}

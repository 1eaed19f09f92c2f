# Golden check: a real clip side by side through an orthographic side camera on the grid floor.
name: punch_kick_blueprint
motion: {asf: "data:nycu_ca2022_hw2/skeleton.asf", amc: "data:nycu_ca2022_hw2/punch_kick.amc"}
warp: {keys: ["160:150"], fps: 30}
camera: {preset: blueprint, elevation: 8}
scene: {template: grid}
check: {frames: [50]}

# The paper's "Obstacle" environment: goals on the table behind obstacles that block the
# direct path from the home tip pose (0.55, 0, 0.35). World frame: z up, metres.
schema_version: 1
name: obstacle
description: >-
  A crate, a pillar and a block stand between the arm and a red apple, a blue mug and an
  orange; the straight path from home to every goal is blocked.
home: [2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0]

objects:
  - {type: box, name: table, position: [0.45, 0.0, -0.02], size: [1.5, 1.2, 0.04],
     material: {texture: wood, color: [0.62, 0.45, 0.28], texture_scale: 0.4}}
  - {type: box, name: back_wall, position: [1.16, 0.0, 0.4], size: [0.02, 1.2, 0.8],
     material: {texture: wall, color: [0.86, 0.84, 0.78], texture_scale: 0.5}}
  - {type: box, name: crate, position: [0.7, -0.03, 0.12], size: [0.08, 0.2, 0.24],
     material: {texture: wood, color: [0.45, 0.3, 0.18], texture_scale: 0.2}}
  - {type: cylinder, name: pillar, position: [0.7, 0.11, 0.1], radius: 0.035, length: 0.2,
     material: {texture: metal, color: [0.72, 0.73, 0.76], texture_scale: 0.15}}
  - {type: box, name: block, position: [0.72, -0.2, 0.075], size: [0.08, 0.1, 0.15],
     material: {texture: fabric, color: [0.55, 0.2, 0.35], texture_scale: 0.1}}

goals:
  - name: red apple
    category: apple
    colour: red
    phrases: [apple, the red fruit]
    shape: {type: sphere, name: red apple, position: [0.83, 0.04, 0.035], radius: 0.035,
            material: {texture: fruit, color: [0.78, 0.08, 0.07], texture_scale: 0.1}}
  - name: blue mug
    category: mug
    colour: blue
    phrases: [mug, the blue cup]
    shape: {type: cylinder, name: blue mug, position: [0.84, -0.09, 0.05], radius: 0.04,
            length: 0.1, material: {texture: plain, color: [0.14, 0.3, 0.78], texture_scale: 0.1}}
  - name: orange
    category: orange
    colour: orange
    phrases: [the orange fruit, orange ball]
    shape: {type: sphere, name: orange, position: [0.81, 0.17, 0.036], radius: 0.036,
            material: {texture: fruit, color: [0.96, 0.52, 0.08], texture_scale: 0.1}}

randomization:
  reseed_plant: true
  jitter:
    - {target: crate, xyz: [0.01, 0.01, 0.0], yaw: 0.15}
    - {target: pillar, xyz: [0.01, 0.01, 0.0], yaw: 0.15}
    - {target: block, xyz: [0.01, 0.01, 0.0], yaw: 0.15}
    - {target: red apple, xyz: [0.015, 0.015, 0.0], yaw: 0.4}
    - {target: blue mug, xyz: [0.015, 0.015, 0.0], yaw: 0.4}
    - {target: orange, xyz: [0.015, 0.015, 0.0], yaw: 0.4}

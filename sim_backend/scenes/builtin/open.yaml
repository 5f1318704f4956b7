# The paper's "Open" environment: a table top with four goal objects and no obstacles.
# World frame: z up, metres, arm base at the origin, table top at z = 0 (docs/scene_format.md).
schema_version: 1
name: open
description: >-
  Table top with a red apple, a yellow banana, a blue mug and a green cube in front of the arm;
  no obstacles. The basic reaching test.
home: [2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0]

objects:
  - {type: box, name: table, position: [0.45, 0.0, -0.02], size: [1.5, 1.2, 0.04],
     material: {texture: wood, color: [0.62, 0.45, 0.28], texture_scale: 0.4}}
  - {type: box, name: back_wall, position: [1.16, 0.0, 0.4], size: [0.02, 1.2, 0.8],
     material: {texture: wall, color: [0.86, 0.84, 0.78], texture_scale: 0.5}}

goals:
  - name: red apple
    category: apple
    colour: red
    phrases: [apple, the red fruit]
    shape: {type: sphere, name: red apple, position: [0.87, -0.06, 0.035], radius: 0.035,
            material: {texture: fruit, color: [0.78, 0.08, 0.07], texture_scale: 0.1}}
  - name: yellow banana
    category: banana
    colour: yellow
    phrases: [banana, the yellow fruit]
    shape: {type: capsule, name: yellow banana, position: [0.78, 0.17, 0.02],
            rpy: [1.5708, 0.0, -0.4], radius: 0.02, length: 0.12,
            material: {texture: fruit, color: [0.95, 0.83, 0.22], texture_scale: 0.1}}
  - name: blue mug
    category: mug
    colour: blue
    phrases: [mug, the blue cup]
    shape: {type: cylinder, name: blue mug, position: [0.8, -0.17, 0.05], radius: 0.04,
            length: 0.1, material: {texture: plain, color: [0.14, 0.3, 0.78], texture_scale: 0.1}}
  - name: green cube
    category: cube
    colour: green
    phrases: [cube, the green block]
    shape: {type: box, name: green cube, position: [0.79, 0.02, 0.025], rpy: [0.0, 0.0, 0.3],
            size: [0.05, 0.05, 0.05],
            material: {texture: checker, color: [0.2, 0.65, 0.25], texture_scale: 0.05}}

randomization:
  reseed_plant: true
  jitter:
    - {target: red apple, xyz: [0.015, 0.015, 0.0], yaw: 0.4}
    - {target: yellow banana, xyz: [0.015, 0.015, 0.0], yaw: 0.4}
    - {target: blue mug, xyz: [0.015, 0.015, 0.0], yaw: 0.4}
    - {target: green cube, xyz: [0.015, 0.015, 0.0], yaw: 0.4}

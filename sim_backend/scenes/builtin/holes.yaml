# The paper's "Holes" environment: goals on a shelf behind a board with a square hole. The
# goals are fully occluded from the home tip pose (0.55, 0, 0.35); they can be seen, and
# reached with the soft segment, through the hole. World frame: z up, metres.
#
# Board: x = 0.72, 1 cm thick, y -0.30..0.30, z 0..0.45; hole 12 cm square, y -0.06..0.06,
# z 0.24..0.36, built from four boxes around it. The goals sit low on a shelf just behind the
# board: the line of sight from home passes below the hole, a viewpoint higher up sees them
# through it, and the soft segment reaches them by entering the hole and bending down (the
# rigid links stay in front of the board).
schema_version: 1
name: holes
description: >-
  A board across the workspace with a 12 cm square hole; a red apple and a green cube sit on a
  shelf behind it, hidden from the start pose and visible through the hole.
home: [2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0]

objects:
  - {type: box, name: table, position: [0.45, 0.0, -0.02], size: [1.5, 1.2, 0.04],
     material: {texture: wood, color: [0.62, 0.45, 0.28], texture_scale: 0.4}}
  - {type: box, name: back_wall, position: [1.16, 0.0, 0.4], size: [0.02, 1.2, 0.8],
     material: {texture: wall, color: [0.86, 0.84, 0.78], texture_scale: 0.5}}
  - {type: box, name: board_left, position: [0.72, -0.18, 0.225], size: [0.01, 0.24, 0.45],
     material: {texture: wood, color: [0.8, 0.68, 0.5], texture_scale: 0.3}}
  - {type: box, name: board_right, position: [0.72, 0.18, 0.225], size: [0.01, 0.24, 0.45],
     material: {texture: wood, color: [0.8, 0.68, 0.5], texture_scale: 0.3}}
  - {type: box, name: board_below, position: [0.72, 0.0, 0.12], size: [0.01, 0.12, 0.24],
     material: {texture: wood, color: [0.8, 0.68, 0.5], texture_scale: 0.3}}
  - {type: box, name: board_above, position: [0.72, 0.0, 0.405], size: [0.01, 0.12, 0.09],
     material: {texture: wood, color: [0.8, 0.68, 0.5], texture_scale: 0.3}}
  - {type: box, name: shelf, position: [0.83, 0.0, 0.05], size: [0.18, 0.30, 0.10],
     material: {texture: fabric, color: [0.3, 0.36, 0.55], texture_scale: 0.1}}

goals:
  - name: red apple
    category: apple
    colour: red
    phrases: [apple, the red fruit]
    shape: {type: sphere, name: red apple, position: [0.775, -0.045, 0.135], radius: 0.035,
            material: {texture: fruit, color: [0.78, 0.08, 0.07], texture_scale: 0.1}}
  - name: green cube
    category: cube
    colour: green
    phrases: [cube, the green block]
    shape: {type: box, name: green cube, position: [0.78, 0.05, 0.125], rpy: [0.0, 0.0, 0.2],
            size: [0.05, 0.05, 0.05],
            material: {texture: checker, color: [0.2, 0.65, 0.25], texture_scale: 0.05}}

randomization:
  reseed_plant: true
  jitter:
    - {target: red apple, xyz: [0.008, 0.01, 0.0], yaw: 0.3}
    - {target: green cube, xyz: [0.008, 0.01, 0.0], yaw: 0.3}

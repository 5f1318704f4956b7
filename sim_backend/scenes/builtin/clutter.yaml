# The paper's "Clutter" environment: a leafy plant in a pot with fruits hung among its leaves,
# heavily occluded from the home view. World frame: z up, metres.
schema_version: 1
name: clutter
description: >-
  A potted plant (7 branches, 5 leaves each) bearing a red apple, an orange and a green pear
  under its leaves; a new plant is grown for every trial seed.
home: [2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0]

objects:
  - {type: box, name: table, position: [0.45, 0.0, -0.02], size: [1.5, 1.2, 0.04],
     material: {texture: wood, color: [0.62, 0.45, 0.28], texture_scale: 0.4}}
  - {type: box, name: back_wall, position: [1.16, 0.0, 0.4], size: [0.02, 1.2, 0.8],
     material: {texture: wall, color: [0.86, 0.84, 0.78], texture_scale: 0.5}}
  - {type: cylinder, name: pot, position: [0.81, 0.0, 0.03], radius: 0.075, length: 0.06,
     material: {texture: plain, color: [0.7, 0.36, 0.22], texture_scale: 0.15}}

plant:
  name: plant
  base: [0.81, 0.0, 0.06]
  height: 0.32
  stem_radius: 0.01
  n_branches: 7
  leaves_per_branch: 5
  leaf_length: 0.09
  leaf_width: 0.05
  seed: 7
  fruits:
    - {name: red apple, category: apple, colour: red, color: [0.78, 0.08, 0.07], radius: 0.032,
       phrases: [apple, the red fruit]}
    - {name: orange, category: orange, colour: orange, color: [0.96, 0.52, 0.08], radius: 0.032,
       phrases: [the orange fruit, orange ball]}
    - {name: green pear, category: pear, colour: green, color: [0.55, 0.72, 0.22], radius: 0.03,
       phrases: [pear, the green fruit]}

randomization:
  reseed_plant: true
  jitter:
    - {target: plant, xyz: [0.01, 0.01, 0.0], yaw: 3.14159}

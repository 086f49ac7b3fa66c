# The paper's scene (Fig. 3): the Create spins in place over beige and black floor tiles crossed by strips of
# black and blue tape, with objects around it that the wall sensor sees.  Metres, degrees.
name: tape_floor
size: [3.0, 3.0]
floor: beige_tile
tiles:
  size: 0.3048                   # 12-inch tiles
  materials: [beige_tile, black_tile]
  weights: [0.75, 0.25]
  origin: [0.05, -0.08]          # a tile corner near the robot, so tile edges cross the sensors' circle
strips:                          # laid by hand through the robot's spot
  - {center: [0.0, 0.0],    length: 1.2, width: 0.048, angle_deg: 20.0,  material: black_tape}
  - {center: [0.05, 0.02],  length: 1.0, width: 0.048, angle_deg: 115.0, material: blue_tape}
random_strips:                   # and a few more, by layout_seed
  count: 3
  length: [0.5, 1.0]
  width: [0.019, 0.048]
  max_offset: 0.10
  materials: [black_tape, blue_tape]
layout_seed: 0
objects:                         # on the right of the robot's circle, in reach of the wall sensor as it turns
  - {shape: box,      center: [0.38, 0.0],   size: [0.12, 0.30, 0.15], yaw_deg: 0.0,  material: cardboard}
  - {shape: cylinder, center: [-0.25, 0.22], radius: 0.06, height: 0.2, material: white_plastic}
  - {shape: box,      center: [-0.05, -0.33], size: [0.25, 0.10, 0.12], yaw_deg: 15.0, material: dark_plastic}
robot_start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
colors:
  beige_tile: [0.87, 0.80, 0.66, 1.0]
  black_tile: [0.12, 0.12, 0.12, 1.0]
  black_tape: [0.02, 0.02, 0.02, 1.0]
  blue_tape: [0.15, 0.35, 0.85, 1.0]
  white_wall: [0.95, 0.95, 0.93, 1.0]
  cardboard: [0.70, 0.55, 0.35, 1.0]
  white_plastic: [0.92, 0.92, 0.95, 1.0]
  dark_plastic: [0.25, 0.25, 0.28, 1.0]

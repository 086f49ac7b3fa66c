# A closed room, 2.5 x 2.5 m inside, with four obstacles: for `behaviour=wander`, which bumps into walls and boxes
# several times a minute (benchmarks/results/box_room.png).  The robot starts in the middle facing +x; walls are
# placed by their face's distance and bearing from the start, and reach past each other at the corners.
name: box_room
size: [2.7, 2.7]
floor: beige_tile
tiles: null
strips: []
random_strips: {count: 0}
walls:
  - {distance: 1.25, bearing_deg: 0.0,   span: [-1.3, 1.3], thickness: 0.05, height: 0.3, material: white_wall}
  - {distance: 1.25, bearing_deg: 90.0,  span: [-1.3, 1.3], thickness: 0.05, height: 0.3, material: white_wall}
  - {distance: 1.25, bearing_deg: 180.0, span: [-1.3, 1.3], thickness: 0.05, height: 0.3, material: white_wall}
  - {distance: 1.25, bearing_deg: 270.0, span: [-1.3, 1.3], thickness: 0.05, height: 0.3, material: white_wall}
objects:
  - {shape: box,      center: [0.62, 0.48],   size: [0.40, 0.30, 0.20], yaw_deg: 20.0,  material: cardboard}
  - {shape: box,      center: [-0.58, -0.55], size: [0.30, 0.30, 0.25], yaw_deg: 0.0,   material: dark_plastic}
  - {shape: cylinder, center: [-0.52, 0.62],  radius: 0.12, height: 0.25, material: white_plastic}
  - {shape: box,      center: [0.55, -0.60],  size: [0.50, 0.15, 0.20], yaw_deg: -30.0, material: cardboard}
robot_start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
colors:
  beige_tile: [0.87, 0.80, 0.66, 1.0]
  white_wall: [0.95, 0.95, 0.93, 1.0]
  cardboard: [0.70, 0.55, 0.35, 1.0]
  white_plastic: [0.92, 0.92, 0.95, 1.0]
  dark_plastic: [0.25, 0.25, 0.28, 1.0]

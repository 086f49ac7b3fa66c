# A plain beige floor and nothing else: for kinematics and calibration.
name: flat
size: [4.0, 4.0]
floor: beige_tile
tiles: null
strips: []
random_strips: {count: 0}
walls: []
objects: []
robot_start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
colors:
  beige_tile: [0.87, 0.80, 0.66, 1.0]

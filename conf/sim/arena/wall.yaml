# A straight wall in front of the robot (like the real Roomba "wall" logs): the wall's face is `distance` m from
# the robot's centre along its initial heading.  Override e.g. `sim.arena.walls.0.distance=0.25`.
name: wall
size: [4.0, 4.0]
floor: beige_tile
tiles: null
walls:
  - {distance: 0.19, bearing_deg: 0.0, span: [-1.5, 1.5], thickness: 0.05, height: 0.3, material: white_wall}
robot_start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
colors:
  beige_tile: [0.87, 0.80, 0.66, 1.0]
  white_wall: [0.95, 0.95, 0.93, 1.0]

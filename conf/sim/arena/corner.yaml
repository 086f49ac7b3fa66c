# Two walls at 90 degrees (like the real Roomba "corner" logs): faces `distance` m ahead of and left of the robot's
# centre; each wall's span reaches past the other's face (to 0.5 m), so the corner stays closed for any distance up to
# 0.5 m (the bank of adviser=bank varies both distances: arena.walls.*.distance).
name: corner
size: [4.0, 4.0]
floor: beige_tile
tiles: null
walls:
  - {distance: 0.19, bearing_deg: 0.0,  span: [-1.5, 0.5], thickness: 0.05, height: 0.3, material: white_wall}
  - {distance: 0.19, bearing_deg: 90.0, span: [-0.5, 1.5], thickness: 0.05, height: 0.3, material: white_wall}
robot_start: {x: 0.0, y: 0.0, yaw_deg: 0.0}
colors:
  beige_tile: [0.87, 0.80, 0.66, 1.0]
  white_wall: [0.95, 0.95, 0.93, 1.0]

# iRobot Create (1), the robot of the paper.  Facts: shared/reference/create-robot-facts.md.
# Frame: x forward, y left, z up; origin at the centre of the wheel axle on the floor.  Metres, kg.
# Numbers marked "estimate" are not published; change them here (and run `python -m sim.urdf`).
name: create1
urdf: create1.urdf
base:
  radius: 0.1651        # diameter 0.3302 m
  height: 0.06
  clearance: 0.015      # floor to the body's underside (estimate)
  mass: 3.2             # + two wheels + caster = 3.5 kg (ROS create_description default)
  com: [0.02, 0.0, 0.04]  # estimate: a little forward of the axle, so the caster carries some weight
  rgba: [0.55, 0.55, 0.58, 1.0]
wheels:
  radius: 0.036
  width: 0.024
  separation: 0.26
  mass: 0.145
  max_torque: 0.5       # N m per wheel motor (estimate; enough for ~1 m/s^2)
  max_speed: 500.0      # mm/s, OI limit
caster:
  x: 0.13
  radius: 0.015         # estimate
  mass: 0.01
bumper:
  arc_deg: 180.0        # the front half of the body
  both_within_deg: 20.0 # a head-on contact presses both switches
cliff_sensors:          # about 0.01 m above the body's underside
  - {name: left,        x: 0.07, y: 0.14,  z: 0.025}
  - {name: front_left,  x: 0.15, y: 0.04,  z: 0.025}
  - {name: front_right, x: 0.15, y: -0.04, z: 0.025}
  - {name: right,       x: 0.07, y: -0.14, z: 0.025}
wall_sensor: {name: wall, x: 0.09, y: -0.12, z: 0.042, yaw_deg: -57.3}   # right side, looking right-forward (-1.0 rad)
light_bumps: []
encoder: null
cliff_footprint_rays: 5       # centre + 4 on a ring: the mean reflectance under the sensor
cliff_footprint_radius: 0.004
ir_beam_rays: 3
ir_beam_half_angle_deg: 10.0

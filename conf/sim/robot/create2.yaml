# iRobot Create 2 / Roomba 600 series.  Facts: shared/reference/create-robot-facts.md.
# Frame: x forward, y left, z up; origin at the centre of the wheel axle on the floor.  Metres, kg.
# Numbers marked "estimate" are not published; change them here (and run `python -m sim.urdf`).
name: create2
urdf: create2.urdf
base:
  radius: 0.174         # Roomba 600: 348 mm across (estimate from product sheets)
  height: 0.077         # 92 mm tall overall (estimate), less the clearance
  clearance: 0.015      # estimate
  mass: 3.3             # + wheels + caster = 3.6 kg (estimate)
  com: [0.02, 0.0, 0.045]
  rgba: [0.35, 0.37, 0.40, 1.0]
wheels:
  radius: 0.036         # 72 mm diameter
  width: 0.018          # estimate
  separation: 0.235
  mass: 0.145
  max_torque: 0.5       # estimate
  max_speed: 500.0
caster:
  x: 0.13               # estimate
  radius: 0.015
  mass: 0.01
encoder:
  counts_per_rev: 508.8 # ~0.4446 mm per count
  bits: 16
bumper:
  arc_deg: 180.0
  both_within_deg: 20.0
cliff_sensors:          # the Create 1 layout (the Create 2's is not published; estimate)
  - {name: left,        x: 0.07, y: 0.14,  z: 0.025}
  - {name: front_left,  x: 0.15, y: 0.04,  z: 0.025}
  - {name: front_right, x: 0.15, y: -0.04, z: 0.025}
  - {name: right,       x: 0.07, y: -0.14, z: 0.025}
wall_sensor: {name: wall, x: 0.10, y: -0.13, z: 0.05, yaw_deg: -57.3}   # right side (estimate)
# Six light-bump IR sensors behind the bumper.  Bearings +-10, +-35, +-65 deg are an estimate (see the facts);
# x, y = 0.166 m * (cos, sin) of the bearing, just inside the bumper.
light_bumps:
  - {name: left,         x: 0.0702, y: 0.1504,  z: 0.06, yaw_deg: 65.0}
  - {name: front_left,   x: 0.1360, y: 0.0952,  z: 0.06, yaw_deg: 35.0}
  - {name: center_left,  x: 0.1635, y: 0.0288,  z: 0.06, yaw_deg: 10.0}
  - {name: center_right, x: 0.1635, y: -0.0288, z: 0.06, yaw_deg: -10.0}
  - {name: front_right,  x: 0.1360, y: -0.0952, z: 0.06, yaw_deg: -35.0}
  - {name: right,        x: 0.0702, y: -0.1504, z: 0.06, yaw_deg: -65.0}
cliff_footprint_rays: 5
cliff_footprint_radius: 0.004
ir_beam_rays: 3
ir_beam_half_angle_deg: 10.0

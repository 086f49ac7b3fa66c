# Real Roomba (Create 2 Open Interface) light-bump logs of the RoombaCI project, Clemson University
# (mathman93/RoombaCI-Clemson, Data_Files/2021_Fall).  Use:  real=clemson_lightbump real.path=<file>
# or:  python -m transfer.logs inspect --format clemson_lightbump <file>
# Lines look like "0.018749, 3357, -3668, 75.2087, 00000000, 00000111, 2668, 1888, 326, 59, 12, 0;"
name: clemson_lightbump
format: csv
path: null
robot: create2
description: >-
  Raspberry-Pi-controlled Roomba, OI packets 7, 43, 44, 45, 46-51 streamed at ~64 Hz, host time since
  stream start; stands 1 s, then spins in place 45 s with left wheel +50 mm/s, right wheel -50 mm/s.
  imu_heading_deg comes from a separate IMU on the Pi and is kept as an extra column.
options:
  delimiter: ","
  skip_initial_space: true
  line_terminator: ";"
  header: false
  columns: [t, left_encoder_counts, right_encoder_counts, imu_heading_deg, bumper_byte, light_bumper_byte,
            light_bump_left_signal, light_bump_front_left_signal, light_bump_center_left_signal,
            light_bump_center_right_signal, light_bump_front_right_signal, light_bump_right_signal]
  units: {t: s}
  bit_fields:
    bumper_byte:          # OI packet 7 (Create 2 has no caster-drop bit)
      encoding: binary
      width: 8
      bits: {0: bump_right, 1: bump_left, 2: wheel_drop_right, 3: wheel_drop_left}
    light_bumper_byte:    # OI packet 45
      encoding: binary
      width: 8
      bits: {0: light_bumper_left, 1: light_bumper_front_left, 2: light_bumper_center_left,
             3: light_bumper_center_right, 4: light_bumper_front_right, 5: light_bumper_right}
  wrap: {left_encoder_counts: 16, right_encoder_counts: 16}
  wheel_speeds_from_encoders: {mm_per_count: 0.4446, half_window: 4}
validation:
  period: null            # median time step (~15.6 ms)
  gap_periods: 4
  stuck_s: 2.0             # real IR signals are noisy: one value held 2 s is suspicious
  required: [light_bump_left_signal, light_bump_front_left_signal, light_bump_center_left_signal,
             light_bump_center_right_signal, light_bump_front_right_signal, light_bump_right_signal,
             left_encoder_counts, right_encoder_counts]
  policy: {}

# A ROS 1 bag recorded with the Brown University irobot_create_2_1 driver (iRobot Create 1), e.g.
#   rosbag record /sensorPacket /cmd_vel /odom
# Use:  real=irobot_create_2_1 real.path=<file.bag>
name: irobot_create_2_1
format: ros1
path: null
robot: create1
description: >-
  irobot_create_2_1/SensorPacket clocks the rows (the driver polls with Query List about every 70 ms);
  distance and angle in the message are running totals and are turned back into per-packet increments;
  requested wheel velocities come from the commanded cmd_vel.
options:
  topics:
    sensor_packet: /sensorPacket
    cmd_vel: /cmd_vel
    odom: /odom
    bumper: null
    cliff: null
    joint_states: null
  axle_length_m: 0.26      # Create 1 wheel separation
  distance_angle: totals   # or "increments" if your driver resets them every packet
validation:
  period: null
  gap_periods: 4
  stuck_s: 5.0
  required: null
  policy: {}

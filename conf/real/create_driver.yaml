# A ROS 1 or ROS 2 bag recorded with the AutonomyLab create_driver (create_robot / create_autonomy), e.g.
#   rosbag record /bumper /cliff /cmd_vel /odom /joint_states          (ROS 1)
#   ros2 bag record /bumper /cliff /cmd_vel /odom /joint_states        (ROS 2)
# Use:  real=create_driver real.path=<bag>
name: create_driver
format: ros
path: null
robot: create2
description: >-
  create_msgs/Bumper (bumps, light bumper bits and signals) clocks the rows; create_msgs/Cliff (ROS 2
  branches) gives the cliff booleans; cmd_vel the requested wheel velocities; odom the actual wheel
  speeds; joint_states the encoder counts.  create_driver publishes no analog cliff or wall signal.
options:
  topics:                  # role: topic name ("auto": the default name, else the one topic of the type; null: ignore)
    bumper: /bumper
    cliff: /cliff
    cmd_vel: /cmd_vel
    odom: /odom
    joint_states: /joint_states
    sensor_packet: null
  axle_length_m: 0.235     # libcreate CREATE_2 axle length, used to turn cmd_vel/odom twists into wheel speeds
  joint_names: [left_wheel_joint, right_wheel_joint]
validation:
  period: null             # create_driver's loop rate (default 10 Hz); null = median step
  gap_periods: 4
  stuck_s: 5.0
  required: null
  policy: {}

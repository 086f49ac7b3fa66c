# The paper's protocol (Section IV.A): rotate counter-clockwise in place for 20 minutes, a new random speed every
# 2 minutes.  speed_range: wheel speed magnitude in mm/s (right wheel +v, left -v).
name: spin_random_speed
duration_s: 1200.0
period_s: 120.0
speed_range: [50.0, 250.0]
direction: ccw

# Physics and sensor timing.  The physics step must divide the OI stream period.
# 15 ms -- one physics step per packet -- is the coarsest step; with Bullet's pyramid friction (cone_friction:
# false) and 20 solver iterations the commanded spin rate omega = (v_r - v_l) / b is met within 1 % for wheel
# speeds 50-500 mm/s (tests/sim/test_sim_kinematics.py asks for 5 %).  `physics=fine` is 5 ms with the
# friction cone, for checking that a result does not hinge on the step.
step_s: 0.015
stream_period_s: 0.015    # Open Interface sensor stream: one frame every 15 ms
solver_iterations: 20
gravity: 9.81
contact_breaking_threshold: 0.02   # m (Bullet's default)
cone_friction: false

# Finer physics: 5 ms steps (three per 15 ms packet) with Bullet's friction cone.  Slower; for checking that a
# result does not hinge on the physics step.
step_s: 0.005
stream_period_s: 0.015
solver_iterations: 10
gravity: 9.81
contact_breaking_threshold: 0.02   # m (Bullet's default)
cone_friction: true

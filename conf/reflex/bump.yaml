# reflex=bump: when the prediction "will a bump begin within ~0.5 s if I keep driving forward?" (the off-policy
# question bump_fwd of experiment=reflex_control, conf/policy/forward.yaml) exceeds the threshold: back off for 0.3 s,
# then turn in place, left or right at random (mu = 1/2), for 0.45 s (about 33 degrees on a Create 2); then the
# behaviour drives again.  Every other step of the response is forced (mu = 1); transfer/control/reflex.py says why
# the turn's length is fixed, not geometric.
name: bump
predictions: [bump_fwd_33]
threshold: 0.6           # gamma^(d-1) > 0.6: a bump about d <= 17 packets (0.25 s) ahead; the default: per arm, the
                         # operating curve chooses it on tuning seeds (docs/control.md: 0.5 warm_start, frozen on the
                         # adviser; 0.6 prior)
source: real          # the arm's real GVFs (learning on this robot); adviser: the frozen adviser's own prediction;
                      # bank: the bank's combination; oracle: the true return, by the simulator (simulation only)
stop_s: 0.0
backup_s: 0.3
backup_mm_s: -150.0
turn_s: 0.45
turn_mm_s: 150.0
horizon_s: 0.5        # what followed a firing: a bump within 0.5 s (in the episode, and driving forward instead)

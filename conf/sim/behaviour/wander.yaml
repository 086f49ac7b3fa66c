# Drive forward, turn by random amounts, back off from a bump (or a cliff bit) and turn away: a stochastic policy
# over the discrete actions (gvf/policies.py) with known probabilities; every packet logs `action` and `mu`, the
# probability it was drawn with (1 when forced).  Probabilities are per packet (15 ms).  For varied data and for
# off-policy questions ("will I bump if I keep driving forward?", conf/policy/forward.yaml).
name: wander
duration_s: 600.0
forward_mm_s: 200.0
backup_mm_s: -100.0
backup_s: 0.6          # forced back-off after a hit (mu = 1)
turn_mm_s: 150.0       # in place: 2 * 150 / 260 mm = 1.15 rad/s on a Create 1
p_turn: 0.005          # driving forward: start a turn, left or right p_turn/2 each (mean run 3 s, 0.6 m)
p_end_turn: 0.015      # turning: go forward again (geometric turn lengths, mean 1 s, ~66 deg on a Create 1)
turn_away_s: 0.6       # after a back-off: turn away from the hit side at least this long (mu = 1), then as any turn
react_to_cliff: true

# The protocol of the real Roomba light-bump logs (shared/real/clemson-roomba-lightbump): stand still 1 s, then spin
# in place with left +50 mm/s, right -50 mm/s (clockwise) for 45 s.
name: spin_constant
duration_s: 46.0
still_s: 1.0
left_mm_s: 50.0
right_mm_s: -50.0

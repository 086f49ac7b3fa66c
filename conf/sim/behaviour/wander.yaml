# Drive forward; on a bump (or a cliff bit) back up, turn away for a random time, go on.  For varied data.
name: wander
duration_s: 600.0
forward_mm_s: 200.0
backup_mm_s: -100.0
backup_s: 0.6
turn_mm_s: 150.0
turn_s: [0.6, 2.0]
react_to_cliff: true

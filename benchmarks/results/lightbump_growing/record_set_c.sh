#!/bin/bash
# Issue 25, Deliver 3: set C, the surrogate scenes the growing bank is measured on, declared 2026-12-25 07:55 before
# the growing bank exists (so before any result on them): scenes that no hypothesis of the bank covers (the bank:
# wall or corner x distance 0.15-0.31 m spinning at a constant speed; box room spinning or wandering; wall wandering)
# and that sets A, B and V do not hold: a far wall spun at random speeds, a wide corner, an asymmetric corner, a
# farther wall still.  The `reality` domain, 46 s as the real logs, seeds 31-34 (never used by another set).
set -e
cd "$(git rev-parse --show-toplevel)"
O=${OUT:-runs/sim/set_c}
R="${PYTHON:-.venv/bin/python} -m sim.record robot=create2 domain=reality duration_s=46 progress=false"
N="notes='SURROGATE recording made by the simulator (domain=reality) for issue 25 set C, not by a real robot'"
$R arena=wall behaviour=spin_random_speed seed=31 sim.arena.walls.0.distance=0.36 "$N" out=$O/create2_wall036_spin_random_speed_reality_seed31.parquet
$R arena=corner behaviour=spin_constant seed=32 sim.arena.walls.0.distance=0.34 sim.arena.walls.1.distance=0.34 "$N" out=$O/create2_corner034_spin_constant_reality_seed32.parquet
$R arena=corner behaviour=spin_constant seed=33 sim.arena.walls.0.distance=0.22 sim.arena.walls.1.distance=0.40 "$N" out=$O/create2_corner022_040_spin_constant_reality_seed33.parquet
$R arena=wall behaviour=spin_random_speed seed=34 sim.arena.walls.0.distance=0.45 "$N" out=$O/create2_wall045_spin_random_speed_reality_seed34.parquet

#!/bin/bash
# Issue 25, Deliver 1: the validation scenes of the safety rule (set V), declared 2026-12-25 05:13 before any run on
# them: scenes that no hypothesis of the bank covers (the bank: wall or corner x distance 0.15-0.31 m, spinning at a
# constant speed; box room spinning or wandering; wall wandering), the `reality` domain, 46 s as the real logs.
set -e
cd "$(git rev-parse --show-toplevel)"
R="${PYTHON:-.venv/bin/python} -m sim.record robot=create2 domain=reality duration_s=46"
$R arena=wall behaviour=spin_constant seed=21 sim.arena.walls.0.distance=0.40 out=runs/sim/validation/create2_wall040_spin_constant_reality_seed21.parquet
$R arena=corner behaviour=spin_random_speed seed=22 out=runs/sim/validation/create2_corner_spin_random_speed_reality_seed22.parquet
$R arena=box_room behaviour=spin_random_speed seed=23 sim.arena.robot_start.x=0.25 sim.arena.robot_start.y=-0.25 out=runs/sim/validation/create2_box_room_spin_random_speed_reality_seed23.parquet
$R arena=wall behaviour=spin_random_speed seed=24 sim.arena.walls.0.distance=0.12 out=runs/sim/validation/create2_wall012_spin_random_speed_reality_seed24.parquet

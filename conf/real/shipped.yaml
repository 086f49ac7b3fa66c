# The surrogate robot log shipped in real_logs/ (made by the simulator with the `reality` domain; see
# real_logs/README.md).  Point an experiment at your own log with real.path=FILE (and real.format=parquet|csv|oi|
# ros1|ros2, or real=<mapping> for a CSV layout described in conf/real/).
name: shipped
format: parquet
path: ${shipped_log:create1_spin_reality.parquet}  # real_logs/ of the checkout, or the installed copy

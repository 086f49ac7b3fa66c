# A raw capture of the Open Interface serial stream (opcode 148), optionally with a sidecar
# <capture>.times.csv of host receive times ("byte_offset,t" lines).
# Use:  real=oi_stream real.path=<capture.oi>
name: oi_stream
format: oi
path: null
robot: null                # inferred: any Create 2 packet id (43-58) means create2
description: Bytes read from the serial port while streaming; frames every 15 ms.
options:
  period: 0.015            # stream period, used when there is no sidecar
  sidecar: null            # null: <capture>.times.csv if present; false: ignore it; or a path
validation:
  period: 0.015
  gap_periods: 4
  stuck_s: 5.0
  required: null
  policy:
    duplicate_timestamp: interpolate   # several frames in one host read share a receive time

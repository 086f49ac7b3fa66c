# `python -m transfer.live --help` (conf/live.yaml: override hydra/help: live)
app_name: transfer.live
header: |
  transfer.live: learn GVFs in real time from a Create's serial port (or `python -m sim.serve`, a virtual Create),
  with the same experiment config as offline.  Every frame is one learning step; the session is recorded as a raw
  Open Interface capture (<out>, receive times in <out>.times.csv) that replays offline to the same predictions,
  and as an MLflow run.  However a started session ends, the motors are stopped first (Drive Direct 0 0, then Stop;
  on a Create 1 Pause Stream and Passive).  docs/live.md says what is sent and when the robot is stopped.

  Live settings (besides the groups below, and every key of `python -m transfer.app`):
    port=/dev/ttyUSB0          the robot's serial port, or the pty that `python -m sim.serve` prints
    duration_s=60              end after this many seconds (default: until Ctrl-C)
    behaviour=spin_constant    drive the robot: spin_constant | spin_random_speed (open loop), wander (closed
                               loop, for reflex_control); default: the robot is not driven
    out=PATH.oi                the capture (default runs/live/<experiment>-<arm>-<time>.oi)
    robot=create1|create2, baud=   the robot (default: the experiment's) and its baud (57600 | 115200)
    stream_timeout_s=1.0       no byte from the robot for this long: stop
    max_backlog_s=2.0          the learner this far behind the stream while driving: stop (exit 2)
    reflex=bump reflex.source=adviser   a reflex on a prediction (experiment=reflex_control; docs/control.md)
footer: |
  Examples:
    python -m sim.serve robot=create2 arena=wall                  # a virtual Create: prints the pty to open
    python -m transfer.live experiment=lightbump_transfer adviser=frozen port=/dev/pts/0 duration_s=10 behaviour=spin_constant
    python -m transfer.live experiment=reflex_control adviser=frozen reflex=bump reflex.source=adviser behaviour=wander port=/dev/pts/0 duration_s=40
    python -m transfer.app experiment=lightbump_transfer adviser=frozen real.path=runs/live/<capture>.oi   # replay offline
  Exit codes: 0 duration_s reached or Ctrl-C; 2 a safety stop (a hazard of control.live_stop_on, or the learner
  more than max_backlog_s behind while driving); 1 refused before anything was sent (the message says why), no byte
  for stream_timeout_s, the port gone, or an error; 143 SIGTERM.
template: |
  ${hydra.help.header}
  Config groups (choose with group=option):
  $APP_CONFIG_GROUPS
  ${hydra.help.footer}

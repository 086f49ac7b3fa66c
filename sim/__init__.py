"""PyBullet simulator of the iRobot Create (Create 1) and Create 2 / Roomba 600.

The simulator records *robot logs*: one row per Open Interface (OI) sensor packet, in the table defined once in
:mod:`irobot.logs.schema`, so that simulated and real sessions are read by the same code.

Modules (data flows top to bottom):

* :mod:`sim.config` -- typed configuration (dataclasses) and validation; Hydra composes ``conf/sim/{robot,arena,
  behaviour,domain,physics}`` into it.  Every physical number lives in config or in the URDFs, not in code.
* :mod:`sim.urdf` -- writes ``sim/assets/<robot>.urdf`` from the robot config (``python -m sim.urdf``).
* :mod:`sim.arena` -- the floor (tiles, tape strips) as a reflectance map, walls and objects as bodies.
* :mod:`sim.robot` -- the robot body in PyBullet: collision set-up, wheel motors (slip, lag), joint read-out.
* :mod:`sim.sensors` -- ray geometry of the cliff, wall and light-bump sensors and the models that turn raw ray hits
  into OI units (0-4095 signals, thresholded bits), vectorised over many packets.
* :mod:`sim.oi` -- odometry and drive packets (distance, angle, requested velocity/radius, encoders).
* :mod:`sim.behaviour` -- the protocols: ``spin_random_speed`` (the paper), ``spin_constant`` (the real Roomba
  logs), ``wander``.
* :mod:`sim.simulation` -- one simulation (one PyBullet client): the stepping loop, raw buffers, the log table.
* :mod:`sim.record` / :mod:`sim.snapshot` -- the two Hydra apps (``python -m sim.record``, ``python -m sim.snapshot``),
  thin wrappers over :func:`sim.record.record` and :func:`sim.snapshot.snapshot`; :mod:`sim.cli` lets their command
  lines say ``robot=create2`` for ``sim/robot=create2``.
* :mod:`sim.serve` -- a virtual Create behind a pseudo-terminal speaking the Open Interface
  (``python -m sim.serve``); :mod:`irobot.oi.commands` (the length of every OI command, an incremental command parser)
  and :mod:`irobot.oi.frames` (sensor frames and packet groups) are its protocol.

It imports :mod:`irobot` only (the real-to-sim calibration that fits it to real logs is
:mod:`transfer.sim2real.calibration`, ``python -m transfer.calibrate``).  Every PyBullet call passes ``physicsClientId``, so several simulations can run in one process.
"""
import os
import sys


def _load_pybullet_quietly() -> None:
    """PyBullet's C extension writes ``pybullet build time: ...`` to the process's stderr when it loads, a line in
    every job's console output: load it here once with file descriptor 2 pointed at /dev/null for the import only (an
    import error still raises, as an exception).  Later ``import pybullet`` statements find it loaded."""

    if "pybullet" in sys.modules:
        return
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no usable fd 2 (an embedded interpreter): load it as it is
        import pybullet  # noqa: F401
        return
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        import pybullet  # noqa: F401
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


_load_pybullet_quietly()

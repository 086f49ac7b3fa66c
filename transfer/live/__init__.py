"""Live learning from a Create's serial port (``python -m transfer.live``).

Data flows one way, as offline: bytes from the port -> the capture on disk (``.oi`` + ``.oi.times.csv``) and the
incremental Open Interface parser (:mod:`.parser`, the offline parser of :mod:`irobot.logs.oi` applied to what has
arrived) -> the learning table of the experiment (``question_table``, as offline) -> the topology, one step per
frame (:meth:`gvf.topology.Topology.online`).  So a capture replays offline (``real=oi_stream
real.path=CAPTURE``) to the same predictions.

Modules: :mod:`.config` (the app's schema: the main config plus ``port``, ``duration_s``, ...), :mod:`.link` (the
serial port, the commands sent and the safe stop), :mod:`.parser`, :mod:`.capture`, :mod:`.reader` (the port's
thread: capture, parse, the safety stop -- it never waits for learning), :mod:`.learner` (frames -> predictions),
:mod:`.growth` (a bank that grows while the stream plays: the fit and the training in a worker process),
:mod:`.session` (set-up, the learning loop, signals, the end, MLflow), :mod:`.__main__` (the Hydra app).
"""

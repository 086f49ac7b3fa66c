"""The robot, as data: the bottom layer of the framework, which every other layer may read and which reads none of
them (third-party imports only).

* :mod:`irobot.actions` -- the discrete actions a behaviour or a reflex takes and their wheel commands;
* :mod:`irobot.oi` -- the iRobot Open Interface: command bytes (:mod:`irobot.oi.commands`) and sensor packet bytes,
  stream frames and query answers (:mod:`irobot.oi.frames`);
* :mod:`irobot.logs` -- the robot log table (:mod:`irobot.logs.schema`), its importers (CSV, Open Interface
  captures, ROS 1/2 bags) and writers, validation, the real-log manifests;
* :mod:`irobot.provenance` -- the code version and the content hash of input files;
* :mod:`irobot.paths` -- where the project's config directory ``conf/`` is (the one function that finds it).

Facts: ``shared/reference/create-robot-facts.md`` (robot geometry, Open Interface packets and commands, ROS fields).
"""

"""The iRobot Open Interface (Create 2 OI manual): :mod:`irobot.oi.commands` (the bytes a controller sends: opcodes,
their data lengths, encoders, an incremental parser) and :mod:`irobot.oi.frames` (the bytes a robot sends: sensor
packets, stream frames, Sensors / Query List answers).  The packet table both read is
:data:`irobot.logs.oi.PACKETS`."""

"""The command line for robot logs: ``python -m transfer.logs inspect|convert|fetch`` (``--help``).

The library it drives is :mod:`irobot.logs` (``from irobot.logs import load_log``)."""

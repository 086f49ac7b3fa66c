"""Robot logs: one schema, importers for real iRobot Create recordings, validation, writers.

The rest of the framework reads a log with one call::

    from irobot.logs import load_log
    table, report = load_log(path, format=None, mapping=None)

``table`` is a :class:`pandas.DataFrame`, one row per sensor packet, column ``t`` (seconds,
strictly increasing) and the Open Interface fields under the names of
:data:`irobot.logs.schema.FIELDS` (``bump_left``, ``cliff_left_signal``, ``wall_signal``,
``requested_velocity``, ``left_encoder_counts``, ``light_bump_left_signal``, ...), with the
schema's dtypes; extra columns are kept.  ``report`` (:class:`~irobot.logs.validate.ValidationReport`)
lists every problem found and every change made, the importer's notes and counts (e.g. Open
Interface frames rejected), and ``report.metadata`` (robot, source_format, source_file,
recorded_at, notes, ...).

``format`` is guessed from the extension when None:

* ``parquet`` -- ``*.parquet``, canonical (:mod:`irobot.logs.schema`);
* ``csv`` -- ``*.csv``, canonical: a header of schema field names (:mod:`irobot.logs.tabular`);
* ``oi`` -- ``*.oi`` / ``*.bin``, a raw Open Interface stream capture, with an optional sidecar
  ``*.times.csv`` of host receive times (:mod:`irobot.logs.oi`);
* ``ros1`` -- ``*.bag``; ``ros2`` -- a rosbag2 directory or its ``*.db3`` / ``*.mcap``
  (:mod:`irobot.logs.ros`).

``format`` (or ``mapping``) may instead name a mapping in ``conf/real/`` -- e.g.
``"clemson_lightbump"`` for the real Roomba light-bump logs -- which says how to read a CSV/text
layout (:mod:`irobot.logs.mapped_csv`), which ROS topics to use, and the validation policy
(:mod:`irobot.logs.validate`: error / drop / interpolate / flag per kind of problem).

Bad input raises :class:`LogFormatError` (a ``ValueError``) naming the file, the place and what
was expected.  :func:`save_log` writes any table as parquet, csv, oi, ros1 or ros2.  The command
line is ``python -m transfer.logs inspect|convert|fetch`` (``--help``).
"""

from irobot.logs.loader import load_log, save_log
from irobot.logs.schema import FIELDS, Field, LogFormatError, conform, read_parquet, write_parquet

__all__ = ["load_log", "save_log", "LogFormatError", "FIELDS", "Field", "conform", "read_parquet",
           "write_parquet"]

"""Command line: ``python -m transfer.logs inspect|convert|fetch`` (see ``--help``)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from irobot.logs.fetch import DEFAULT_ROOT, FetchError, available_datasets, fetch
from irobot.logs.loader import BUILTIN_FORMATS, load_log, save_log
from irobot.logs.mapping import available_mappings
from irobot.logs.schema import LogFormatError
from irobot.logs.summary import describe

_FORMAT_HELP = (f"a built-in format ({', '.join(BUILTIN_FORMATS)}), a mapping in conf/real "
                f"({', '.join(available_mappings()) or 'none'}) or the path of a mapping file (PATH.yaml, "
                f"anywhere); guessed from the extension when absent")


def _policy(items: list[str]) -> dict[str, str]:
    out = {}
    for item in items:
        kind, sep, value = item.partition("=")
        if not sep:
            raise argparse.ArgumentTypeError(f"--policy expects KIND=POLICY, got {item!r}")
        out[kind] = value
    return out


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m transfer.logs",
                                description="Inspect and convert iRobot Create robot logs; fetch published ones.")
    sub = p.add_subparsers(dest="command", required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--format", help=_FORMAT_HELP)
    common.add_argument("--robot", choices=("create1", "create2"), help="override the robot of the log")
    common.add_argument("--policy", action="append", default=[], metavar="KIND=POLICY",
                        help="validation policy, e.g. duplicate_timestamp=interpolate, gap=flag, nan=drop "
                             "(repeatable)")
    ins = sub.add_parser("inspect", parents=[common], help="duration, rate, jitter, statistics, problems",
                         description="Print duration, rate and jitter, per-signal statistics and every problem "
                                     "found; problems whose policy is 'error' are listed, not raised.")
    ins.add_argument("path", type=Path)
    ins.add_argument("--plot", type=Path, metavar="OUT.png", help="also save a plot of the signals over time")
    conv = sub.add_parser("convert", parents=[common], help="convert between formats",
                          description="Read IN (validated by policy) and write OUT; the output format is "
                                      "guessed from OUT's extension unless --to is given.")
    conv.add_argument("input", type=Path, metavar="IN")
    conv.add_argument("output", type=Path, metavar="OUT")
    conv.add_argument("--to", choices=BUILTIN_FORMATS, help="output format")
    conv.add_argument("--drop", default="", metavar="COL[,COL...]",
                      help="columns not to write (e.g. left_wheel_speed,right_wheel_speed: no /odom in a bag)")
    fet = sub.add_parser("fetch", help="download a published data set (sha256-verified)",
                         description="Download the files of a data set described in conf/data (e.g. "
                                     "clemson-roomba: the five RoombaCI light-bump logs) and check each "
                                     "against its sha256; files already present with the right hash are "
                                     "kept, a file whose hash does not match is refused.")
    fet.add_argument("dataset", metavar="DATASET",
                     help=f"a data set in conf/data ({', '.join(available_datasets()) or 'none'}) or a PATH.yaml")
    fet.add_argument("--dest", type=Path, metavar="DIR",
                     help=f"where to put the files (default {DEFAULT_ROOT}/DATASET, from the current directory)")
    fet.add_argument("--mirror", metavar="DIR_OR_URL",
                     help="read the same file names from a local folder or an http(s):// base URL instead")
    fet.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "fetch":
            fetch(args.dataset, dest=args.dest, mirror=args.mirror, progress=False if args.no_progress else None)
            return 0
        policy = _policy(args.policy)
        if args.command == "inspect":
            table, report = load_log(args.path, format=args.format, robot=args.robot, policy=policy,
                                     raise_errors=False)
            print(describe(table, report, args.format or report.metadata.get("source_format") or "?"))
            if args.plot:
                from transfer.logs.plot import plot_log  # matplotlib (seconds to import): for --plot only

                plot_log(table, args.plot, title=str(args.path))
                print(f"plot:      {args.plot}")
            return 1 if any(i.action == "error" for i in report.issues) else 0
        table, report = load_log(args.input, format=args.format, robot=args.robot, policy=policy)
        drop = [c for c in args.drop.split(",") if c]
        unknown = [c for c in drop if c not in table.columns]
        if unknown:
            raise ValueError(f"--drop: no column(s) {unknown} in {args.input}")
        table = table.drop(columns=drop)
        meta = {**report.metadata, "converted_from": str(args.input)}
        out = save_log(table, args.output, format=args.to, metadata=meta)
        print(f"{args.input} -> {out}: {len(table)} rows, {len(table.columns)} columns")
        for line in report.notes + report.lines():
            print(f"  {line}")
        return 0
    except (LogFormatError, FetchError, ValueError, argparse.ArgumentTypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""The command line: sub-commands, options and the checks of their values.

Every option is checked where argparse reads it, so a bad value is the same exit code 2 with
argparse's one-line error for every sub-command, before anything is planned.
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

from ..config import MAX_SEED, Selection
from ..errors import InvalidInput
from ..io.export import MAX_CSV_ROWS


@dataclass(frozen=True)
class RunOptions:
    """The options ``plan``, ``plan-many`` and ``demo`` share."""

    seed: int | None = None
    refine: bool = True
    select: Selection | None = None
    rate: float = 1000.0
    ros1: bool = False
    html: bool = False
    quiet: bool = False
    figures: bool = True
    max_rows: int = MAX_CSV_ROWS

    @classmethod
    def of(cls, args: argparse.Namespace) -> RunOptions:
        return cls(
            seed=args.seed,
            refine=not args.no_refine,
            select=args.select,
            rate=args.rate,
            ros1=args.ros1,
            html=args.html,
            quiet=args.quiet,
            figures=not args.no_figures,
            max_rows=args.max_rows,
        )


def _selection(text: str) -> Selection:
    """``--select``: :meth:`Selection.parse`, its error as argparse's."""
    try:
        return Selection.parse(text)
    except InvalidInput as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def _positive(what: str):
    """A parser of a positive, finite number; ``what`` names it in the error."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
        return value

    return parse


def _count(what: str, low: int, high: int | None = None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if value < low or (high is not None and value > high):
            top = f" and <= {high}" if high is not None else ""
            raise argparse.ArgumentTypeError(f"expected {what} >= {low}{top}, got {text!r}")
        return value

    return parse


def _folder(text: str) -> Path:
    if not text.strip():
        raise argparse.ArgumentTypeError(
            "expected the path of an output folder, got an empty string (use . for this folder)"
        )
    return Path(text)


def parser() -> argparse.ArgumentParser:
    """The ``hybridplan`` command's parser."""
    top = argparse.ArgumentParser(
        prog="hybridplan", description="Time-jerk optimal trajectories through via-points."
    )
    commands = top.add_subparsers(dest="command", required=True)
    run = commands.add_parser("plan", help="plan the scenario of a TOML file")
    run.add_argument("scene", type=Path, help="scenario file (TOML; see docs/scenarios.md)")
    many = commands.add_parser(
        "plan-many",
        help="plan several scenario files at once, on local processes or a Dask cluster",
        description="Plan every scenario file, one task per file, and write the files of "
        "`plan` for each into OUT/<file stem>/ (OUT/<stem>_2/, ... for a repeated stem); print "
        "a table of the scenes and write it as OUT/summary.csv. An invalid file is reported "
        "and the others still planned. Exit code 0 when every scene planned, 1 when one had "
        "no feasible trajectory or raised while planning or the summary could not be written, "
        "2 when a file or the output folder was invalid, 130 when interrupted.",
    )
    many.add_argument("scenes", nargs="+", type=Path, metavar="SCENE", help="scenario files (TOML)")
    where = many.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="plan on the Dask cluster of this scheduler (tcp://host:8786); needs the "
        '"hybridplan[dask]" extra',
    )
    where.add_argument(
        "--workers",
        type=_count("a whole number of worker processes", 1),
        default=None,
        metavar="N",
        help="local worker processes (default: one per CPU; 1 plans in this process)",
    )
    many.add_argument(
        "--connect-timeout",
        type=_positive("a positive number of seconds"),
        default=5.0,
        metavar="SECONDS",
        help="with --scheduler: how long to wait for it to answer (default 5 s)",
    )
    demo = commands.add_parser("demo", help="plan the paper benchmark on its defaults")
    for sub in (run, many, demo):
        sub.add_argument("--out", required=True, type=_folder, help="directory for the outputs")
        sub.add_argument(
            "--seed",
            type=_count("a seed, a whole number", 0, MAX_SEED),
            default=None,
            help="override the scenario's seed",
        )
        sub.add_argument(
            "--no-refine", action="store_true", help="the swarm alone (no Ipopt refinement)"
        )
        sub.add_argument(
            "--select",
            type=_selection,
            default=None,
            metavar="RULE",
            help="which member to select (override the scenario's): knee (the fuzzy "
            "compromise), fastest, time<=T (the smoothest within T s) or jerk<=J (the fastest "
            "within S2 <= J rad/s^3)",
        )
        sub.add_argument(
            "--rate",
            type=_positive("a positive, finite rate in Hz"),
            default=1000.0,
            help="trajectory.csv and joint_trajectory.json sample rate (Hz, 1000)",
        )
        sub.add_argument(
            "--ros1",
            action="store_true",
            help="joint_trajectory.json with ROS 1 durations (secs, nsecs) instead of ROS 2's "
            "(sec, nanosec)",
        )
        sub.add_argument(
            "--max-rows",
            type=_count("a whole number of rows", 1),
            default=MAX_CSV_ROWS,
            metavar="N",
            help="the most rows trajectory.csv may have, checked before planning against the "
            f"longest motion the interval bounds allow (default {MAX_CSV_ROWS:,})",
        )
        sub.add_argument(
            "--html",
            action="store_true",
            help="also write animation.html: the motion in 3-D with a time slider (one "
            "self-contained page, about 5 MB)",
        )
        sub.add_argument("--quiet", action="store_true", help="no progress and no summary")
        sub.add_argument(
            "--no-figures",
            action="store_true",
            help="write result.json and trajectory.csv only, no PNG plots (faster for batches)",
        )
    return top

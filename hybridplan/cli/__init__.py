"""The ``hybridplan`` command: plan a scenario file, many at once, or the paper benchmark.

    hybridplan plan SCENE.toml --out DIR [--seed N] [--no-refine] [--select RULE] [--rate HZ]
                    [--ros1] [--html] [--max-rows N] [--quiet] [--no-figures]
    hybridplan plan-many SCENE.toml... --out DIR [--scheduler ADDRESS | --workers N]
                         [--connect-timeout SECONDS] [--seed N] [--no-refine] [--select RULE]
                         [--rate HZ] [--ros1] [--html] [--max-rows N] [--quiet] [--no-figures]
    hybridplan demo --out DIR [--seed N] [--no-refine] [--select RULE] [--rate HZ] [--ros1]
                    [--html] [--max-rows N] [--quiet] [--no-figures]

``plan`` and ``demo`` write ``result.json`` (the front, the selection, metrics, timings, solver
statuses, versions), ``trajectory.csv`` (t and q, qd, qdd, qddd per joint at the rate, in the
scenario's angle units; radians for an arm with a prismatic joint), ``joint_trajectory.json``
(the ROS ``trajectory_msgs/JointTrajectory`` layout at the rate, SI; ROS 2 durations, ROS 1's
with ``--ros1``) and PNG plots (the front, the joints with their limits; with obstacles the
clearance and ``scene.png``, the arm, its path and the obstacles in 3-D) and, with ``--html``,
``animation.html`` (the motion in 3-D with a time slider, one self-contained page), all of them
complete or none (:mod:`hybridplan.io.outputs`). Exit code 0 on success, 1 when no
feasible trajectory exists or the outputs could not be written (a full disk), 2 for an invalid
scenario, option or output folder, 130 when interrupted (Ctrl-C), each failure with a one-line
reason on stderr.

``plan-many`` reads every file first (an invalid one is reported and the others go on), plans
the valid ones with :func:`hybridplan.plan_many` on a local process pool (``--workers``, by
default one process per CPU; one worker plans in this process) or on a Dask cluster
(``--scheduler``), and writes the same files as ``plan`` into ``DIR/<file stem>/`` (a numeric
suffix tells apart files of the same stem), in this process as each scene ends. It prints a
table of the scenes (``DIR/summary.csv`` holds the same), each failure's reason on stderr, and
exits 0 when every scene planned, 1 when one had no feasible trajectory or raised while
planning (or the summary could not be written), 2 when a file or the output folder was invalid
(2 wins over 1), 130 when interrupted.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import HybridplanError
from ..io.scenario import load_scenario
from .arguments import RunOptions, parser
from .many import INVALID, folder_names, run_many
from .single import demo_scenario, run, write_outputs
from .terminal import complain

__all__ = ["RunOptions", "demo_scenario", "folder_names", "main", "parser", "run", "run_many"]
__all__ += ["write_outputs"]

# What a shell reports for a program stopped by SIGINT (128 + 2).
INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``hybridplan`` command with ``argv`` (default ``sys.argv[1:]``); return the exit
    code."""
    args = parser().parse_args(argv)
    options = RunOptions.of(args)
    try:
        if args.command == "plan-many":
            return run_many(
                args.scenes,
                args.out,
                options,
                scheduler=args.scheduler,
                workers=args.workers,
                connect_timeout=args.connect_timeout,
            )
        scenario = demo_scenario() if args.command == "demo" else load_scenario(args.scene)
        return run(scenario, args.out, options)
    except INVALID as error:
        complain(error)
        return 2
    except HybridplanError as error:
        complain(error)
        return 1
    except KeyboardInterrupt:
        # The outputs staged so far were discarded on the way out: nothing is half-written.
        complain("interrupted")
        return INTERRUPTED

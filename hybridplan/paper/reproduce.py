"""What the paper-reproduction scripts share: the run options, the configuration, text tables.

``examples/paper_obstacle_free.py`` and ``examples/paper_obstacles.py`` both run the paper's
swarm settings (overridable for quick runs), optionally refine the swarm's front with Ipopt, and
print aligned tables beside the paper's figures.
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..config import PlannerConfig, SwarmConfig
from ..errors import InvalidInput
from ..optimize.refine import Refinement, SolveKind, SolveOutcome
from ..result import PlanResult
from .data import INTERVAL_BOUNDS

RAD2DEG = float(np.rad2deg(1.0))
REFINE_CHOICES = ("none", "selected", "all")


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {value}")
    return value


def add_run_options(
    parser: argparse.ArgumentParser, *, refine_default: str, refine_note: str = ""
) -> None:
    """``--out`` (required), ``--seed``, the swarm sizes (defaulting to the paper's) and
    ``--refine`` (defaulting to ``refine_default``; ``refine_note`` ends its help text)."""
    if refine_default not in REFINE_CHOICES:
        raise InvalidInput(
            f"refine_default must be one of {', '.join(REFINE_CHOICES)}, got {refine_default!r}"
        )
    defaults = SwarmConfig()
    parser.add_argument("--out", required=True, type=Path, help="directory for the PNG figures")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    options = (
        ("swarm", "size", "swarm size"),
        ("iterations", "iterations", "swarm iterations"),
        ("repository", "repository", "repository size"),
    )
    for name, field, label in options:
        default = getattr(defaults, field)
        parser.add_argument(
            f"--{name}",
            type=_positive_int,
            default=default,
            help=f"{label} (default {default}, the paper's)",
        )
    parser.add_argument(
        "--refine",
        choices=REFINE_CHOICES,
        default=refine_default,
        help="Ipopt refinement of the swarm's front, the hybrid stage (not in the paper): none, "
        "the selected member only, or every member plus the fastest and the smoothest "
        "trajectory and solves in the front's widest gaps "
        f"(default {refine_default}){refine_note}",
    )


def run_config(args: argparse.Namespace, time_scaling: bool = True) -> PlannerConfig:
    """The planner configuration of parsed :func:`add_run_options` options;
    ``time_scaling=False`` is the paper's plain CMOPSO (:meth:`SwarmConfig.plain`: no
    time-scaled copies, no fast leaders, the grid's trimming)."""
    sizes = dict(size=args.swarm, iterations=args.iterations, repository=args.repository)
    swarm = SwarmConfig(**sizes) if time_scaling else SwarmConfig.plain(**sizes)
    return PlannerConfig(
        swarm=swarm, seed=args.seed, interval_bounds=INTERVAL_BOUNDS, refine=args.refine
    )


def refinement_setting(refine: str) -> str:
    """One line saying what ``--refine`` asked for."""
    what = {
        "none": "off (--refine none): the fronts are the swarm's",
        "selected": "Ipopt, the selected member only (--refine selected; not in the paper)",
        "all": "Ipopt, every member plus the fastest and the smoothest trajectory and gap "
        "fillers (--refine all; not in the paper)",
    }
    if refine not in what:
        raise InvalidInput(f"refine must be one of {', '.join(what)}, got {refine!r}")
    return f"refinement: {what[refine]}"


def table(headers: list[str], rows: list[list[str]], indent: str = "  ") -> str:
    """Text table: first column left-aligned, the others right-aligned."""
    widths = [max(len(r[i]) for r in [headers, *rows]) for i in range(len(headers))]

    def line(cells: list[str]) -> str:
        parts = [cells[0].ljust(widths[0])]
        parts += [c.rjust(w) for c, w in zip(cells[1:], widths[1:])]
        return indent + "  ".join(parts).rstrip()

    rule = indent + "  ".join("-" * w for w in widths)
    return "\n".join([line(headers), rule, *(line(r) for r in rows)])


def _value(x: float, digits: int) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else "n/a"


def _change(before: float, after: float, digits: int, relative: bool) -> str:
    if not (math.isfinite(before) and math.isfinite(after)):
        return "n/a"
    d = after - before
    text = f"{d:+.{digits}f}"
    if relative and before != 0:
        text += f" ({100.0 * d / before:+.2f} %)"
    return text


def refinement_table(result: PlanResult) -> str:
    """The swarm's front against the refined (hybrid) one, a :func:`table`.

    Rows: minimum and maximum duration (s), minimum jerk index (deg/s^3), hypervolume (SI,
    s*rad/s^3, with respect to ``Metrics.reference_point``) and normalised, SP and Delta on
    objectives normalised over each front, and the front sizes. Raises :class:`InvalidInput`
    for a result planned without refinement (it has no swarm front to compare with).
    """
    swarm, hybrid = result.swarm_metrics, result.metrics
    if swarm is None or result.swarm_front is None:
        raise InvalidInput(
            "expected a result planned with refine='selected' or 'all' (swarm_metrics set), "
            "got one without refinement"
        )
    rows = []
    for label, name, scale, digits, relative in (
        ("minimum time T (s)", "min_time", 1.0, 4, True),
        ("maximum time T (s)", "max_time", 1.0, 4, True),
        ("minimum jerk index S2 (deg/s^3)", "min_jerk", RAD2DEG, 3, True),
        ("hypervolume (s*rad/s^3)", "hypervolume", 1.0, 4, True),
        ("hypervolume, normalised", "hypervolume_normalized", 1.0, 4, False),
        ("SP, normalised objectives", "sp_normalized", 1.0, 4, False),
        ("Delta, normalised objectives", "delta_normalized", 1.0, 4, False),
    ):
        before = float(getattr(swarm, name)) * scale
        after = float(getattr(hybrid, name)) * scale
        rows.append(
            [
                label,
                _value(before, digits),
                _value(after, digits),
                _change(before, after, digits, relative),
            ]
        )
    sizes = []
    for front in (result.swarm_front, result.front):
        sizes.append((len(front), int(np.sum(front.violation == 0))))
    rows.append(
        [
            "members on the front (feasible)",
            *(f"{n} ({ok})" for n, ok in sizes),
            f"{sizes[1][0] - sizes[0][0]:+d} ({sizes[1][1] - sizes[0][1]:+d})",
        ]
    )
    return table(["quantity", "swarm", "hybrid (refined)", "change"], rows)


def rejection_reason(record: Refinement) -> str:
    """Why a solve was not accepted, in a few words: its :class:`RefineReason`, and how the
    solver ended when it did not converge (equal reasons read the same, to be counted)."""
    text = record.reason.value
    if record.outcome is not SolveOutcome.CONVERGED:
        text += f" ({record.outcome.value}: {record.status})"
    return text


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def refinement_summary(records: Sequence[Refinement], seconds: float) -> str:
    """One line on ``PlanResult.refinements``: the solves accepted, the median solver iterations
    and exchange rounds, the refinement's wall time ``seconds`` and the distinct reasons of the
    solves not accepted, counted."""
    records = tuple(records)
    if not records:
        return f"no solve ({seconds:.3f} s)"
    kinds = Counter(r.kind for r in records)
    nouns = {SolveKind.MEMBER: "member", SolveKind.ANCHOR: "anchor", SolveKind.GAP: "gap filler"}
    parts = [_count(kinds[kind], noun) for kind, noun in nouns.items() if kind in kinds]
    accepted = sum(r.accepted for r in records)
    iterations = float(np.median([r.iterations for r in records]))
    rounds = float(np.median([r.rounds for r in records]))
    line = (
        f"accepted {accepted} of {_count(len(records), 'solve')} ({', '.join(parts)}); "
        f"median per solve {iterations:g} solver iterations in {rounds:g} exchange "
        f"round{'' if rounds == 1 else 's'}; {seconds:.3f} s"
    )
    reasons = Counter(rejection_reason(r) for r in records if not r.accepted)
    if reasons:
        line += "; not accepted: " + ", ".join(f"{n} x {why!r}" for why, n in reasons.most_common())
    return line

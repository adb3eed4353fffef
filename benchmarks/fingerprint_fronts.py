"""Record the planned fronts of the shipped scenes, or compare them with a recording.

A refactoring must not change what the planner returns. This script plans the paper benchmark
and scenes (a), (b), (c) with seed 0, without and with the full refinement, and keeps each
front's intervals, objectives and violations and the selected index. ``--save FILE`` writes
them (numpy ``.npz``); ``--compare FILE`` plans again and reports, per run, whether every array
is bit-identical to the recording (exit code 1 if one is not). Only the public API is used, so
a recording made before a change can be compared after it.

    python benchmarks/fingerprint_fronts.py --save before.npz
    python benchmarks/fingerprint_fronts.py --compare before.npz

``--quick`` uses a tiny swarm (a smoke run: the two commands still pair up, the fronts are not
the defaults').
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

import hybridplan as hp

SCENES = Path(__file__).resolve().parent.parent / "examples" / "scenarios"
RUNS = [
    (name, refine)
    for name in ("paper", "scene_a", "scene_b", "scene_c")
    for refine in ("none", "all")
]
FIELDS = ("intervals", "objectives", "violation", "selected")


def _plan(name: str, refine: str, quick: bool) -> dict[str, np.ndarray]:
    scenario = hp.load_scenario(SCENES / f"{name}.toml")
    config = dataclasses.replace(scenario.config, seed=0, refine=refine)
    if quick:
        swarm = dataclasses.replace(config.swarm, size=10, iterations=3, repository=10)
        config = dataclasses.replace(config, swarm=swarm)
    arguments = scenario.plan_arguments()
    arguments["config"] = config
    result = hp.plan(**arguments)
    front = result.front
    return {
        "intervals": np.asarray(front.intervals),
        "objectives": np.asarray(front.objectives),
        "violation": np.asarray(front.violation),
        "selected": np.asarray(result.selected),
    }


def _digest(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for key in FIELDS:
        h.update(np.ascontiguousarray(arrays[key]).tobytes())
    return h.hexdigest()[:16]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--save", type=Path, help="write the fronts to this .npz file")
    where.add_argument("--compare", type=Path, help="compare the fronts with this .npz file")
    parser.add_argument("--quick", action="store_true", help="tiny swarm (smoke run)")
    args = parser.parse_args(argv)
    recorded = dict(np.load(args.compare)) if args.compare else {}
    saved: dict[str, np.ndarray] = {}
    differing = 0
    for name, refine in RUNS:
        start = time.perf_counter()
        arrays = _plan(name, refine, args.quick)
        seconds = time.perf_counter() - start
        label = f"{name}/refine={refine}"
        line = f"{label:<22} {len(arrays['objectives']):4d} members  {_digest(arrays)}"
        if args.compare:
            same = [
                f"{label}/{key}" in recorded
                and recorded[f"{label}/{key}"].shape == arrays[key].shape
                and recorded[f"{label}/{key}"].tobytes() == arrays[key].tobytes()
                for key in FIELDS
            ]
            verdict = (
                "bit-identical"
                if all(same)
                else "DIFFERS in " + ", ".join(key for key, ok in zip(FIELDS, same) if not ok)
            )
            differing += not all(same)
            line += f"  {verdict}"
        print(f"{line}  ({seconds:.1f} s)", flush=True)
        saved.update({f"{label}/{key}": value for key, value in arrays.items()})
    if args.save:
        np.savez(args.save, **saved)
        print(f"wrote {args.save}")
    return 1 if differing else 0


if __name__ == "__main__":
    sys.exit(main())

"""The shipped footstep map on fresh seeds: its one-step error per sequence kind and input
region, and how many steps exceed its bound (README's "fresh seeds" column).

``python -m robot.fresh_seeds [FIRST LAST] [--steps 400]`` walks seeds FIRST..LAST (default
49..72, none of which the identification fitted or set the bound on: seed 0 and
``robot.step_map.VALIDATION_SEEDS``, 1-48) of both sequence kinds (robot.step_map.SEQUENCES)
from standing and prints JSON.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from robot.biped import Biped
from robot.step_map import region_summary, validation_errors


def fresh_seed_errors(biped: Biped, seeds: tuple[int, ...], steps: int) -> dict:
    """Per sequence kind: the error summary per region [m] (robot.step_map.region_summary) and
    ``above``, the number of steps whose error exceeds ``biped.footstep_map.error_bound``."""
    fmap = biped.footstep_map
    out: dict = {"seeds": list(seeds), "steps": steps, "error_bound": fmap.error_bound}
    for kind, (errors, commands) in validation_errors(biped, fmap, seeds, steps).items():
        out[kind] = {
            "above": int(np.sum(errors > fmap.error_bound)),
            "regions": region_summary(errors, commands, biped.limits),
        }
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m robot.fresh_seeds", description=__doc__)
    parser.add_argument("first", type=int, nargs="?", default=49, help="first seed")
    parser.add_argument("last", type=int, nargs="?", default=72, help="last seed (included)")
    parser.add_argument("--steps", type=int, default=400, help="steps per run")
    args = parser.parse_args(argv)
    if args.last < args.first or args.steps < 1:
        parser.error(
            f"need first <= last and steps >= 1 (got {args.first}..{args.last}, "
            f"--steps {args.steps})"
        )
    seeds = tuple(range(args.first, args.last + 1))
    print(json.dumps(fresh_seed_errors(Biped(), seeds, args.steps), indent=2))


if __name__ == "__main__":  # pragma: no cover
    main()

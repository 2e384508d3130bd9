"""``stepsafe robot identify``: identify the biped's stride model and footstep map.

Runs the closed-loop MuJoCo biped (finite differences and fits, robot.identify) and writes the
result to robot/identified_map.json (or ``--out``), the file ``Biped`` and the planner load.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=["identify"], help="what to do")
    parser.add_argument("--steps", type=int, default=400, help="random steps per run")
    parser.add_argument("--eps", type=float, default=0.02, help="finite-difference step [rad]")
    parser.add_argument("--out", type=Path, default=None, help="output file (default: shipped)")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from controllers.errors import check
    from robot.identified import save_identified
    from robot.identify import identify

    check(args.steps >= 20, "--steps", args.steps, "must be >= 20")
    check(0 < args.eps <= 0.1, "--eps", args.eps, "must be in (0, 0.1]")
    result = identify(steps=args.steps, eps=args.eps)
    path = save_identified(result, args.out)
    summary = {
        "file": str(path),
        "footstep_map": asdict(result.footstep_map),
        "stride": asdict(result.stride),
        "record": result.record,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        fm, st, rec = result.footstep_map, result.stride, result.record
        print(f"wrote {path}")
        print(
            f"footstep map: L={fm.step_length:.4f} m at l={fm.nominal_length:.3f} m, "
            f"length gain={fm.length_gain:.4f}, W={fm.step_width:.4f} m, "
            f"side gain={fm.side_gain:.4f}, heading gain={fm.heading_gain:.4f}, "
            f"bias={fm.heading_bias:+.5f} rad, T={fm.step_time:.3f} s"
        )
        print(
            f"prediction error on held-out seeds {rec['validation_seeds']}, bound "
            f"{1000 * fm.error_bound:.1f} mm (fit and validation, every region, with the tail "
            "margin of robot.step_map.tail_bound):"
        )
        for kind, regions in rec["validation_error"].items():
            print(f"  {kind} sequences:")
            for name, val in regions.items():
                if val["n"]:
                    print(
                        f"    {name:>12} ({val['n']:4d} steps): mean {1000 * val['mean']:.1f} "
                        f"mm, p99 {1000 * val['p99']:.1f} mm, max {1000 * val['max']:.1f} mm"
                    )
        print(
            f"stride model: a={st.a:.4f} b={st.b:.4f} c={st.c:+.5f} "
            f"side offset={st.side_offset:+.4f} rad; DLQR K={rec['dlqr_gain']}, "
            f"rho(A-BK)={rec['closed_loop_spectral_radius']:.3f}"
        )
    return 0

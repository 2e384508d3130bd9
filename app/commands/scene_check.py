"""``stepsafe scene check FILE...``: validate scene files against the schema.

Prints one ``ok`` line per valid file, then the walker's published step limits the planner
parameters were checked against (``StepLimits.describe``, one line each with its unit); the
first invalid file ends the command with one line naming the file, the field, the value and
what was expected (exit code 2). A scene for the MuJoCo model must also start with the whole
standing biped clear of every obstacle (:func:`app.runs.walkers.check_start`); its soles are
checked for either model.
"""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", metavar="FILE", help="scene files (TOML)")


def run(args: argparse.Namespace) -> int:
    from app.runs.walkers import check_start
    from app.scenes.scene import load_scene

    for name in args.files:
        scene = load_scene(name)
        check_start(scene, source=name)
        length = f"{scene.steps} steps" if scene.steps is not None else f"{scene.duration} s"
        print(f"{name}: ok ({len(scene.obstacles)} obstacles, {length}, model {scene.model})")
    from robot.gait_config import GaitConfig

    print("walker limits (robot.gait_config.GaitConfig().limits, both models):")
    for line in GaitConfig().limits.describe():
        print(f"  {line}")
    return 0

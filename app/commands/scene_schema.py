"""``stepsafe scene schema``: print the JSON Schema of the scene format.

It is generated from :data:`app.scenes.format.SCENE`, the same models the validator uses.
"""

from __future__ import annotations

import argparse
import json
import sys


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--indent", type=int, default=2, help="JSON indentation")


def run(args: argparse.Namespace) -> int:
    from app.scenes.format import SCENE
    from app.scenes.schema import json_schema

    json.dump(json_schema(SCENE, title="stepsafe scene"), sys.stdout, indent=args.indent)
    sys.stdout.write("\n")
    return 0

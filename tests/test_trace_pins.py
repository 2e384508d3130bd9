"""Pinned traces: ``stepsafe play`` writes these exact bytes for a few shipped scenes.

Refactors must not change what a run does; a change of behaviour (a new barrier, a re-identified
footstep map) shows here and updates the pins deliberately, in the same commit, saying why. The
digests are SHA-256 of ``trace.csv`` and ``trace.json`` as ``stepsafe play SCENE --model MODEL
--no-plot`` writes them (solve times are kept out of both, so they are reproducible).
"""

from __future__ import annotations

import hashlib

import pytest

from app.commands.cli import main

PINS = [
    (
        "step",
        "crowd",
        "8d368f4c526ae9c50836030b89cb21c993a9003be2ef3fc06139e7e291333fef",
        "5ca8b4df4ee662befb2cd5e71a39b366d64a7534eabe9a869b0690a1a50299da",
    ),
    (
        "step",
        "fig8",
        "7735552aca2f88c84ab701f59603c7ec68ef52a470641e97e1fe8338f077fc68",
        "7bd24bdd6f5ab76b02c8c47ae36461b12cbe0fcf73b89b8577bf20929e1bebc3",
    ),
    (
        "step",
        "narrow_passage",
        "4d7230bcbd47e45d7e30cb3fed59811bdda3b37ae37b7037992c7aea09703892",
        "9ff43a97752e8efcf5fc1fff653aece9a37d275830c286af25eed186dac531c6",
    ),
    (
        "mujoco",
        "fig8",
        "d686627b484544f4a2bb0c3001c579f6335c9467483efeb0f201a45529c434e0",
        "e78eff46b5576f573497e2c90313a78665992e194f3360376c1613d085c923fe",
    ),
]


@pytest.mark.parametrize(("model", "scene", "csv_sha", "json_sha"), PINS)
def test_shipped_trace_bytes_are_pinned(model, scene, csv_sha, json_sha, tmp_path, capsys):
    out = tmp_path / scene
    code = main(["play", scene, "--model", model, "--out", str(out), "--no-plot"])
    capsys.readouterr()
    assert code == 0
    digest = {
        f: hashlib.sha256((out / f).read_bytes()).hexdigest() for f in ("trace.csv", "trace.json")
    }
    assert digest == {"trace.csv": csv_sha, "trace.json": json_sha}

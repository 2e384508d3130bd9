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
        "6156bc4f762ac277dc777bb6489a78365e7a597dec8378e385305a0ca0fb6ea3",
        "40902ba3bed6edb1dec378035414c61407f7f46604f709142d08a0cd9171c55c",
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
        "80acde57c18c080ad741a90bc593fbdf6a0dcc5248e8a01c96d808d2257e1c8f",
        "5eb75a47c2b5dacfe1c6a520434015b4d4734db387853b10b1d253933961f4cb",
    ),
    (
        "mujoco",
        "fig8",
        "64cc8b2b70498b4707211271dbde67a19896a853a38f45be3f5142922171633c",
        "2d90c277abebe84a63ab65b12a2b5eaf5b34b3cc03265b70eb5c8258d5e99a81",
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

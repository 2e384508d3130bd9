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
        "e9a8380fd15836b8d4ae405b230eb6bb94414b106631b793f5061ee67a8a0aef",
        "ff1b608be33a4a7608b597ed1f1a9062dda32b9d427b8ceb84a21324212e065c",
    ),
    (
        "step",
        "fig8",
        "193583dbe46c1b4bc92fa3fe3c1d8990f7a0f871a281a75076c575a17d5876b6",
        "5e7ca8aebd4cfa0ff487cdebf7f49b99ac315c6eca0d9bf556bc3f5494796756",
    ),
    (
        "step",
        "narrow_passage",
        "e24732da3c2d9995013c88776e2a8017bb31c6e4b05357cd4444edf321044c75",
        "b4aca69c8c76dfeace801257535f0b91c8b0095438dfcefbcbffeff7e72b7ae8",
    ),
    (
        "mujoco",
        "fig8",
        "7f9fb4374fecc28fb00a1c74f99d15ca0c4445aa6eda023d65978d8c3ae3e83f",
        "173460341224d09b0b25d504abbcc923f6df6b3ceaf15d395cb0f9d2ff7771ee",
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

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
        "84940395caa557d0934083d5408f99da2f7d79e80c8b5079d2da785c1475f455",
        "b0c72a10343246a8a53fce5586519a7fba7a1453d688821d9035935d80b6c011",
    ),
    (
        "step",
        "fig8",
        "193583dbe46c1b4bc92fa3fe3c1d8990f7a0f871a281a75076c575a17d5876b6",
        "9f9d82e190ddb06e881a28d2e17692b3d80cb0a429c0afe2b178b434d1e00c60",
    ),
    (
        "step",
        "narrow_passage",
        "e24732da3c2d9995013c88776e2a8017bb31c6e4b05357cd4444edf321044c75",
        "0eaf0cd613a6ebabff761c16e9b4c876ac8110da7953d4e6bca804a6dd136653",
    ),
    (
        "mujoco",
        "fig8",
        "7f9fb4374fecc28fb00a1c74f99d15ca0c4445aa6eda023d65978d8c3ae3e83f",
        "7942a488297c746246cc28f068721f3ece89639afcebf86df8c7fc719df701ae",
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

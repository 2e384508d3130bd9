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
        "b49cdfa8792c4de8f416605e963ce261cda5df7ab2e677a507c205313fe23207",
        "4ebd150e107b6cd3a6c5120b4afba9be2c6f9e5e913d034848630300cfaeef4c",
    ),
    (
        "step",
        "fig8",
        "411e53e3ded31d303784d81c7f5735de56758a09b1013f93c8d592f2bad1a58a",
        "0e68a64e21d48e0cbbac2d64db2845b732271deeafaccc837bbbed33fa7caf99",
    ),
    (
        "step",
        "narrow_passage",
        "b73ed0654d2d6bd9ab9d1d86bf22dfd727ed968393ab0a87790af58a2f0648cb",
        "36c60d708c2b629f7af62f23c77fc3733938868c3e2ccb485ada7bf80de0b00c",
    ),
    (
        "mujoco",
        "fig8",
        "bb23c7ae972ab62fdd711691196a1e5abced3b01eb8acd9039f0c16fe2e09728",
        "793bff96bd379a6241739186ddfb586523d0aa2b89074d0aa81ff5ea540ad3f2",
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

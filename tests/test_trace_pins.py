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
        "7d4c3c8a498f26039c9ea646a15ec1c942f3d3acf800b88051e27c930d28b290",
        "2ff1e80ac7b4b316c5a04351ead407598d431d3fdb02c9ae05be4bddd0deec99",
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
        "d452f49fe5f0dda67f9ccd545072d07586737907995237e5d32c7c22b86cf6fd",
        "7dbb91d1f9efd8b41b7917c1431cca8e2a0c9b209124bd269ba732f4f904d32c",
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

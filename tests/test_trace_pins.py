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
        "b13fef08cbdbb79e6ca17cdf47e593e9d68c8f60f9d342ee53edb02f26e82b39",
        "29f185e71cf1740aacdc1a3d971c26e5b9dec5ff87d3977380d9ff00078799a6",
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
        "d29a2a66af1cac4c9d4683262cea793eadcf170890bc305c98065a6c5016baf1",
        "048ca23a8c6b8f3b79cff55a469551b2677a3723b92cca0056c4e2c0ef232f20",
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

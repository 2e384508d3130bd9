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
        "24ef0a8b77d040c8a77b0074c25e825112786de7728fad693ac728faef5ec941",
        "388e939b62c3d1de929d530e5f5aaf9b295404e3fae89992575c1c018d178dbe",
    ),
    (
        "step",
        "fig8",
        "24b7a66441a196a7d5f26569ba581793c8d57d05a6808da07b61359837df82d8",
        "b329a14c82fc8ee8f3ac603cd92416dee036c214db7b4ea517534ee13846ce54",
    ),
    (
        "step",
        "narrow_passage",
        "dc79d27f31e030e309e4c12264aee815110d78ccc6a623d146064071938a0be9",
        "435513ff3e7e571aaaad3158fffb643fad596a6626cfc62be5066ffb14e28b0e",
    ),
    (
        "mujoco",
        "fig8",
        "2df43f7b530066397ead1e5425e776a5a51a5973189dfb03b24343edc76257f9",
        "58fc492f12d0893eded649f924c274667c439069f17e5a6cc154b595c070f182",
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

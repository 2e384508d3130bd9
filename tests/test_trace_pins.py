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
        "23bf7023e432f4c0e770c8bdb05f00093faa893e0c82a443188fa2bac5c0c744",
        "49dcc382ef3e8354d7128ffe2748bc6803cbca8a43144006f0c39cfb01d3fdae",
    ),
    (
        "step",
        "fig8",
        "7735552aca2f88c84ab701f59603c7ec68ef52a470641e97e1fe8338f077fc68",
        "205125f1531b733b5fb2c030a69e63e2e88aaef008c352896dc6d73583b86254",
    ),
    (
        "step",
        "narrow_passage",
        "1911860a536d7bfc3c62862e20e5023f050f40fdcfbbc750086b4f0a7b2defb0",
        "29f123590277f8f546097b60789655b44e6b07a6846e08a2343bb8b9a64e8e2c",
    ),
    (
        "mujoco",
        "fig8",
        "8ae6e25abc143ebbdc80cbb2d7d3a527d513fec57d2fd6861ec4775acd8babd4",
        "ce1028b4ff68f07d09518b68f90e7b5a30c7224d187ab0ae8a4141c4253dab99",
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

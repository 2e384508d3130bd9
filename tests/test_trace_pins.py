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
        "2e8a6a217ec747540f458f1a01626e2eff2dc13f2944538e3ee0d138f7ec2997",
        "bd6d2a9069d73cfc177191ef17c1545e12d511f79ee660208b05fac220f59c8e",
    ),
    (
        "step",
        "fig8",
        "193583dbe46c1b4bc92fa3fe3c1d8990f7a0f871a281a75076c575a17d5876b6",
        "a9f6de0ec5377dbc560ac1780525bb1aab3e0b236e90d3974ff8cd1701943032",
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
        "a896214762f7ea347c31519d0e19d96847fded1e46b1a2392d86c81a163c4569",
        "5796b29082330de3cf7e7460c963086609b7f7c4f7ab85ed40ad62a56b397774",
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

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
        # session 13: walking on out of a mover's lane (search_hold._walk_on) changes the
        # crowd's run: 77 -> 73 steps, both to the end, sole clearance 0.123 -> 0.128 m
        "47d21c3a66138a854860a6c504aa653f1ce4cbee7427c32a59a5cbf6fbf39560",
        "86e9076cd367bb26188f50e340af872520b5cbd10eed2399f261e1895d7b7f32",
    ),
    (
        "step",
        "fig8",
        "641fafae70873daa41edb09aa2a8055981587838747f99eeb35d2c76f2ac3953",
        "e1c1be193726f896c8920f720cba4d55bd5e51ac73acfe5801b26a23a541385a",
    ),
    (
        "step",
        "narrow_passage",
        "f0d4c61570de2ee115c223c364934c722d179bf077c748ae3c15c6e9ff277c39",
        "a21ec07dac2b61c01cf3bbb56f2be5989cd06114db0045002264cc3c82fa224b",
    ),
    (
        "mujoco",
        "fig8",
        "64cc8b2b70498b4707211271dbde67a19896a853a38f45be3f5142922171633c",
        "d263dd9518a14a5341420c35ebcd4a1bef4d90fc8fd08cbe3d0bf251964222bd",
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

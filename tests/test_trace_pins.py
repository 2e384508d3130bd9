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
        "32c67f17a5853df2a1a6be217ff7377f41e1fcd93dbe7ea6b9baed05f68431e3",
        "f88369674086b37ae20e6ca335daae9eba83a9db5a666ac746e44a30b90bb79f",
    ),
    (
        "step",
        "fig8",
        "193583dbe46c1b4bc92fa3fe3c1d8990f7a0f871a281a75076c575a17d5876b6",
        "b1faa796696be717d2d5cda129c76545983dfc5b26415fa5080beba6c15c16b8",
    ),
    (
        "step",
        "narrow_passage",
        "e24732da3c2d9995013c88776e2a8017bb31c6e4b05357cd4444edf321044c75",
        "b5183875be372eaa6708d6d2da3b92bfd65dfa7fc0821467798f878b7f59f9cc",
    ),
    (
        "mujoco",
        "fig8",
        "7f9fb4374fecc28fb00a1c74f99d15ca0c4445aa6eda023d65978d8c3ae3e83f",
        "5027142cbdf454fba98b5b45f770deeacceae623a706bc00a0fc13fa3fa27f2f",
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

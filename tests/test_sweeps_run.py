"""Running sweeps: local processes and a Dask LocalCluster give the same rows, an interrupted
sweep (SIGINT, SIGTERM) resumes without losing or duplicating a row, a failing scene is an
error row, and a saved failing scene replays byte for byte with ``stepsafe play``."""

import dataclasses
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.commands.cli import main
from app.sweeps.family import loads_sweep
from app.sweeps.jobs import WALL_FIELDS, sweep_jobs
from app.sweeps.runner import ROWS, read_rows, run_sweep

ROOT = Path(__file__).resolve().parents[1]

# Short paths; a wall across some of them so that some runs get stuck and are saved.
SMALL = """
name = "small"
count = 6
[run]
length_factor = 1.5
stuck_steps = 10
[path]
kinds = { line = 1, sine = 1 }
length = [2.0, 3.0]
[obstacles]
count = [1, 3]
semi_axis = [0.2, 1.2]
along = [0.4, 0.7]
placement = { on_path = 1 }
motion = { static = 1, head_on = 1, crossing = 1 }
[[planners]]
name = "a"
[[planners]]
name = "wide"
margin = 0.1
"""


def _strip(rows):
    return {r["key"]: {k: v for k, v in r.items() if k not in WALL_FIELDS} for r in rows}


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    jobs = sweep_jobs(loads_sweep(SMALL, source="small.toml"))
    result = run_sweep(jobs, out, workers=2)
    assert (result.done, result.interrupted) == (len(jobs), False)
    return jobs, out


def test_dask_local_cluster_gives_the_rows_of_the_local_pool(local_run, tmp_path):
    import distributed

    jobs, out = local_run
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        result = run_sweep(jobs, tmp_path, scheduler=cluster.scheduler_address)
    assert result.done == len(jobs) == 12
    local, dask = _strip(read_rows(out)), _strip(read_rows(tmp_path))
    assert local == dask
    assert any(r["stuck"] for r in local.values())
    for name in sorted(os.listdir(out / "failures")):
        assert (out / "failures" / name).read_bytes() == (tmp_path / "failures" / name).read_bytes()


def test_a_saved_failing_scene_replays_byte_for_byte(local_run, tmp_path, capsys):
    _, out = local_run

    def failed(r):
        return r["stuck"] or r["blocked"] or r["collisions"] or r["falls"]

    saved = [r for r in read_rows(out) if r.get("saved")]
    assert saved and all(failed(r) for r in saved)
    assert {r["key"] for r in saved} == {r["key"] for r in read_rows(out) if failed(r)}
    for r in saved[:3]:
        scene = out / r["saved"]
        main(["play", str(scene), "--out", str(tmp_path / r["key"]), "--no-plot"])
        replay = (tmp_path / r["key"] / "trace.csv").read_bytes()
        assert replay == scene.with_name(scene.stem + ".trace.csv").read_bytes()
    capsys.readouterr()


def test_a_failing_scene_becomes_an_error_row(tmp_path):
    jobs = sweep_jobs(loads_sweep(SMALL, source="small.toml"), n=2)
    # The worker meets a scene that does not load: the row says why, the others run.
    toml = re.sub(r"gamma = [0-9.]+", "gamma = 7.0", jobs[1].scene_toml, count=1)
    broken = dataclasses.replace(jobs[1], scene_toml=toml)
    result = run_sweep([jobs[0], broken, *jobs[2:]], tmp_path, workers=2)
    rows = {r["key"]: r for r in read_rows(tmp_path)}
    assert result.done == len(rows) == len(jobs)
    err = rows[broken.key]["error"]
    assert err.startswith(f"SceneError: {broken.key}: planner.gamma = 7.0: must be <= 1")
    assert rows[broken.key]["success"] is False
    assert all(r["error"] is None for k, r in rows.items() if k != broken.key)
    assert main(["sweep", "report", str(tmp_path), "--no-plot"]) == 0


def test_rows_already_there_need_resume(tmp_path, capsys):
    (tmp_path / ROWS).write_text('{"key": "x"}\n')
    code = main(["sweep", "run", "static_clutter", "--n", "1", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err
    assert err == (
        f"stepsafe: error: {tmp_path / ROWS}: already holds 1 rows (use --resume, or another "
        "--out)\n"
    )


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_an_interrupted_sweep_resumes_without_losing_or_duplicating_rows(tmp_path, sig):
    sweep = tmp_path / "small.toml"
    sweep.write_text(SMALL.replace("count = 6", "count = 24"))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "app", "sweep", "run", str(sweep), "--workers", "2"]
    cmd += ["--out", str(out), "--no-report"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(read_rows(out)) < 4:
        time.sleep(0.05)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted; continue with --resume" in err
    before = (out / ROWS).read_bytes()
    first = read_rows(out)
    assert 4 <= len(first) < 48  # it stopped part-way
    resumed = subprocess.run(
        [*cmd, "--resume"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr
    after = (out / ROWS).read_bytes()
    assert after.startswith(before)  # nothing finished was lost or rewritten
    keys = [r["key"] for r in read_rows(out)]
    expected = [j.key for j in sweep_jobs(loads_sweep(sweep.read_text(), source="s"))]
    assert sorted(keys) == sorted(expected)  # each run exactly once
    runs = [json.loads(line) for line in (out / "runs.jsonl").read_text().splitlines()]
    assert [r["interrupted"] for r in runs] == [True, False]
    assert runs[1]["skipped"] == len(first)


def test_a_killed_sweep_resumes_to_the_rows_of_an_uninterrupted_run(local_run, tmp_path):
    # SIGKILL: no clean-up runs, the last line may be cut short; --resume drops it and runs
    # what is missing, and the rows are those of the sweep that was never interrupted.
    jobs, full = local_run
    sweep = tmp_path / "small.toml"
    sweep.write_text(SMALL)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "app", "sweep", "run", str(sweep), "--workers", "2"]
    cmd += ["--out", str(out), "--no-report"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(read_rows(out)) < 3:
        time.sleep(0.02)
    proc.kill()
    proc.wait(timeout=60)
    killed = len(read_rows(out))
    assert 3 <= killed < len(jobs)
    resumed = subprocess.run(
        [*cmd, "--resume"], cwd=ROOT, env=env, capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr
    rows = read_rows(out)
    assert len(rows) == len(jobs)
    assert _strip(rows) == _strip(read_rows(full))


def test_planners_and_traces_choose_what_runs_and_what_is_saved(local_run, tmp_path, capsys):
    _, full = local_run
    sweep = tmp_path / "small.toml"
    sweep.write_text(SMALL.replace("count = 6", "count = 3"))
    out = tmp_path / "all"
    args = ["sweep", "run", str(sweep), "--workers", "1", "--no-report", "--planners", "wide"]
    assert main([*args, "--out", str(out), "--traces", "all"]) == 0
    rows = read_rows(out)
    assert [r["key"] for r in rows] == [f"small.{s}.wide.step" for s in range(3)]
    same = {k: {f: v for f, v in r.items() if f != "saved"} for k, r in _strip(rows).items()}
    before = _strip(read_rows(full))
    assert same == {k: {f: v for f, v in before[k].items() if f != "saved"} for k in same}
    for r in rows:  # every run's scene and trace, failed ones where they always go
        folder = "failures" if (r["stuck"] or r["blocked"] or r["collisions"]) else "traces"
        assert r["saved"] == f"{folder}/{r['key']}.toml"
        assert (out / folder / f"{r['key']}.trace.csv").exists()
    assert main([*args, "--out", str(tmp_path / "none"), "--traces", "none"]) == 0
    assert sorted(os.listdir(tmp_path / "none")) == ["rows.jsonl", "runs.jsonl"]
    capsys.readouterr()
    assert main([*args[:-1], "wide,paper", "--out", str(tmp_path / "x")]) == 2
    assert capsys.readouterr().err == (
        "stepsafe: error: --planners = 'wide,paper': 'paper' is not a planner setting of "
        f"{sweep} (it has: a, wide)\n"
    )

"""``stepsafe play`` and ``stepsafe scene``: files written, exit codes, one-line errors, quiet
output when piped, and Ctrl-C keeping a valid partial trace."""

import csv
import io
import json
import os
import shutil
import signal
from pathlib import Path

import pytest

from app.commands.cli import main
from app.runs.progress import Progress
from app.runs.session import Session

SCENES = Path(__file__).resolve().parent.parent / "static_scenes"


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_play_writes_trace_plot_and_summary(tmp_path, capsys):
    code, out, err = run_cli(
        capsys,
        "play",
        "fig7b",
        "--model",
        "step",
        "--steps",
        "20",
        "--out",
        str(tmp_path / "a"),
        "--json",
    )
    assert code == 0, err
    summary = json.loads(out)
    assert summary["steps"] == 20 and summary["collisions"] == 0 and summary["model"] == "step"
    assert set(summary["solve_time"]) == {"p50_ms", "p90_ms", "p99_ms", "max_ms"}
    files = {p.name for p in (tmp_path / "a").iterdir()}
    assert files == {"trace.csv", "trace.json", "timings.csv", "summary.json", "run.png"}
    assert (tmp_path / "a" / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = list(csv.DictReader(io.StringIO((tmp_path / "a" / "trace.csv").read_text())))
    assert len(rows) == 20
    timings = list(csv.DictReader(io.StringIO((tmp_path / "a" / "timings.csv").read_text())))
    assert [int(r["step"]) for r in timings] == list(range(20))
    assert err == ""  # piped: no progress bar


def test_play_twice_gives_byte_identical_trace_files(tmp_path, capsys):
    for d in ("a", "b"):
        code, _, _ = run_cli(
            capsys, "play", "crowd", "--steps", "30", "--no-plot", "--out", str(tmp_path / d)
        )
        assert code == 0
    for name in ("trace.csv", "trace.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_play_folder_prints_one_table(tmp_path, capsys):
    for name in ("fig5", "corridor"):
        shutil.copy(SCENES / f"{name}.toml", tmp_path / f"{name}.toml")
    code, out, _ = run_cli(capsys, "play", str(tmp_path), "--model", "step", "--steps", "10")
    assert code == 0
    lines = out.strip().splitlines()
    assert lines[0].split()[:4] == ["scene", "model", "steps", "end"]
    assert [line.split()[0] for line in lines[1:]] == ["corridor", "fig5"]


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "stepsafe: error: missing.toml: no such file\n"),
        (
            "steps = [\n",
            "stepsafe: error: missing.toml: invalid TOML: Invalid value (at end of document)\n",
        ),
        (
            'steps = 3\n[path]\nkind = "line"\n'
            "[[obstacles]]\ncenter = [0, 0]\nsemi_axes = [1, 1]\n",
            "stepsafe: error: missing.toml: robot = [0.0, 0.0]: must not start inside "
            "obstacles[0] (its sole reaches 1.000 m into it)\n",
        ),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, monkeypatch, capsys, content, message):
    monkeypatch.chdir(tmp_path)
    if content is not None:
        (tmp_path / "missing.toml").write_text(content)
    code, out, err = run_cli(capsys, "play", "missing.toml")
    assert (code, out, err) == (2, "", message)


def test_ctrl_c_keeps_the_trace_so_far(tmp_path, monkeypatch, capsys):
    real_step = Session.step

    def step(self):
        if len(self.trace.rows) == 7:
            raise KeyboardInterrupt
        return real_step(self)

    monkeypatch.setattr(Session, "step", step)
    out_dir = tmp_path / "cut"
    code, _, err = run_cli(capsys, "play", "fig5", "--model", "step", "--out", str(out_dir))
    assert code == 130
    assert err == f"stepsafe: interrupted after 7 steps; the trace so far is in {out_dir}\n"
    doc = json.loads((out_dir / "trace.json").read_text())
    assert len(doc["rows"]) == 7 and doc["summary"]["interrupted"] is True
    assert len(list(csv.DictReader(io.StringIO((out_dir / "trace.csv").read_text())))) == 7


def test_second_ctrl_c_while_writing_still_leaves_every_file(tmp_path, monkeypatch, capsys):
    """A double Ctrl-C: the first stops the run, the second lands while the plot is drawn; it
    waits until every file is written."""
    import app.runs.plot

    real_step, real_plot = Session.step, app.runs.plot.plot_run

    def step(self):
        if len(self.trace.rows) == 7:
            raise KeyboardInterrupt
        return real_step(self)

    def plot(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGINT)
        return real_plot(*args, **kwargs)

    monkeypatch.setattr(Session, "step", step)
    monkeypatch.setattr(app.runs.plot, "plot_run", plot)
    out_dir = tmp_path / "cut"
    code, _, err = run_cli(capsys, "play", "fig5", "--model", "step", "--out", str(out_dir))
    assert code == 130
    assert err == (
        "stepsafe: finishing the output files first\n"
        f"stepsafe: interrupted after 7 steps; the trace so far is in {out_dir}\n"
    )
    names = ("run.png", "summary.json", "timings.csv", "trace.csv", "trace.json")
    assert sorted(p.name for p in out_dir.iterdir()) == list(names)
    assert len(json.loads((out_dir / "trace.json").read_text())["rows"]) == 7
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored


def test_ctrl_c_while_starting_up_is_one_line(monkeypatch, capsys):
    """Building the parser imports every command module: a Ctrl-C then is no traceback."""
    import app.commands.cli

    def interrupted(name):
        raise KeyboardInterrupt

    monkeypatch.setattr(app.commands.cli.importlib, "import_module", interrupted)
    assert run_cli(capsys, "play", "fig5") == (130, "", "stepsafe: interrupted\n")


def test_scene_check_and_schema(tmp_path, capsys):
    fig8 = str(SCENES / "fig8.toml")
    code, out, _ = run_cli(capsys, "scene", "check", fig8)
    assert code == 0
    assert out.splitlines()[0] == f"{fig8}: ok (1 obstacles, 80 steps, model mujoco)"
    assert out.splitlines()[1].startswith("walker limits (robot.gait_config.GaitConfig()")
    bad = tmp_path / "crowd.toml"
    bad.write_text(
        'steps = 3\n[path]\nkind = "line"\n[[obstacles]]\ncenter = [5, 0]\n'
        "semi_axes = [0.3, -0.2]\n"
    )
    code, out, err = run_cli(capsys, "scene", "check", str(bad))
    assert code == 2
    assert err == f"stepsafe: error: {bad}: obstacles[0].semi_axes[1] = -0.2: must be >= 0.01\n"
    code, out, _ = run_cli(capsys, "scene", "schema")
    schema = json.loads(out)
    assert code == 0 and schema["title"] == "stepsafe scene"
    assert schema["properties"]["obstacles"]["items"]["additionalProperties"] is False


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_progress_bar_draws_only_on_a_terminal():
    tty, pipe = _Tty(), io.StringIO()
    for stream in (tty, pipe):
        bar = Progress(10, label="x", stream=stream, hz=1e9)
        for i in range(1, 11):
            bar.update(i)
        bar.close()
    assert pipe.getvalue() == ""
    assert "10/10 steps" in tty.getvalue() and "ETA" in tty.getvalue()
    assert Progress(10, stream=tty).line(now=None).startswith("[")


@pytest.mark.parametrize(
    ("fig", "pngs", "keys"),
    [
        ("fig5", {"fig5.png"}, ["fig5"]),
        ("fig7", {"fig7a.png", "fig7b.png"}, ["fig7a", "fig7b"]),
        ("fig8", {"fig8.png", "fig8_track.png"}, ["fig8"]),
    ],
)
def test_paper_figures_write_pngs_traces_and_summary(tmp_path, capsys, fig, pngs, keys):
    code, out, _ = run_cli(
        capsys, "paper", fig, "--model", "step", "--steps", "25", "--out", str(tmp_path), "--json"
    )
    assert code == 0
    summary = json.loads(out)
    assert list(summary) == keys
    for s in summary.values():
        assert s["collisions"] == 0 and s["falls"] == 0 and s["steps"] <= 25
        assert {"min_clearance_m", "path_rms_m", "infeasible_steps", "solve_time"} <= set(s)
    assert pngs <= {p.name for p in tmp_path.iterdir()}
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    for key in keys:
        assert (tmp_path / key / "trace.csv").exists()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_real_sigint_keeps_a_valid_trace(tmp_path, signum):
    """A real Ctrl-C (SIGINT) or SIGTERM mid-run, with stderr on a terminal so the progress bar
    shows."""
    import os
    import pty
    import subprocess
    import sys
    import time

    scene = tmp_path / "long.toml"  # a path too long to finish before the signal
    text = (SCENES / "fig5.toml").read_text().replace("x_end = 8.0", "x_end = 9000.0")
    scene.write_text(text)
    out_dir = tmp_path / "cut"
    cmd = [
        sys.executable,
        "-m",
        "app",
        "play",
        str(scene),
        "--model",
        "step",
        "--steps",
        "100000",
        "--no-plot",
        "--out",
        str(out_dir),
    ]
    master, slave = pty.openpty()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=slave)
    os.close(slave)
    seen, deadline = b"", time.monotonic() + 60
    while b"steps/s" not in seen and time.monotonic() < deadline:
        seen += os.read(master, 4096)
    proc.send_signal(signum)
    proc.wait(timeout=60)
    tail = b""
    try:
        while chunk := os.read(master, 4096):
            tail += chunk
    except OSError:  # the pty reports EIO once the child has closed it
        pass
    os.close(master)
    assert proc.returncode == 130
    doc = json.loads((out_dir / "trace.json").read_text())
    n = len(doc["rows"])
    assert n > 0 and doc["summary"]["interrupted"] is True
    assert f"interrupted after {n} steps; the trace so far is in {out_dir}".encode() in tail
    assert len(list(csv.DictReader(io.StringIO((out_dir / "trace.csv").read_text())))) == n


def test_ctrl_c_during_a_paper_figure_keeps_the_trace(tmp_path, monkeypatch, capsys):
    real_step = Session.step

    def step(self):
        if len(self.trace.rows) == 4:
            raise KeyboardInterrupt
        return real_step(self)

    monkeypatch.setattr(Session, "step", step)
    with pytest.raises(SystemExit) as info:
        main(["paper", "fig5", "--model", "step", "--out", str(tmp_path)])
    assert info.value.code == 130
    err = capsys.readouterr().err
    assert (
        err == f"stepsafe: interrupted after 4 steps; the trace so far is in {tmp_path / 'fig5'}\n"
    )
    assert len(json.loads((tmp_path / "fig5" / "trace.json").read_text())["rows"]) == 4


def test_fig8_snapshots_cover_start_end_and_the_encounter():
    from types import SimpleNamespace

    from app.runs.figures.fig8 import snapshot_steps

    clear = [5.0] * 10 + [0.9, 0.5, 0.2, 0.4, 0.8] + [5.0] * 10
    trace = SimpleNamespace(rows=[SimpleNamespace(clearance=c) for c in clear])
    steps = snapshot_steps(trace, 6)
    assert steps[0] == 0 and steps[-1] == 24 and 12 in steps and len(steps) == 6
    assert all(10 <= k <= 14 for k in steps[1:-1])

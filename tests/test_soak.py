"""``stepsafe bench soak`` for half a minute: JSON only on stdout, the loop advanced in every
window, no traceback and no fault under random edits from two tabs."""

from __future__ import annotations

import json

from app.commands.cli import main


def test_bench_soak_reports_memory_time_per_window_and_tracebacks(capsys):
    assert main(["bench", "soak", "--minutes", "0.5", "--clients", "2", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)  # all of stdout is the report
    assert report["minutes"] == 0.5 and report["clients"] == 2
    windows = report["windows"]
    assert len(windows) == 3
    assert all(w["end_s"] >= 10.0 * (i + 1) for i, w in enumerate(windows))
    assert all(w["sim_advanced_s"] > 0.0 for w in windows)  # the loop never stopped
    rss = report["rss_mb"]
    assert rss["start"] > 0 and rss["end"] > 0 and isinstance(rss["slope_mb_per_min"], float)
    assert report["tracebacks"] == {"logged": 0, "printed": 0}
    assert report["faults"] == 0 and report["client_reconnects"] == 0
    assert "GuiUpdateMessage" in report["sent"] and report["client_packets"] > 0
    assert set(report["sent"]) <= {
        "GuiUpdateMessage",
        "TransformControlsUpdateMessage",
        "ScenePointerMessage",
        "ViewerCameraMessage",
        "FileTransferStartUpload",
        "ShareUrlRequest",
    }


def test_bench_soak_refuses_bad_options_in_one_line(capsys):
    assert main(["bench", "soak", "--minutes", "0"]) == 2
    assert capsys.readouterr().err == "stepsafe: error: --minutes = 0.0: must be > 0\n"

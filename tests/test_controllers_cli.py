"""``stepsafe paper fig2`` and ``stepsafe bench controllers`` end to end (small runs)."""

import csv
import json

from app.commands.cli import main


def test_fig2_writes_figures_and_csv_and_a_json_summary(tmp_path, capsys):
    out = tmp_path / "fig2"
    assert main(["paper", "fig2", "--out", str(out), "--steps", "15", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    for name in ("fig2a", "fig2b"):
        assert (out / f"{name}.png").stat().st_size > 10_000
        with (out / f"{name}.csv").open() as fh:
            rows = list(csv.DictReader(fh))
        assert len(rows) == 5 * 2 * 16  # 5 initial states, with and without the CBF, x_0..x_15
        s = summary[name]
        assert s["steps"] == 15
        assert s["statuses"] == {"optimal": 5 * 15}
        assert s["min_h"] >= -1e-9  # the barrier keeps every run safe ...
        assert s["min_h_clf_only"] < 0  # ... which the CLF alone does not
        cbf_h = [float(r["h"]) for r in rows if r["controller"] == "cbf_clf"]
        assert abs(min(cbf_h) - s["min_h"]) <= 1e-9
        assert set(s["solve_ms"]) == {"p50", "p90", "p99"}


def test_fig2_refuses_a_bad_gamma_with_one_line(tmp_path, capsys):
    code = main(["paper", "fig2", "--out", str(tmp_path), "--gamma", "1.5"])
    assert code == 2
    assert capsys.readouterr().err == "stepsafe: error: gamma = 1.5: must be in (0, 1]\n"


def test_bench_controllers_reports_every_path_against_the_rebuilt_baseline(capsys):
    assert main(["bench", "controllers", "--steps", "2", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["programs"] == 2 * 5 * 2
    assert set(result["paths"]) == {"rebuilt", "dpp", "clarabel", "nlp", "exact"}
    assert result["paths"]["rebuilt"]["speedup_vs_rebuilt"] == 1.0
    for name, path in result["paths"].items():
        assert path["statuses"] == {"optimal": result["programs"]}, name
        assert path["max_abs_du_vs_exact"] < 1e-3, name
        assert path["median_ms"] <= path["p99_ms"]

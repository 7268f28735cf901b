"""benchmarks/plot_curves.py: validation curves read from a run directory, and the panels' ranges."""

from __future__ import annotations

import json

from helpers.scripts import load_script


def test_runs_are_read_as_samples_seen_and_zoom_keeps_close_runs_apart(tmp_path):
    pc = load_script("benchmarks/plot_curves.py")
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"batch_size": 8}))
    (run / "metrics.csv").write_text("step,loss,val_success,val_wrong_object\n"
                                     "10,1.0,,\n500,0.9,0.755,0.18\n1000,0.8,0.7783,0.1517\n")
    points = pc.read_run(run, offset=100)
    assert [p["samples"] for p in points] == [4100, 8100]  # only validation rows, offset added
    assert abs(points[1]["val_success"] - 77.83) < 1e-9

    lo, hi = pc.axis_range([75.5, 77.8])
    assert lo == 0.0 and hi > 77.8
    lo, hi = pc.axis_range([75.5, 77.8], zoom=True)
    assert 70 < lo < 75.5 and 77.8 < hi < 85
    assert pc.axis_range([], zoom=True) == (0.0, 100.0)

    out = tmp_path / "curves.png"
    assert pc.main([f"a={run}", f"b={run}+50", "--out", str(out), "--zoom"]) == 0
    assert out.stat().st_size > 0

"""psdrx.model_report: the report pipeline runs end to end (quick mode) and writes its files."""

import json

import pytest

from psdrx import model_report as report


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_report_quick(tmp_path, capsys):
    assert report.main(["--quick", "--out", str(tmp_path)]) == 0
    # a line per finished stage (and every 20 s while one runs)
    said = capsys.readouterr().out
    for k in range(1, 5):
        assert f"[model-report] {k} of 4 done: " in said, said
    md = (tmp_path / "model_report.md").read_text()
    for png in ("table6.png", "circle.png", "gold_snr.png"):
        assert (tmp_path / png).stat().st_size > 1000
        assert png in md
    data = json.loads((tmp_path / "model_report.json").read_text())
    assert len(data["table6"]) == 9 and len(data["gold"]) == 6
    for row in data["table6"] + data["gold"]:
        assert row["crlb_rms_mm"] > 0 and row["avg"] >= 0
    assert abs(data["circle"]["fitted_radius_mm"] - 500.0) < 5.0

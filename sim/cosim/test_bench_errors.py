"""The demo's bench-error section (psdrx.demo.bench_errors): the seed's experiments with a
real bench's lens, PSD and template errors, solved by the C application as the seed
calibrated and psdrx calibrated. Needs the host build of psdrx (make sw-host)."""

import numpy as np
import pytest

from psdrx import workbench
from psdrx.demo import bench_errors as be, rtlchain
from psdrx.geometry import Lens


@pytest.fixture(scope="module")
def exe():
    return rtlchain.client_cmd("host")[0]


@pytest.fixture(scope="module")
def quick(exe, tmp_path_factory):
    return be.run(exe, tmp_path_factory.mktemp("bench"), quick=True)


def test_psdrx_calibration_beats_the_seeds_on_every_calibration_limited_row(quick):
    res, err3 = quick
    rows, ok = be.verdict(res)
    assert [r for r in rows if r["calibration_limited"]], rows
    assert ok, rows
    # the Table 3 errors are the ones of the workbench: 9 points x 2 angles x 100
    assert err3["seed_calibrated"].shape == (9, 2, 100)


def test_the_seed_column_lands_in_the_seeds_millimetres_and_psdrx_near_the_truth(quick):
    res, _ = quick
    c = res["circle"]["circle"]
    # the seed: 496.644 mm fitted radius, 2.2 mm RMSE; an error source switched off or a frame
    # mix-up (receiver frame against template frame) moves these far away
    assert 485.0 < c["seed_calibrated"]["radius_mm"] < 499.5
    assert 1.0 < c["seed_calibrated"]["rmse_mm"] < 10.0
    assert abs(c["psdrx_calibrated"]["radius_mm"] - 500.0) < 1.0
    assert c["psdrx_calibrated"]["rmse_mm"] < 1.0
    t6 = res["table6"][0]
    assert t6["seed_calibrated"]["avg"] > 5 * t6["psdrx_calibrated"]["avg"]


def test_an_ideal_receiver_needs_no_calibration(exe, tmp_path):
    # no bench errors: both columns agree and sit at the template's limit, far below the
    # bench device's seed column
    res, _ = be.run(exe, tmp_path, quick=True,
                    device=workbench.Device(lens=Lens(), sheet=None, blur=False))
    c = res["circle"]
    for col in be.COLUMNS:
        assert c[col]["avg"] < 1.0, c
    assert abs(c["seed_calibrated"]["avg"] - c["psdrx_calibrated"]["avg"]) < 0.5
    assert abs(c["circle"]["seed_calibrated"]["radius_mm"] - 500.0) < 1.0


def test_the_report_section_has_both_columns_and_every_table(quick, tmp_path):
    res, _ = quick
    text = "\n".join(be.section(res, "table3_cdf.png"))
    for s in ("as the seed calibrated", "psdrx calibrated", "Seed Table 3", "Circle r = 500",
              "Seed Table 6", "Seed Table 9", "section 4", "table3_cdf.png"):
        assert s in text, s
    # every number of the circle table is the measured one
    assert f"{res['circle']['circle']['psdrx_calibrated']['radius_mm']:.3f}" in text
    assert np.isfinite(res["circle"]["crlb_mm"])

# Geometric calibration of PSD + lens: psdrx calibrate-intrinsics, the bench error sources
# (sim/psdrx/workbench.py, psd.Sheet) and the seed's Table 3 workbench in two columns.
.PHONY: bench-calib test-calib
bench-calib: $(SETUP) sw-host ## calibrate-intrinsics on bench data + seed Table 3 AoA workbench (seed vs psdrx calibrated) -> build/bench/calib.json
	@mkdir -p $(BUILD)/bench
	@$(PY) -m psdrx.bench.calib --psdrx $(BUILD)/host/psdrx --out $(BUILD)/bench/calib.json
BENCH_TARGETS += bench-calib

test-calib: $(SETUP) ## intrinsics calibration and bench error sources (numpy side, OpenCV oracle)
	@cd $(TOP) && $(PY) -m pytest -q sim/tests/test_intrinsics.py

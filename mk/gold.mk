# Gold-code path: hdl/gold/, sim/psdrx/hw/gold.py, sim/tb/gold_*/, sim/psdrx/bench/gold.py
GOLD_SRC := $(sort $(wildcard $(TOP)/hdl/gold/*.v)) $(TOP)/hdl/common/psdrx_sat_shift.v

# psdrx_gold_path with the product parameters (4 slots x 4 channels, n <= 10, 100 samples
# per half chip) is the block counted in the synth report.
$(eval $(call hdl_block,gold_path,psdrx_gold_path,$(GOLD_SRC),,))

.PHONY: bench-gold test-gold
bench-gold: $(SETUP) ## Gold path benchmark (Table 9 analogue, bit-exact model + RTL latency) -> build/bench/gold.json
	@mkdir -p $(BUILD)/bench
	$(PY) -m psdrx.bench.gold --out $(BUILD)/bench/gold.json
BENCH_TARGETS += bench-gold

test-gold: $(SETUP) ## only the Gold path tests (model and cocotb, Icarus + Verilator)
	$(PY) -m pytest -n $(PYTEST_JOBS) sim/tb/gold_path sim/tests/test_gold_model.py

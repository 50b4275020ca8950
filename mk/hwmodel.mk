# Compiled kernels of the bit-exact models (sim/psdrx/hw/*.c, loaded by psdrx.hw.native through
# ctypes). The models build the library on first use as well; this target builds it up front.

.PHONY: hw-native
hw-native: $(SETUP) ## compile the bit-exact models' C kernels (sim/psdrx/hw/*.c) into build/native
	@$(PY) -m psdrx.hw.native

.PHONY: bench-models
bench-models: $(SETUP) hw-native ## CPU s per s of signal: scenario simulator, tone and Gold models -> build/bench/models.json
	@mkdir -p $(BUILD)/bench
	$(PY) -m psdrx.bench.models --out $(BUILD)/bench/models.json
BENCH_TARGETS += bench-models

# PCPA front end (seed 000): 16-photodiode circular array -- model, bench, 16-channel tone path.
# Python: sim/psdrx/pcpa, tests: sim/tests/test_pcpa*.py, sim/tb/pcpa_*;
# C: sw_arm/src/pcpa.c and the subcommands sw_arm/cli/cmd_pcpa.c (test: sw_arm/cmake/pcpa.cmake),
# docs/pcpa.md.

# The same tone-path RTL built for the array: 16 channels, 1 MS/s per channel (DECIM = 5 ->
# 200 kS/s filter rate), four tone bands.
PCPA_TONE_SRC := $(if $(TONE_SRC),$(TONE_SRC),hdl/tone/psdrx_tone_path.v hdl/tone/psdrx_cic_decim.v \
                 hdl/tone/psdrx_iir_bank.v hdl/tone/psdrx_sumsq.v hdl/common/psdrx_sat_shift.v)
PCPA_TONE_G   := -GNCH=16 -GNBANDS=4 -GDECIM=5
PCPA_TONE_CH  := -chparam NCH 16 -chparam NBANDS 4 -chparam DECIM 5
$(eval $(call hdl_block,tone_path_16ch,psdrx_tone_path,$(PCPA_TONE_SRC),$(PCPA_TONE_G),$(PCPA_TONE_CH)))

.PHONY: test-pcpa bench-pcpa
test-pcpa: $(SETUP) ## PCPA model tests and the 16-channel tone-path cocotb test (Icarus + Verilator)
	$(PY) -m pytest -n $(PYTEST_JOBS) sim/tests/test_pcpa.py sim/tb/pcpa_tone16

bench-pcpa: $(SETUP) sw-host ## PCPA bearing (LS/FD vs noise, reflection, tilt), room localisation, C estimates/s -> build/bench/pcpa.json
	@mkdir -p $(BUILD)/bench
	@$(PY) -m psdrx.pcpa.vectors $(BUILD)/bench/pcpa_golden >/dev/null
	@$(BUILD)/host/test_pcpa $(BUILD)/bench/pcpa_golden --bench > $(BUILD)/bench/pcpa_c.json
	$(PY) -m psdrx.pcpa.bench --out $(BUILD)/bench/pcpa.json --c-bench $(BUILD)/bench/pcpa_c.json
BENCH_TARGETS += bench-pcpa

# C: sw_arm/CMakeLists.txt includes cmake/pcpa.cmake, so `make test-sw` runs the PCPA ctest
# (golden vectors from the numpy reference, 1e-9) on the host with ASan/UBSan and on the ARM
# build under qemu-arm; the benchmark uses the -O2 host build.

# Icarus 11 in plain Verilog-2005 mode with the 16-channel parameters
.PHONY: lint-iverilog-pcpa
lint-iverilog-pcpa: $(SETUP) ## iverilog -g2005 elaboration of the tone path with NCH=16, DECIM=5
	@mkdir -p $(BUILD)/lint
	@echo "[lint] iverilog -g2005 tone path NCH=16 DECIM=5"
	@iverilog -g2005 -Wall -o $(BUILD)/lint/tone16.vvp -s psdrx_tone_path \
	  -Ppsdrx_tone_path.NCH=16 -Ppsdrx_tone_path.NBANDS=4 -Ppsdrx_tone_path.DECIM=5 $(PCPA_TONE_SRC)
LINT_TARGETS += lint-iverilog-pcpa

# Tone path (hdl/tone), shared primitives (hdl/common), ADC capture and test source (hdl/adc).
TONE_SRC := hdl/tone/psdrx_tone_path.v hdl/tone/psdrx_cic_decim.v hdl/tone/psdrx_iir_bank.v \
            hdl/tone/psdrx_sumsq.v hdl/common/psdrx_sat_shift.v
COMMON_SRC := hdl/common/psdrx_sat_shift.v hdl/common/psdrx_sync_bit.v hdl/common/psdrx_async_fifo.v
ADC_SRC := hdl/adc/psdrx_adc_frontend.v hdl/adc/psdrx_adc_capture.v hdl/adc/psdrx_test_source.v \
           hdl/common/psdrx_async_fifo.v hdl/common/psdrx_sync_bit.v

$(eval $(call hdl_block,psdrx_tone_path,psdrx_tone_path,$(TONE_SRC),,))
$(eval $(call hdl_block,psdrx_async_fifo,psdrx_async_fifo,$(COMMON_SRC),,))
$(eval $(call hdl_block,psdrx_adc_frontend,psdrx_adc_frontend,$(ADC_SRC),,))

# Icarus 11 in plain Verilog-2005 mode (-g2005, as the cocotb testbenches are built)
.PHONY: lint-iverilog-tone
lint-iverilog-tone: $(SETUP) ## iverilog -g2005 elaboration of the tone, common and ADC blocks
	@mkdir -p $(BUILD)/lint
	@echo "[lint] iverilog -g2005 tone/common/adc"
	@iverilog -g2005 -Wall -o $(BUILD)/lint/tone.vvp -s psdrx_tone_path $(TONE_SRC)
	@iverilog -g2005 -Wall -o $(BUILD)/lint/common.vvp -s psdrx_async_fifo $(COMMON_SRC)
	@iverilog -g2005 -Wall -o $(BUILD)/lint/adc.vvp -s psdrx_adc_frontend $(ADC_SRC)
LINT_TARGETS += lint-iverilog-tone

.PHONY: test-tone bench-tone
test-tone: $(SETUP) ## tone-path model tests; cocotb tests of the tone path, ADC capture and test source (Icarus + Verilator)
	$(PY) -m pytest -n $(PYTEST_JOBS) sim/tb/tone_path sim/tb/tone_sat_shift sim/tb/adc_capture \
	  sim/tb/adc_frontend sim/tests/test_tone_model.py

bench-tone: $(SETUP) ## tone-path impact-point RMSE vs CRLB (bit-exact model) -> build/bench/tone.json
	@mkdir -p $(BUILD)/bench
	$(PY) -m psdrx.bench.tone --out $(BUILD)/bench/tone.json
BENCH_TARGETS += bench-tone

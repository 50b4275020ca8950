# Shared rule templates used by the area fragments (mk/<area>.mk).

# Python tests (pytest.ini): the model, generator and tool tests (sim/tests) and every cocotb
# testbench (sim/tb, built and run on Icarus and Verilator by sim/tb/runner.py).
PYTEST_JOBS ?= 2
PYTEST_ARGS ?=
.PHONY: test-py
test-py: $(SETUP) ## pytest: model tests and cocotb testbenches (Icarus + Verilator)
	$(PY) -m pytest -n $(PYTEST_JOBS) $(PYTEST_ARGS)
TEST_TARGETS += test-py

# $(call hdl_block,NAME,TOP,SOURCES,VERILATOR_PARAMS,YOSYS_CHPARAMS)
#   lint-NAME : verilator --lint-only -Wall on TOP built from SOURCES (-GNAME=V params)
#   synth-NAME: yosys synth_xilinx -family xc7 -> build/synth/NAME.stat.json
# NAME is the key under which the block appears in build/synth/utilization.json.
YOSYS ?= yosys
define hdl_block
.PHONY: lint-$(1) synth-$(1)
lint-$(1): $(SETUP)
	@echo "[lint] $(1)"
	@verilator --lint-only -Wall --top-module $(2) $(4) $(3)
synth-$(1): $(SETUP)
	@mkdir -p $(BUILD)/synth
	@echo "[synth] $(1) (yosys synth_xilinx -family xc7)"
	@$(YOSYS) -q -l $(BUILD)/synth/$(1).log \
	  -p "read_verilog -defer $(3); hierarchy -top $(2) $(5); synth_xilinx -family xc7 -flatten; tee -q -o $(BUILD)/synth/$(1).stat.json stat -json"
LINT_TARGETS  += lint-$(1)
SYNTH_TARGETS += synth-$(1)
HDL_BLOCKS    += $(1)
endef

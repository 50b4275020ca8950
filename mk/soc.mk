# SoC integration: register map (regs/psdrx.rdl -> Verilog/C/Python/Markdown), AXI4-Lite
# register block, psdrx_top, device-tree overlay, Vivado bitstream for the MicroZed.

# hdl/soc/gen/ holds the RTL that scripts/regmap/gen.py generates (`make regs`)
SOC_GEN_DIR   := hdl/soc/gen
SOC_CTRL_SRCS := $(SOC_GEN_DIR)/psdrx_ctrl.v $(SOC_GEN_DIR)/psdrx_regs.v hdl/soc/psdrx_axil_slave.v \
                 hdl/soc/psdrx_snap_ram.v
REGMAP_OUT    := $(SOC_GEN_DIR)/psdrx_regs.v $(SOC_GEN_DIR)/psdrx_ctrl.v sw_arm/include/psdrx_regs.h \
                 sim/psdrx/regs.py docs/regmap.md

.PHONY: regs regs-check dtbo bitstream

regs: $(SETUP) ## regenerate register file, C header, Python constants, docs/regmap.md from regs/psdrx.rdl
	$(PY) scripts/regmap/gen.py

regs-check: $(SETUP) ## fail if the generated register-map files differ from regs/psdrx.rdl
	$(PY) scripts/regmap/gen.py --check

$(eval $(call hdl_block,soc_ctrl,psdrx_ctrl,$(SOC_CTRL_SRCS),,))

DTBO := $(BUILD)/dts/psdrx-overlay.dtbo
dtbo: $(DTBO) ## compile the device-tree overlay dts/psdrx-overlay.dts -> build/dts/psdrx-overlay.dtbo
$(DTBO): dts/psdrx-overlay.dts
	@mkdir -p $(dir $@)
	dtc -@ -I dts -O dtb -o $@ $<

# Vivado: non-project batch build. PART=7010|7020 selects the MicroZed variant.
MICROZED ?= 7010
VIVADO_OUT := $(BUILD)/vivado/microzed$(MICROZED)
bitstream: ## Vivado: block design + synth + impl + timing check -> bitstream, .bit.bin, XSA (MICROZED=7010|7020)
	@if ! command -v vivado >/dev/null 2>&1; then \
	  echo "bitstream: error: 'vivado' is not on PATH. Install Vivado (2022.2 or newer, with" >&2; \
	  echo "           Zynq-7000 support), source <vivado>/settings64.sh, then run 'make bitstream'." >&2; \
	  exit 1; \
	fi
	@mkdir -p $(VIVADO_OUT)
	cd $(VIVADO_OUT) && vivado -mode batch -nojournal -nolog -notrace \
	  -source $(TOP)/scripts/vivado/build.tcl -tclargs $(TOP) $(MICROZED) $(VIVADO_OUT)

# The whole PL top (ADC frontend + core: register block, tone path, Gold path).
SOC_TOP_SRCS := $(sort $(wildcard hdl/soc/*.v $(SOC_GEN_DIR)/*.v hdl/adc/*.v hdl/tone/*.v hdl/gold/*.v hdl/common/*.v))
$(eval $(call hdl_block,soc_top,psdrx_top,$(SOC_TOP_SRCS),,))

# The whole PL top in Icarus 11's plain Verilog-2005 mode (the cocotb runner uses -g2012);
# a warning fails it as an error does. Without PSDRX_XILINX (the simulators' view).
.PHONY: lint-iverilog-soc_top
lint-iverilog-soc_top: $(SETUP) ## iverilog -g2005 -Wall elaboration of the whole PL (psdrx_top); warnings fail
	@mkdir -p $(BUILD)/lint
	@echo "[lint] iverilog -g2005 psdrx_top"
	@out=$$(iverilog -g2005 -Wall -o $(BUILD)/lint/soc_top.vvp -s psdrx_top $(SOC_TOP_SRCS) 2>&1); \
	  rc=$$?; if [ -n "$$out" ]; then echo "$$out" >&2; exit 1; fi; exit $$rc
LINT_TARGETS += lint-iverilog-soc_top

# The whole PL except the Gold path: psdrx_top with psdrx_gold_path read as a black box
# (its result vectors are free inputs), i.e. what the register block, tone path, ADC
# frontend and glue cost on their own. Key soc_top_nogold in build/synth/utilization.json.
SOC_NOGOLD_SRCS := $(sort $(wildcard hdl/soc/*.v $(SOC_GEN_DIR)/*.v hdl/adc/*.v hdl/tone/*.v hdl/common/*.v))
.PHONY: synth-soc_top_nogold
synth-soc_top_nogold: $(SETUP) ## yosys: psdrx_top with the Gold path as a black box -> build/synth/soc_top_nogold.stat.json
	@mkdir -p $(BUILD)/synth
	@echo "[synth] soc_top_nogold (yosys synth_xilinx -family xc7, psdrx_gold_path black box)"
	@$(YOSYS) -q -l $(BUILD)/synth/soc_top_nogold.log \
	  -p "read_verilog -lib hdl/gold/psdrx_gold_path.v; read_verilog -defer $(SOC_NOGOLD_SRCS); hierarchy -top psdrx_top; synth_xilinx -family xc7 -flatten; tee -q -o $(BUILD)/synth/soc_top_nogold.stat.json stat -json"
SYNTH_TARGETS += synth-soc_top_nogold

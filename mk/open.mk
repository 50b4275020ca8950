# Open FPGA flow for the MicroZed's xc7z010clg400-1: yosys synth_xilinx -> nextpnr-himbaechel
# (xilinx) -> FASM -> frames (scripts/openflow/xray_frames.py) -> xc7frames2bit -> .bit, and
# .bit.bin for the Linux FPGA manager. Tools: `make setup-open` (scripts/openflow/
# setup_open.sh, pinned Debian unstable packages in a private prefix). Timing is Project
# X-Ray's approximate model, not sign-off: the Vivado build (`make bitstream`) is the reference.

OPEN      := $(BUILD)/open
OPEN_PART := xc7z010clg400-1
# the toolchain cache survives `make clean`; CI and a second run reuse it
OPEN_CACHE ?= $(shell d=/var/cache/psdrx-open; mkdir -p $$d 2>/dev/null && test -w $$d && echo $$d || echo $(BUILD)/open-cache)
OPEN_BIN  := $(OPEN_CACHE)/bin
OPEN_DB   := $(OPEN_CACHE)/prjxray-db
OPEN_STAMP := $(OPEN_CACHE)/.installed
OPEN_SRCS := $(sort $(wildcard hdl/common/*.v hdl/adc/*.v hdl/tone/*.v hdl/gold/*.v hdl/soc/*.v hdl/soc/gen/*.v)) \
             hdl/openflow/psdrx_axi3_lite.v hdl/openflow/psdrx_open_top.v
OPEN_PY   := scripts/openflow
# the static (electrostatic) placer: HeAP legalisation of psdrx_top takes minutes per iteration
OPEN_NEXTPNR_ARGS ?= --placer static

.PHONY: setup-open bitstream-open timing-report test-open

setup-open: ## open flow: install nextpnr-himbaechel-xilinx + Project X-Ray (pinned, private prefix)
	@bash scripts/openflow/setup_open.sh $(OPEN_CACHE)

# fallback when a pinned nextpnr binary has left Debian unstable: build it and its xc7z010
# chip database from the pinned Debian source package (tens of CPU-minutes; not in make test)
.PHONY: setup-open-src
setup-open-src: ## open flow fallback: nextpnr-himbaechel-xilinx + chipdb built from the pinned Debian source package
	@nice -n 10 bash scripts/openflow/build_nextpnr_src.sh $(OPEN_CACHE) 2

$(OPEN_STAMP): scripts/openflow/setup_open.sh scripts/openflow/packages.lock
	@bash scripts/openflow/setup_open.sh $(OPEN_CACHE)

# synthesis: the whole PL with the PS7 top, BUFG/ODDR clocking (PSDRX_XILINX) as in Vivado;
# -nosrl: delay lines stay in flip-flops (35,200 on the part, about a quarter in use) and
# leave the LUT sites, the resource psdrx_top is short of, to logic
$(OPEN)/psdrx_top.json: $(OPEN_SRCS) | $(SETUP)
	@mkdir -p $(OPEN)
	@echo "[open] yosys synth_xilinx -flatten -nosrl -arch xc7 (psdrx_open_top)"
	@t0=$$(date +%s); nice -n 5 $(YOSYS) -q -l $(OPEN)/yosys.log -p "read_verilog -DPSDRX_XILINX -defer $(OPEN_SRCS); \
	  hierarchy -top psdrx_open_top; synth_xilinx -flatten -nosrl -arch xc7 -top psdrx_open_top; \
	  tee -q -o $(OPEN)/yosys_stat.json stat -json; write_json $@.tmp" && \
	  echo $$(( $$(date +%s) - t0 )) > $(OPEN)/yosys.seconds
	@mv $@.tmp $@

$(OPEN)/psdrx_open.xdc: $(OPEN)/psdrx_top.json constraints/psdrx_microzed.xdc constraints/psdrx_open.xdc $(OPEN_PY)/xdc_open.py
	@$(PY) $(OPEN_PY)/xdc_open.py $< psdrx_open_top constraints/psdrx_microzed.xdc constraints/psdrx_open.xdc $@

# place & route (one run; ~3 GB, several CPU-minutes)
$(OPEN)/psdrx_top.fasm: $(OPEN)/psdrx_top.json $(OPEN)/psdrx_open.xdc $(OPEN_STAMP)
	@echo "[open] nextpnr-himbaechel-xilinx --device $(OPEN_PART) (log: $(OPEN)/nextpnr.log)"
	@t0=$$(date +%s); nice -n 5 $(OPEN_BIN)/nextpnr-xilinx --device $(OPEN_PART) \
	  --chipdb $(OPEN_CACHE)/chipdb-xc7z010.bin --json $< -o xdc=$(OPEN)/psdrx_open.xdc \
	  -o fasm=$@.tmp --report $(OPEN)/nextpnr_report.json --timing-allow-fail $(OPEN_NEXTPNR_ARGS) \
	  > $(OPEN)/nextpnr.log 2>&1 || { tail -20 $(OPEN)/nextpnr.log >&2; exit 1; }; \
	  echo $$(( $$(date +%s) - t0 )) > $(OPEN)/nextpnr.seconds
	@mv $@.tmp $@

$(OPEN)/psdrx_top.frames: $(OPEN)/psdrx_top.fasm $(OPEN_PY)/xray_frames.py
	@echo "[open] FASM -> frames (scripts/openflow/xray_frames.py)"
	@$(PY) $(OPEN_PY)/xray_frames.py assemble --db $(OPEN_DB) --part $(OPEN_PART) $< $@

$(OPEN)/psdrx_top.bit: $(OPEN)/psdrx_top.frames
	@echo "[open] xc7frames2bit -> $@"
	@$(OPEN_BIN)/xc7frames2bit --part_file $(OPEN_DB)/zynq7/$(OPEN_PART)/part.yaml \
	  --part_name $(OPEN_PART) --frm_file $< --output_file $@

$(OPEN)/psdrx_top.bit.bin: $(OPEN)/psdrx_top.bit $(OPEN_PY)/bitbin.py
	@$(PY) $(OPEN_PY)/bitbin.py $< $@

bitstream-open: $(OPEN)/psdrx_top.bit $(OPEN)/psdrx_top.bit.bin ## open flow: yosys + nextpnr + Project X-Ray -> build/open/psdrx_top.bit, .bit.bin
	@ls -l $^

$(OPEN)/tools.json: $(OPEN_STAMP)
	@{ printf '{"yosys": "%s", ' "$$($(YOSYS) -V)"; \
	   printf '"nextpnr": "%s", ' "$$($(OPEN_BIN)/nextpnr-xilinx --version 2>&1 | head -1 | tr -d '"')"; \
	   printf '"chipdb_sha256": "%s", ' "$$(sha256sum $(OPEN_CACHE)/chipdb-xc7z010.bin | cut -d' ' -f1)"; \
	   printf '"prjxray": "%s", ' "$$(awk '$$1=="prjxray"{print $$2}' scripts/openflow/packages.lock)"; \
	   printf '"prjxray_database": "%s", ' "$$(awk '$$1=="prjxray-database"{print $$2}' scripts/openflow/packages.lock)"; \
	   printf '"part": "$(OPEN_PART)"}\n'; } > $@

timing-report: $(OPEN)/psdrx_top.fasm $(OPEN)/tools.json ## open flow: Fmax per clock + placed utilisation -> build/open/timing.json (approximate, not sign-off)
	@$(PY) $(OPEN_PY)/timing_report.py $(OPEN)/nextpnr_report.json $(OPEN)/psdrx_top.fasm $(OPEN)/yosys_stat.json \
	  $(OPEN)/tools.json $(OPEN)

# the bitstream read back with bitread holds exactly the FASM's features (+ the part's required ones)
$(OPEN)/roundtrip.ok: $(OPEN)/psdrx_top.bit $(OPEN)/psdrx_top.fasm $(OPEN_PY)/xray_frames.py
	@echo "[open] bitread round trip"
	@$(OPEN_BIN)/bitread -part_file $(OPEN_DB)/zynq7/$(OPEN_PART)/part.yaml -z -y \
	  -o $(OPEN)/psdrx_top.bits $(OPEN)/psdrx_top.bit > /dev/null
	@$(PY) $(OPEN_PY)/xray_frames.py check --db $(OPEN_DB) --part $(OPEN_PART) \
	  $(OPEN)/psdrx_top.fasm $(OPEN)/psdrx_top.bits
	@touch $@

.PHONY: lint-open_bridge
lint-open_bridge: $(SETUP)
	@echo "[lint] open_bridge"
	@verilator --lint-only -Wall --top-module psdrx_axi3_lite hdl/openflow/psdrx_axi3_lite.v
	@iverilog -g2005 -Wall -o /dev/null -s psdrx_axi3_lite hdl/openflow/psdrx_axi3_lite.v
LINT_TARGETS += lint-open_bridge

# psdrx_top through the whole open flow: the bitstream, its bitread round trip and
# timing-report's gates (exit 1 on a clock below its constraint or a placed LUT/DSP/BRAM
# figure above the fit targets); in make test after the toolchain's self-test (test-open-blink)
test-open: bitstream-open $(OPEN)/roundtrip.ok timing-report ## open flow on psdrx_top: bitstream, bitread round trip, timing + fit targets

# self-test of the toolchain and the FASM -> frames -> .bit path on a 26-bit counter (~1 min)
OPEN_BLINK := $(OPEN)/blink
.PHONY: test-open-blink
test-open-blink: $(OPEN_STAMP) | $(SETUP) ## open flow self-test: a PS7-clocked counter through P&R, .bit, bitread round trip, .bit.bin
	@mkdir -p $(OPEN_BLINK)
	@echo "[open] blink: yosys + nextpnr + frames + xc7frames2bit + bitread check"
	@$(YOSYS) -q -l $(OPEN_BLINK)/yosys.log -p "read_verilog scripts/openflow/blink/open_blink.v; \
	  synth_xilinx -flatten -arch xc7 -top open_blink; write_json $(OPEN_BLINK)/blink.json"
	@nice -n 5 $(OPEN_BIN)/nextpnr-xilinx --device $(OPEN_PART) --chipdb $(OPEN_CACHE)/chipdb-xc7z010.bin \
	  --json $(OPEN_BLINK)/blink.json -o xdc=scripts/openflow/blink/open_blink.xdc \
	  -o fasm=$(OPEN_BLINK)/blink.fasm --report $(OPEN_BLINK)/report.json \
	  > $(OPEN_BLINK)/nextpnr.log 2>&1 || { tail -20 $(OPEN_BLINK)/nextpnr.log >&2; exit 1; }
	@$(PY) $(OPEN_PY)/xray_frames.py assemble --db $(OPEN_DB) --part $(OPEN_PART) \
	  $(OPEN_BLINK)/blink.fasm $(OPEN_BLINK)/blink.frames
	@$(OPEN_BIN)/xc7frames2bit --part_file $(OPEN_DB)/zynq7/$(OPEN_PART)/part.yaml \
	  --part_name $(OPEN_PART) --frm_file $(OPEN_BLINK)/blink.frames --output_file $(OPEN_BLINK)/blink.bit
	@$(OPEN_BIN)/bitread -part_file $(OPEN_DB)/zynq7/$(OPEN_PART)/part.yaml -z -y \
	  -o $(OPEN_BLINK)/blink.bits $(OPEN_BLINK)/blink.bit > /dev/null
	@$(PY) $(OPEN_PY)/xray_frames.py check --db $(OPEN_DB) --part $(OPEN_PART) \
	  $(OPEN_BLINK)/blink.fasm $(OPEN_BLINK)/blink.bits
	@$(PY) $(OPEN_PY)/bitbin.py $(OPEN_BLINK)/blink.bit $(OPEN_BLINK)/blink.bit.bin
	@grep "Max frequency" $(OPEN_BLINK)/nextpnr.log | tail -1
TEST_TARGETS += test-open-blink test-open
